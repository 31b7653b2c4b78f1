// servo-controller: features (+ prediction, or the oracle's truth) -> twist.
//
// The IBVS law of core/control: V = -lambda L+ (s - s_d) - L+ s_obj', with
// s_d the features of the first cancelling frame, which the tracker also
// keeps on a latched topic, so a restarted servo resumes the same target. While not cancelling it commands a zero
// twist (hold), so a lockstep camera advances. In predictive mode a frame's
// twist waits for that frame's prediction (lockstep: always; realtime: up to
// half a frame, then feedback alone, counted); oracle mode waits for the
// ground truth's feed-forward. A repeated frame gets the same twist.
// Single-threaded.
#pragma once

#include <deque>
#include <map>
#include <memory>
#include <optional>

#include "config.pb.h"
#include "core/control.h"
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
  struct Feedforward {
    bool usable = false;
    Eigen::VectorXd ff, lead;
    nrmc_common_Stamps stamps{};
  };
  ServoControllerNode(const config::ServoControllerConfig& config, const runtime::Participant& participant);
  Status Init();
  Status OnFeatures();
  Status OnPrediction();
  Status OnDesired();
  Status OnTruth();
  Status OnPredictionTimeout();
  Status TryCompute();
  Status Compute(const runtime::FeatureFrame& f, const Feedforward* ff);
  Status Publish();
  bool NeedsFeedforward() const { return mode_ == ControlMode::kPredictive || mode_ == ControlMode::kOracle; }

  config::ServoControllerConfig config_;
  const runtime::Participant& participant_;
  Ports ports_;
  runtime::Loop loop_;
  std::optional<runtime::StatusReporter> status_;
  runtime::Reader<nrmc_vision_Features> features_r_, desired_r_;
  runtime::Reader<nrmc_control_Prediction> prediction_r_;
  runtime::Reader<nrmc_camera_GroundTruth> truth_r_;
  runtime::Writer<nrmc_control_Twist> twist_w_;
  ControlOptions control_;
  ControlMode mode_;
  std::map<int64_t, runtime::FeatureFrame> features_;  // frames waiting for their feed-forward
  std::map<int64_t, Feedforward> feedforward_;
  std::optional<Eigen::Matrix2Xd> xy_desired_;
  std::deque<Vector6d> in_flight_;  // the last delay_frames twists (not acting yet)
  bool waiting_for_desired_logged_ = false;
  int points_ = -1;
  int64_t last_frame_ = -1;
  uint32_t feedforward_skipped_ = 0, limited_frames_ = 0, lost_feature_frames_ = 0;
  nrmc_control_Twist out_{};
};

}  // namespace nrmc::servo_controller
