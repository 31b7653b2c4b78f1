// feature-tracker: image -> features. A thin adapter over the tracker stage
// (core/stages/tracker_stage.h: detection, stable ids, registration from the
// partial 3-D model, resends): it converts the image and object-model topics
// to the stage's inputs and its outputs to the features topic, and latches
// the first cancelling frame's features on the desired-features topic (s_d).
// A feature lost for good fails the process, naming it (docs/design.md,
// "Failing fast"). Single-threaded.
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "config.pb.h"
#include "config/config.h"
#include "core/stages/tracker_stage.h"
#include "runtime/component.h"
#include "runtime/messages.h"

namespace nrmc::feature_tracker {

class FeatureTrackerNode : public runtime::Component {
 public:
  using Config = config::FeatureTrackerConfig;
  static runtime::NodeInfo Info();
  static Status Validate(const Config& c, const std::string& source) { return config::ValidateFeatureTracker(c, source); }
  static Result<std::unique_ptr<FeatureTrackerNode>> Create(const Config& config, const runtime::Participant& participant);

 private:
  friend class runtime::Component;
  FeatureTrackerNode(const Config& config, const runtime::Participant& participant, TrackerStageOptions options);
  Status Init() override;
  bool Ready() override { return image_r_.Matched() > 0; }
  std::string ReadyDetail() const override { return "tracking"; }
  Status OnImage();
  Status OnObjectModel();
  // Publishes the stage's output (if any); fails the run once the stage is unhealthy.
  Status Handle(Result<std::optional<TrackerOutput>> out);
  Status Publish(bool resend);

  runtime::Reader<nrmc_camera_Image> image_r_;
  runtime::Reader<nrmc_camera_ObjectModel> object_r_;
  runtime::Writer<nrmc_vision_Features> features_w_, desired_w_;
  TrackerStage stage_;
  // The stamps of the frames given to the stage (a pending one, the last one).
  std::map<uint64_t, nrmc_common_Stamps> stamps_;
  // Images that cannot be the next frame are refused (runtime/frame_order.h).
  runtime::FrameOrder image_order_{run_qos().realtime, run_qos().rate_hz};
  // The last output as a message, kept for resends.
  std::optional<runtime::CameraStateMsg> out_state_;
  std::vector<nrmc_vision_Feature> out_points_;
  nrmc_vision_Features out_{};
};

}  // namespace nrmc::feature_tracker
