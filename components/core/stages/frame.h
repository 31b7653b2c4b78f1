// What travels between the stages of one frame, in core types: the camera
// state of a frame and the tracked features. The nodes convert these to and
// from the IDL types (runtime/messages.h); the in-process driver hands them
// from stage to stage directly (docs/design.md, "Stages").
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "core/camera.h"

namespace nrmc {

// The run's phases (docs/design.md, "Run phases"); the values are the IDL's.
enum class RunPhase : uint8_t { kLearning = 0, kWaiting = 1, kCancelling = 2, kDone = 3 };
const char* RunPhaseName(RunPhase phase);

// Time to the predicted appearance: horizon_s when > 0, else one frame plus
// the actuation delay. The one rule for the predictor and the oracle.
double StageHorizon(double horizon_s, int delay_frames, double rate_hz);

// The camera state of one frame, as camera-sim publishes it.
struct CameraFrame {
  uint64_t frame = 0;
  double t = 0;
  RunPhase phase = RunPhase::kLearning;
  bool pose_jump = false;     // the camera was moved since the previous frame (re-register the features)
  int64_t cancel_start = -1;  // the first cancelling frame (s_d is taken there), -1 before
  Pose pose = Pose::Identity();  // T_cw
  Intrinsics intrinsics;         // the calibrated K (what the controller believes)
  Eigen::VectorXd depth;         // per point (may be empty when the source gives none)
};

// The tracked features of one frame, by id.
struct FeatureFrame {
  CameraFrame camera;
  Eigen::Matrix2Xd px;         // pixels, column i = feature i
  std::vector<bool> measured;  // matched to a detection this frame (else coasting)
  std::vector<bool> valid;     // not lost for good (coasting within max_lost_frames is valid); empty: all
  bool all_valid = true;       // no feature lost for good
  int unmeasured = 0;          // features coasting this frame
  // The features in normalised coordinates of the frame's calibrated K.
  Eigen::Matrix2Xd Normalized() const { return PixelsToNormalized(camera.intrinsics, px); }
};

}  // namespace nrmc
