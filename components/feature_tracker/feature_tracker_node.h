// feature-tracker: image -> features. Detects the blobs (core/detect), keeps
// their ids with the core tracker, and registers ids from the projection of
// the partial 3-D model (the latched object-model topic) at the first frame
// and whenever the camera jumps. The first cancelling frame's features are
// also latched on the desired-features topic (s_d). A repeated frame (a lockstep resend) gets
// the same features again, so restarts do not disturb the tracker's state.
// Single-threaded.
#pragma once

#include <memory>
#include <optional>

#include <opencv2/core.hpp>

#include "config.pb.h"
#include "core/feature_tracker.h"
#include "runtime/loop.h"
#include "runtime/messages.h"
#include "runtime/node_main.h"
#include "runtime/status_reporter.h"
#include "runtime/types.h"

namespace nrmc::feature_tracker {

struct Ports {
  explicit Ports(const config::FeatureTrackerConfig& c);
  runtime::Port image, object_model, features, desired;
};
runtime::NodeInfo Info();

class FeatureTrackerNode {
 public:
  static Result<std::unique_ptr<FeatureTrackerNode>> Create(const config::FeatureTrackerConfig& config,
                                                            const runtime::Participant& participant);
  Status Run();

 private:
  struct Frame {
    nrmc_common_Stamps stamps{};
    runtime::CameraFrame camera;
    cv::Mat image;
  };
  FeatureTrackerNode(const config::FeatureTrackerConfig& config, const runtime::Participant& participant);
  Status Init();
  Status OnImage();
  Status OnObjectModel();
  Status Process(Frame frame);
  Status Publish();

  config::FeatureTrackerConfig config_;
  const runtime::Participant& participant_;
  Ports ports_;
  runtime::Loop loop_;
  std::optional<runtime::StatusReporter> status_;
  runtime::Reader<nrmc_camera_Image> image_r_;
  runtime::Reader<nrmc_camera_ObjectModel> object_r_;
  runtime::Writer<nrmc_vision_Features> features_w_, desired_w_;
  bool desired_published_ = false;
  TrackerOptions options_;
  DetectOptions detect_;
  FeatureTracker tracker_;
  Eigen::Matrix3Xd object_points_;
  std::optional<Frame> pending_;  // a frame that came before the object model
  int64_t last_frame_ = -1;
  // The last output, kept for resends.
  std::optional<runtime::CameraStateMsg> out_state_;
  std::vector<nrmc_vision_Feature> out_points_;
  nrmc_vision_Features out_{};
};

}  // namespace nrmc::feature_tracker
