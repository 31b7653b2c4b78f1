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

#include "config.pb.h"
#include "core/stages/tracker_stage.h"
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
  FeatureTrackerNode(const config::FeatureTrackerConfig& config, const runtime::Participant& participant,
                     TrackerStageOptions options);
  Status Init();
  Status OnImage();
  Status OnObjectModel();
  // Publishes the stage's output (if any); fails the run once the stage is unhealthy.
  Status Emit(Result<std::optional<TrackerOutput>> out);
  Status Publish();

  config::FeatureTrackerConfig config_;
  const runtime::Participant& participant_;
  Ports ports_;
  runtime::Loop loop_;
  std::optional<runtime::StatusReporter> status_;
  runtime::Reader<nrmc_camera_Image> image_r_;
  runtime::Reader<nrmc_camera_ObjectModel> object_r_;
  runtime::Writer<nrmc_vision_Features> features_w_, desired_w_;
  TrackerStage stage_;
  // The stamps of the frames given to the stage (a pending one, the last one).
  std::map<uint64_t, nrmc_common_Stamps> stamps_;
  // The last output as a message, kept for resends.
  std::optional<runtime::CameraStateMsg> out_state_;
  std::vector<nrmc_vision_Feature> out_points_;
  nrmc_vision_Features out_{};
};

}  // namespace nrmc::feature_tracker
