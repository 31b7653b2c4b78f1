// Conversions between the IDL types (idl/*.idl) and the core library's
// types, with every incoming sample checked: a received sample is hostile
// until proven otherwise (sizes, finiteness, ranges), and a failed check is
// an error naming the field, so the node drops it with a counted warning.
//
// Outgoing messages borrow their sequences' buffers from vectors the caller
// keeps alive until the write returns (no copy, nothing for DDS to free).
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/appearance_model.h"
#include "core/camera.h"
#include "core/control.h"
#include "core/stages/frame.h"
#include "core/stages/predictor_stage.h"
#include "core/status.h"
#include "runtime/types.h"

namespace nrmc::runtime {

// Points a DDS sequence at `v`'s storage (borrowed: _release = false).
template <typename Seq, typename V>
void Borrow(Seq* seq, std::vector<V>& v) {
  seq->_buffer = v.empty() ? nullptr : v.data();
  seq->_length = static_cast<uint32_t>(v.size());
  seq->_maximum = static_cast<uint32_t>(v.size());
  seq->_release = false;
}

std::vector<double> ToVector(const Eigen::VectorXd& v);
// A received double sequence; errors: non-finite entry, or length != expected (when >= 0).
Result<Eigen::VectorXd> FromSequence(const dds_sequence_double& s, int expected_length, const char* field);

nrmc_common_Pose ToMsg(const Pose& T_cw);
// Errors: non-finite entries, a rotation that is not orthonormal (1e-6).
Result<Pose> FromMsg(const nrmc_common_Pose& m);
nrmc_common_Intrinsics ToMsg(const Intrinsics& k);
Result<Intrinsics> FromMsg(const nrmc_common_Intrinsics& m);

// The camera state in core types (core/stages/frame.h).
using CameraFrame = ::nrmc::CameraFrame;
// Errors as the parts; `points` >= 0 requires depth of that length.
Result<CameraFrame> FromMsg(const nrmc_common_CameraState& m, int points);

// The image's camera state (bounded depth array, idl/camera.idl): the same
// checks as the common one; `points` >= 0 requires that many depths.
Result<CameraFrame> FromMsg(const nrmc_camera_ImageState& m, int points);

// The image's camera state with the fields and depths of a common one (tools
// and tests that write images). Error: more depths than IMAGE_MAX_POINTS.
Status ToImageState(const nrmc_common_CameraState& m, nrmc_camera_ImageState* out);

// The largest image and object the image type carries (idl/camera.idl:
// IMAGE_MAX_PIXELS, IMAGE_MAX_POINTS). Error naming the fields: a camera
// of more pixels or an object of more points (camera-sim's configuration).
Status CheckImageCapacity(int width, int height, int points, const std::string& width_field,
                          const std::string& points_field);

// Fills an outgoing image (a writer's loan, runtime/endpoint.h): camera state,
// size and the pixels of a mono8 `image`, the unused tail of the arrays
// zeroed (no stale bytes of an earlier loan go out). Error: beyond the
// capacity (CheckImageCapacity), not mono8.
Status FillImage(const CameraFrame& camera, const cv::Mat& image, nrmc_camera_Image* out);

// A received image: its camera state and a copy of its pixels (the sample is
// returned to DDS after the take). Errors "frame <k>: ...": the camera state,
// a size of 0, over the capacity, or more depths than the capacity.
struct ImageFrame {
  CameraFrame camera;
  cv::Mat image;
};
Result<ImageFrame> FromMsg(const nrmc_camera_Image& m);

// Holds an outgoing camera state (the depth buffer).
struct CameraStateMsg {
  explicit CameraStateMsg(const CameraFrame& f);
  nrmc_common_CameraState msg{};
  std::vector<double> depth;
};

// A received feature frame: the core frame plus the hop stamps it carried.
struct FeatureFrame : ::nrmc::FeatureFrame {
  nrmc_common_Stamps stamps{};
};
// Errors: ids not 0..N-1 in order, N != expected (when > 0), non-finite
// pixels, camera state errors.
Result<FeatureFrame> FromMsg(const nrmc_vision_Features& m, int expected_points);

// An outgoing appearance model.
class ModelMsg {
 public:
  ModelMsg(const AppearanceModel& model, uint32_t version, uint64_t learned_frames, double dt,
           const Pose& reference_pose);
  const nrmc_model_AppearanceModel& msg() const { return msg_; }

 private:
  nrmc_model_AppearanceModel msg_{};
  std::vector<double> mean_, basis_, eigenvalues_, control_, torus_;
};

// A received model, rebuilt bit-for-bit. Errors "model v<version>: ...": the
// model check the store uses too (core/appearance_model.h, CheckModelHeader
// before anything is copied, then ValidateModel), sequence lengths.
Result<AppearanceModel> FromMsg(const nrmc_model_AppearanceModel& m);

// A received model with its header (version, the pose it was learned from):
// what the predictor stage takes (core/stages/predictor_stage.h).
using ModelSample = ::nrmc::VersionedModel;
Result<ModelSample> FromModelMsg(const nrmc_model_AppearanceModel& m);

// An outgoing update request (the service sets client and sequence).
class UpdateRequestMsg {
 public:
  UpdateRequestMsg(const Eigen::MatrixXd& appearances, const Eigen::VectorXd& times, uint32_t base_version,
                   double error_px, std::string reason);
  nrmc_model_UpdateRequest* msg() { return &msg_; }

 private:
  nrmc_model_UpdateRequest msg_{};
  std::vector<double> appearances_, times_;
  std::string reason_;
};

// A received update request. Errors (the learner replies with them): dim not
// even in [6, kMaxModelDim], appearances != dim x times (sizes in 64 bits), no
// frames, non-finite values, times not strictly increasing, error_px not
// finite and >= 0. Its content against the model: LearnerStage::Update.
struct UpdateRequestFrames {
  uint32_t base_version = 0;
  Eigen::MatrixXd appearances;  // D x m
  Eigen::VectorXd times;        // m
  double error_px = 0;
};
Result<UpdateRequestFrames> FromMsg(const nrmc_model_UpdateRequest& m);

// A received update reply to a request based on `base_version`. Errors: ok
// with a version not above the base, k < 1, a period not
// finite and > 0, elapsed_ms not finite; not ok without an error text.
Status CheckUpdateReply(const nrmc_model_UpdateReply& r, uint32_t base_version);

// A received feed-forward (prediction or oracle): s_obj' with `n2` entries
// (any length when n2 < 0) and the object lead, of the same length or empty.
struct Feedforward {
  Eigen::VectorXd velocity, lead;
};
Result<Feedforward> FeedforwardFromMsg(const dds_sequence_double& velocity, const dds_sequence_double& lead, int n2,
                                       const char* what);

// The control mode as the twist carries it (0: hold, not cancelling).
uint8_t TwistModeCode(ControlMode mode);
const char* TwistModeName(uint8_t code);

}  // namespace nrmc::runtime
