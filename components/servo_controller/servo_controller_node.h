// servo-controller: features (+ prediction, or the oracle's truth) -> twist.
// A thin adapter over the servo stage (core/stages/servo_stage.h: the IBVS
// law, s_d, waiting for the feed-forward, the actuation delay, resends): it
// converts the features, desired-features (s_d latched by the tracker, so a
// restarted servo resumes the same target), prediction and ground-truth
// topics to the stage's inputs and its twists to the twist topic, and, in
// realtime, gives up waiting for a prediction after half a frame (feedback
// alone, counted). Single-threaded.
#pragma once

#include <map>
#include <memory>
#include <optional>

#include "config.pb.h"
#include "core/stages/servo_stage.h"
#include "runtime/loop.h"
#include "runtime/messages.h"
#include "runtime/node_main.h"
#include "runtime/status_reporter.h"
#include "runtime/types.h"

namespace nrmc::servo_controller {

struct Ports {
  explicit Ports(const config::ServoControllerConfig& c);
  runtime::Port features, prediction, ground_truth, twist, desired;
};
runtime::NodeInfo Info();

class ServoControllerNode {
 public:
  static Result<std::unique_ptr<ServoControllerNode>> Create(const config::ServoControllerConfig& config,
                                                             const runtime::Participant& participant);
  Status Run();

 private:
  ServoControllerNode(const config::ServoControllerConfig& config, const runtime::Participant& participant,
                      ServoStageOptions options);
  Status Init();
  Status OnFeatures();
  Status OnPrediction();
  Status OnDesired();
  Status OnTruth();
  Status OnPredictionTimeout();
  // Publishes the stage's twists, then (realtime) arms the wait for the oldest waiting frame.
  Status Emit(Result<std::vector<TwistCommand>> twists);
  Status Publish();

  config::ServoControllerConfig config_;
  const runtime::Participant& participant_;
  Ports ports_;
  runtime::Loop loop_;
  std::optional<runtime::StatusReporter> status_;
  runtime::Reader<nrmc_vision_Features> features_r_, desired_r_;
  runtime::Reader<nrmc_control_Prediction> prediction_r_;
  runtime::Reader<nrmc_camera_GroundTruth> truth_r_;
  runtime::Writer<nrmc_control_Twist> twist_w_;
  ControlMode mode_;
  ServoStage stage_;
  int points_ = -1;
  // The hop stamps by frame: of the features given to the stage, of the predictions.
  std::map<int64_t, nrmc_common_Stamps> stamps_, prediction_stamps_;
  nrmc_control_Twist out_{};  // the last twist, kept for resends
};

}  // namespace nrmc::servo_controller
