#include "servo_controller/servo_controller_node.h"

#include <algorithm>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "config/config.h"
#include "core/stages/run_config.h"

namespace nrmc::servo_controller {
namespace {
using runtime::QosParams;
using runtime::QosProfile;
namespace topics = runtime::topics;

}  // namespace

Ports::Ports(const config::ServoControllerConfig& c) {
  features = {topics::kFeatures, QosProfile::kStream, QosParams{256}};
  prediction = {topics::kPrediction, QosProfile::kStream, QosParams{64}};
  ground_truth = {topics::kGroundTruth, QosProfile::kStream, QosParams{64}};
  desired = {topics::kDesiredFeatures, QosProfile::kLatched};
  QosParams command;
  if (c.run().clock() == config::REALTIME) command.deadline_s = c.run().stale_twist_s();
  twist = {topics::kTwist, QosProfile::kCommand, command};
}

runtime::NodeInfo Info() {
  config::ServoControllerConfig c;
  const Ports p(c);
  return {"servo-controller",
          "Image-based visual servoing with the predicted feed-forward (features + prediction -> twist).\n"
          "Modes: passive, feedback, predictive, oracle (control.mode).",
          "ServoControllerConfig",
          {{"in", topics::kFeatures, "nrmc::vision::Features", runtime::DescribeQos(p.features.qos, p.features.params)},
           {"in", topics::kPrediction, "nrmc::control::Prediction",
            runtime::DescribeQos(p.prediction.qos, p.prediction.params) + " (predictive)"},
           {"in", topics::kDesiredFeatures, "nrmc::vision::Features", runtime::DescribeQos(p.desired.qos) + " (s_d after a restart)"},
           {"in", topics::kGroundTruth, "nrmc::camera::GroundTruth",
            runtime::DescribeQos(p.ground_truth.qos, p.ground_truth.params) + " (oracle)"},
           {"out", topics::kTwist, "nrmc::control::Twist", "reliable, keep-last 1; realtime: deadline = run.stale_twist_s"},
           {"out", topics::kStatus, "nrmc::system::ComponentStatus", runtime::DescribeQos(QosProfile::kStatus)}}};
}

ServoControllerNode::ServoControllerNode(const config::ServoControllerConfig& config,
                                         const runtime::Participant& participant, ServoStageOptions options)
    : config_(config), participant_(participant), ports_(config), loop_(participant), mode_(options.control.mode),
      stage_(std::move(options)) {}

Result<std::unique_ptr<ServoControllerNode>> ServoControllerNode::Create(
    const config::ServoControllerConfig& config, const runtime::Participant& participant) {
  // The stage's options through the mapping the in-process driver uses (docs/design.md, "Stages").
  NRMC_ASSIGN_OR_RETURN(SimulationConfig sim, config::ToSimulationConfig(config));
  std::unique_ptr<ServoControllerNode> node(new ServoControllerNode(config, participant, ServoOptionsFor(sim)));
  NRMC_RETURN_IF_ERROR(node->Init());
  return node;
}

Status ServoControllerNode::Init() {
  NRMC_ASSIGN_OR_RETURN(auto status, runtime::StatusReporter::Create(participant_, "servo-controller"));
  status_.emplace(std::move(status));
  NRMC_ASSIGN_OR_RETURN(features_r_, runtime::Reader<nrmc_vision_Features>::Create(participant_, ports_.features));
  NRMC_ASSIGN_OR_RETURN(twist_w_, runtime::Writer<nrmc_control_Twist>::Create(participant_, ports_.twist));
  NRMC_ASSIGN_OR_RETURN(desired_r_, runtime::Reader<nrmc_vision_Features>::Create(participant_, ports_.desired));
  NRMC_RETURN_IF_ERROR(loop_.Watch(desired_r_.get(), [this] { return OnDesired(); }));
  NRMC_RETURN_IF_ERROR(loop_.Watch(features_r_.get(), [this] { return OnFeatures(); }));
  if (mode_ == ControlMode::kPredictive) {
    NRMC_ASSIGN_OR_RETURN(prediction_r_, runtime::Reader<nrmc_control_Prediction>::Create(participant_, ports_.prediction));
    NRMC_RETURN_IF_ERROR(loop_.Watch(prediction_r_.get(), [this] { return OnPrediction(); }));
  } else if (mode_ == ControlMode::kOracle) {
    NRMC_ASSIGN_OR_RETURN(truth_r_, runtime::Reader<nrmc_camera_GroundTruth>::Create(participant_, ports_.ground_truth));
    NRMC_RETURN_IF_ERROR(loop_.Watch(truth_r_.get(), [this] { return OnTruth(); }));
  }
  return Status::Ok();
}

Status ServoControllerNode::OnFeatures() {
  NRMC_ASSIGN_OR_RETURN(std::vector<runtime::FeatureFrame> frames,
                        runtime::TakeFeatureFrames(features_r_, *status_, &points_, &nrmc_common_Stamps::servo_in_ns));
  for (const runtime::FeatureFrame& f : frames) {
    const int64_t k = static_cast<int64_t>(f.camera.frame);
    // s_d latched by the tracker may be waiting unread: take it before the stage needs it.
    if (!stage_.has_desired() && f.camera.phase == RunPhase::kCancelling && k != f.camera.cancel_start)
      NRMC_RETURN_IF_ERROR(OnDesired());
    if (out_.stamps.servo_out_ns == 0 || k > static_cast<int64_t>(out_.frame)) stamps_[k] = f.stamps;  // not a resend
    NRMC_RETURN_IF_ERROR(Emit(stage_.OnFeatures(f)));
  }
  return Status::Ok();
}

Status ServoControllerNode::OnDesired() {
  NRMC_ASSIGN_OR_RETURN(std::vector<runtime::FeatureFrame> frames,
                        runtime::TakeFeatureFrames(desired_r_, *status_, &points_, nullptr));
  for (const runtime::FeatureFrame& f : frames) {
    if (!stage_.has_desired()) {
      stage_.SetDesired(f);
      std::printf("servo-controller: s_d captured at frame %llu (the tracker's latched reference)\n",
                  static_cast<unsigned long long>(f.camera.frame));
      std::fflush(stdout);
    }
  }
  return Status::Ok();
}

Status ServoControllerNode::OnPrediction() {
  const int n2 = points_ > 0 ? 2 * points_ : -1;
  struct Entry {
    int64_t frame;
    Feedforward ff;
    nrmc_common_Stamps stamps;
  };
  NRMC_ASSIGN_OR_RETURN(std::vector<Entry> entries,
                        runtime::TakeChecked(prediction_r_, *status_, "prediction",
                                             [&](const nrmc_control_Prediction& p) -> Result<Entry> {
                                               Entry e{static_cast<int64_t>(p.frame), Feedforward{}, p.stamps};
                                               if (p.usable) {
                                                 auto v = runtime::FeedforwardFromMsg(p.feedforward, p.object_lead, n2,
                                                                                      "prediction feedforward");
                                                 if (!v.ok()) return v.status().WithContext("frame " + std::to_string(p.frame));
                                                 e.ff.usable = true;
                                                 e.ff.velocity = std::move(v->velocity);
                                                 e.ff.lead = std::move(v->lead);
                                               }
                                               return e;
                                             }));
  for (Entry& e : entries) {
    prediction_stamps_[e.frame] = e.stamps;
    if (!stage_.has_desired()) NRMC_RETURN_IF_ERROR(OnDesired());
    NRMC_RETURN_IF_ERROR(Emit(stage_.OnFeedforward(e.frame, std::move(e.ff))));
  }
  return Status::Ok();
}

Status ServoControllerNode::OnTruth() {
  const int n2 = points_ > 0 ? 2 * points_ : -1;
  using Entry = std::pair<int64_t, Feedforward>;  // frame -1: not cancelling
  NRMC_ASSIGN_OR_RETURN(
      std::vector<Entry> entries,
      runtime::TakeChecked(truth_r_, *status_, "ground truth", [&](const nrmc_camera_GroundTruth& g) -> Result<Entry> {
        if (g.phase != nrmc_common_PHASE_CANCELLING) return Entry{-1, Feedforward{}};
        const std::string where = "frame " + std::to_string(g.frame);
        if (g.oracle_feedforward._length == 0)
          return Status::InvalidArgument(where + ": no oracle feed-forward (camera_sim.publish_oracle)");
        auto v = runtime::FeedforwardFromMsg(g.oracle_feedforward, g.oracle_lead, n2, "oracle_feedforward");
        if (!v.ok()) return v.status().WithContext(where);
        return Entry{static_cast<int64_t>(g.frame), Feedforward{true, std::move(v->velocity), std::move(v->lead)}};
      }));
  for (Entry& e : entries) {
    if (e.first < 0) continue;
    if (!stage_.has_desired()) NRMC_RETURN_IF_ERROR(OnDesired());
    NRMC_RETURN_IF_ERROR(Emit(stage_.OnFeedforward(e.first, std::move(e.second))));
  }
  return Status::Ok();
}

Status ServoControllerNode::OnPredictionTimeout() {
  if (!stage_.has_desired()) NRMC_RETURN_IF_ERROR(OnDesired());
  return Emit(stage_.ComputeWithoutFeedforward());
}

Status ServoControllerNode::Emit(Result<std::vector<TwistCommand>> twists) {
  if (!twists.ok()) return twists.status();
  for (const TwistCommand& c : *twists) {
    if (c.resend) {
      NRMC_RETURN_IF_ERROR(Publish());  // a resend: the same twist
      continue;
    }
    const int64_t k = static_cast<int64_t>(c.frame);
    out_ = nrmc_control_Twist{};
    if (auto s = stamps_.find(k); s != stamps_.end()) out_.stamps = s->second;
    // A twist that waited for its prediction carries the predictor's hop too.
    auto p = prediction_stamps_.find(k);
    if (c.phase == RunPhase::kCancelling && stage_.needs_feedforward() && p != prediction_stamps_.end() &&
        p->second.predictor_out_ns > 0) {
      out_.stamps.predictor_in_ns = p->second.predictor_in_ns;
      out_.stamps.predictor_out_ns = p->second.predictor_out_ns;
      out_.stamps.servo_in_ns = std::max(out_.stamps.servo_in_ns, dds_time());  // both inputs here
    }
    stamps_.erase(k);
    prediction_stamps_.erase(prediction_stamps_.begin(), prediction_stamps_.upper_bound(k));  // as the stage's
    out_.frame = c.frame;
    out_.t = c.t;
    out_.phase = static_cast<nrmc_common_RunPhase>(c.phase);
    out_.mode = c.cancelling ? runtime::TwistModeCode(mode_) : 0;
    for (int i = 0; i < 6; ++i) out_.velocity[i] = c.velocity[i];
    out_.limited = c.limited;
    out_.feedforward_used = c.feedforward_used;
    out_.error_norm = c.error_norm;
    out_.feedforward_skipped = c.feedforward_skipped;
    out_.limited_frames = c.limited_frames;
    out_.lost_feature_frames = c.lost_feature_frames;
    if (!c.warning.empty()) (void)status_->Drop(c.warning);
    if (!c.note.empty()) {
      std::printf("servo-controller: %s\n", c.note.c_str());
      std::fflush(stdout);
    }
    NRMC_RETURN_IF_ERROR(Publish());
    NRMC_RETURN_IF_ERROR(status_->CountFrame());
  }
  const std::optional<int64_t> oldest = stage_.oldest_waiting();
  if (!oldest) {
    stamps_.clear();  // only ignored frames' are left
    return Status::Ok();
  }
  stamps_.erase(stamps_.begin(), stamps_.lower_bound(*oldest));
  if (config_.run().clock() == config::REALTIME) {
    // Realtime: do not wait longer than half a frame for the prediction.
    loop_.SetTimer(stamps_[*oldest].servo_in_ns + static_cast<dds_duration_t>(0.5e9 / config_.run().rate_hz()),
                   [this] { return OnPredictionTimeout(); });
  }
  return Status::Ok();
}

Status ServoControllerNode::Publish() {
  out_.stamps.servo_out_ns = dds_time();
  return twist_w_.Write(out_);
}

Status ServoControllerNode::Run() {
  runtime::WhenReady(
      &loop_,
      // Features are enough: a prediction is first needed after learning, and a
      // predictor may join late (it gets the model from the latched topic).
      [this] { return features_r_.Matched() > 0 && (mode_ != ControlMode::kOracle || truth_r_.Matched() > 0); },
      [this] { return status_->Set(nrmc_system_STATE_READY, std::string("servoing, ") + ControlModeName(mode_)); });
  return loop_.Run();
}

}  // namespace nrmc::servo_controller
