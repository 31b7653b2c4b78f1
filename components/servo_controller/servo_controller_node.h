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
#include <string>
#include <vector>

#include "config.pb.h"
#include "config/config.h"
#include "core/stages/servo_stage.h"
#include "runtime/component.h"
#include "runtime/messages.h"

namespace nrmc::servo_controller {

class ServoControllerNode : public runtime::Component {
 public:
  using Config = config::ServoControllerConfig;
  static runtime::NodeInfo Info();
  static Status Validate(const Config& c, const std::string& source) { return config::ValidateServoController(c, source); }
  static Result<std::unique_ptr<ServoControllerNode>> Create(const Config& config, const runtime::Participant& participant);

 private:
  friend class runtime::Component;
  ServoControllerNode(const Config& config, const runtime::Participant& participant, ServoStageOptions options);
  Status Init() override;
  // Features are enough: a prediction is first needed after learning, and a
  // predictor may join late (it gets the model from the latched topic).
  bool Ready() override {
    return features_r_.Matched() > 0 && (mode_ != ControlMode::kOracle || truth_r_.Matched() > 0);
  }
  std::string ReadyDetail() const override { return std::string("servoing, ") + ControlModeName(mode_); }
  Status OnFeatures();
  Status OnPrediction();
  Status OnDesired();
  Status OnTruth();
  Status OnPredictionTimeout();
  // Publishes the stage's twists, then (realtime) arms the wait for the oldest waiting frame.
  Status Handle(Result<std::vector<TwistCommand>> twists);
  Status Publish(bool resend);

  runtime::Reader<nrmc_vision_Features> features_r_, desired_r_;
  runtime::Reader<nrmc_control_Prediction> prediction_r_;
  runtime::Reader<nrmc_camera_GroundTruth> truth_r_;
  runtime::Writer<nrmc_control_Twist> twist_w_;
  ControlMode mode_;
  double max_linear_mps_, max_angular_radps_;  // the envelope every published twist is inside
  ServoStage stage_;
  // Realtime: how long a frame waits for its prediction (half a frame; lockstep waits for it).
  dds_duration_t prediction_wait_ns_;
  runtime::Loop::Timer prediction_timeout_;
  int points_ = -1;
  // Features that cannot be the next frame are refused (runtime/frame_order.h).
  runtime::FrameOrder features_order_{run_qos().realtime, run_qos().rate_hz};
  // The hop stamps by frame: of the features given to the stage, of the predictions.
  std::map<int64_t, nrmc_common_Stamps> stamps_, prediction_stamps_;
  nrmc_control_Twist out_{};  // the last twist, kept for resends
};

}  // namespace nrmc::servo_controller
