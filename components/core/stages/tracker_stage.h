// The tracker stage: image -> features with stable ids.
//
// Detects the blobs (core/detect; with window_px > 0 only in windows around
// the predicted positions, the 1 kHz lever), keeps their ids with the core
// tracker, and registers the ids from the projection of the partial 3-D model
// (the object model) at the first frame and whenever the camera jumps. The
// first cancelling frame's features are marked as s_d. A repeated frame (a
// lockstep resend) returns the cached output; an older frame is ignored.
// A feature lost for good (longer than max_lost_frames) before cancelling,
// when the camera holds still at the reference pose, makes the run
// unworkable: Healthy() says so, and both the node and the in-process driver
// stop the run on it (docs/design.md, "Failing fast"); while cancelling the
// feature is reported invalid (the servo holds) and may be re-acquired. No
// transport.
// Not thread-safe.
#pragma once

#include <optional>

#include <opencv2/core.hpp>

#include "core/detect.h"
#include "core/feature_tracker.h"
#include "core/lk_tracker.h"
#include "core/stages/frame.h"
#include "core/status.h"

namespace nrmc {

// BLOBS: the blob detector and the gated tracker; LK: natural features
// (core/lk_tracker: the partial 3-D model's N points are the N strongest
// corners of the first frame, tracked by Lucas-Kanade; docs/design.md,
// "Natural features").
enum class TrackingMode { kBlobs, kLk };

struct TrackerStageOptions {
  TrackingMode mode = TrackingMode::kBlobs;
  LkOptions lk;             // mode LK (max_lost_frames: tracking's)
  TrackerOptions tracking;  // gates for 100 Hz (widened below 100 Hz by TrackerForRate)
  DetectOptions detect;
  int window_px = 0;        // > 0: detect only in windows of this half-size (grown with the gate) around the predictions
  double rate_hz = 100;
};

struct TrackerInput {
  CameraFrame camera;
  cv::Mat image;  // mono8; the stage does not keep it beyond Process (copied if pending)
};

struct TrackerOutput {
  FeatureFrame features;
  bool desired = false;  // the first cancelling frame: these features are s_d
  bool resend = false;   // the cached output of a repeated frame
};

class TrackerStage {
 public:
  explicit TrackerStage(TrackerStageOptions options);

  // The partial 3-D model (world frame, 3 x N). A frame that waited for it is
  // processed now and its output returned. Errors: empty or non-finite model.
  Result<std::optional<TrackerOutput>> SetObjectModel(const Eigen::Matrix3Xd& points_w);
  bool has_object_model() const { return object_points_.cols() > 0; }

  // One frame. nullopt: stale (older than the last), or waiting for the
  // object model. Errors concern this frame only (detection, registration,
  // depth size): the caller drops it with a counted warning; the state stays.
  Result<std::optional<TrackerOutput>> Process(TrackerInput in);

  // OK unless a feature was lost for good before cancelling:
  // FailedPrecondition "frame k: feature i lost for n frames (...)".
  const Status& Healthy() const { return health_; }

 private:
  Result<std::optional<TrackerOutput>> Track(TrackerInput in);
  Result<std::optional<TrackerOutput>> TrackNatural(TrackerInput in);
  // The frame's output from the tracked features (both modes); health and s_d.
  std::optional<TrackerOutput> Publish(TrackerInput in, const std::vector<TrackedFeature>& tracked);

  TrackerStageOptions options_;
  FeatureTracker tracker_;
  LkTracker lk_;
  Eigen::Matrix3Xd object_points_;
  std::optional<TrackerInput> pending_;  // a frame that came before the object model
  int64_t last_frame_ = -1;
  bool desired_given_ = false;
  std::optional<TrackerOutput> last_;
  Status health_;
};

}  // namespace nrmc
