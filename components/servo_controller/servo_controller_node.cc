#include "servo_controller/servo_controller_node.h"

#include <algorithm>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "config/config.h"
#include "core/stages/run_config.h"

namespace nrmc::servo_controller {

namespace topics = runtime::topics;

runtime::NodeInfo ServoControllerNode::Info() {
  return {"servo-controller",
          "Image-based visual servoing with the predicted feed-forward (features + prediction -> twist).\n"
          "Modes: passive, feedback, predictive, oracle (control.mode).",
          "ServoControllerConfig",
          {{"in", topics::kFeatures},
           {"in", topics::kPrediction, "(predictive)"},
           {"in", topics::kDesiredFeatures, "(s_d after a restart)"},
           {"in", topics::kGroundTruth, "(oracle)"},
           {"out", topics::kTwist},
           {"out", topics::kStatus}}};
}

ServoControllerNode::ServoControllerNode(const Config& config, const runtime::Participant& participant,
                                         ServoStageOptions options)
    : Component(participant, "servo-controller", runtime::RunQosOf(config.run())), mode_(options.control.mode),
      max_linear_mps_(options.control.max_linear_mps), max_angular_radps_(options.control.max_angular_radps),
      stage_(std::move(options)),
      prediction_wait_ns_(static_cast<dds_duration_t>(0.5e9 / config.run().rate_hz())),
      prediction_timeout_(loop_.NewTimer()) {}

Result<std::unique_ptr<ServoControllerNode>> ServoControllerNode::Create(const Config& config,
                                                                         const runtime::Participant& participant) {
  // The stage's options through the mapping the in-process driver uses (docs/design.md, "Stages").
  NRMC_ASSIGN_OR_RETURN(SimulationConfig sim, config::ToSimulationConfig(config));
  return Make<ServoControllerNode>(config, participant, ServoOptionsFor(sim));
}

Status ServoControllerNode::Init() {
  SaySkippedAtEnd("features", &features_order_);
  NRMC_RETURN_IF_ERROR(Out(&twist_w_, topics::kTwist));
  NRMC_RETURN_IF_ERROR(In(&desired_r_, topics::kDesiredFeatures, [this] { return OnDesired(); }));
  NRMC_RETURN_IF_ERROR(In(&features_r_, topics::kFeatures, [this] { return OnFeatures(); }));
  if (mode_ == ControlMode::kPredictive) return In(&prediction_r_, topics::kPrediction, [this] { return OnPrediction(); });
  if (mode_ == ControlMode::kOracle) return In(&truth_r_, topics::kGroundTruth, [this] { return OnTruth(); });
  return Status::Ok();
}

Status ServoControllerNode::OnFeatures() {
  NRMC_ASSIGN_OR_RETURN(std::vector<runtime::FeatureFrame> frames,
                        runtime::TakeFeatureFrames(features_r_, status(), &points_, &nrmc_common_Stamps::servo_in_ns,
                                                   &features_order_));
  for (const runtime::FeatureFrame& f : frames) {
    const int64_t k = static_cast<int64_t>(f.camera.frame);
    // s_d latched by the tracker may be waiting unread: take it before the stage needs it.
    if (!stage_.has_desired() && f.camera.phase == RunPhase::kCancelling && k != f.camera.cancel_start)
      NRMC_RETURN_IF_ERROR(OnDesired());
    if (out_.stamps.servo_out_ns == 0 || k > static_cast<int64_t>(out_.frame)) stamps_[k] = f.stamps;  // not a resend
    NRMC_RETURN_IF_ERROR(Handle(stage_.OnFeatures(f)));
  }
  return Status::Ok();
}

Status ServoControllerNode::OnDesired() {
  NRMC_ASSIGN_OR_RETURN(std::vector<runtime::FeatureFrame> frames,
                        runtime::TakeFeatureFrames(desired_r_, status(), &points_, nullptr));
  for (const runtime::FeatureFrame& f : frames) {
    if (!stage_.has_desired()) {
      stage_.SetDesired(f);
      Say("servo-controller: s_d captured at frame " + std::to_string(f.camera.frame) +
          " (the tracker's latched reference)");
    }
  }
  return Status::Ok();
}

Status ServoControllerNode::OnPrediction() {
  const int n2 = points_ > 0 ? 2 * points_ : -1;
  const int64_t now = dds_time();  // the prediction's reception: the servo hop starts here
  struct Entry {
    int64_t frame;
    Feedforward ff;
    nrmc_common_Stamps stamps;
  };
  NRMC_ASSIGN_OR_RETURN(std::vector<Entry> entries,
                        runtime::TakeChecked(prediction_r_, status(), "prediction",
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
    prediction_stamps_[e.frame].servo_in_ns = now;  // when this input came (not the law's end)
    if (!stage_.has_desired()) NRMC_RETURN_IF_ERROR(OnDesired());
    NRMC_RETURN_IF_ERROR(Handle(stage_.OnFeedforward(e.frame, std::move(e.ff))));
  }
  return Status::Ok();
}

Status ServoControllerNode::OnTruth() {
  const int n2 = points_ > 0 ? 2 * points_ : -1;
  using Entry = std::pair<int64_t, Feedforward>;  // frame -1: not cancelling
  NRMC_ASSIGN_OR_RETURN(
      std::vector<Entry> entries,
      runtime::TakeChecked(truth_r_, status(), "ground truth", [&](const nrmc_camera_GroundTruth& g) -> Result<Entry> {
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
    NRMC_RETURN_IF_ERROR(Handle(stage_.OnFeedforward(e.first, std::move(e.second))));
  }
  return Status::Ok();
}

Status ServoControllerNode::OnPredictionTimeout() {
  if (!stage_.has_desired()) NRMC_RETURN_IF_ERROR(OnDesired());
  return Handle(stage_.ComputeWithoutFeedforward());
}

Status ServoControllerNode::Handle(Result<std::vector<TwistCommand>> twists) {
  if (!twists.ok()) return twists.status();
  for (const TwistCommand& c : *twists) {
    if (c.resend) {
      NRMC_RETURN_IF_ERROR(Publish(true));  // a resend: the same twist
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
      // Both inputs here: the later of the features' and the prediction's reception.
      out_.stamps.servo_in_ns = std::max(out_.stamps.servo_in_ns, p->second.servo_in_ns);
    }
    stamps_.erase(k);
    prediction_stamps_.erase(prediction_stamps_.begin(), prediction_stamps_.upper_bound(k));  // as the stage's
    out_.frame = c.frame;
    out_.t = c.t;
    out_.phase = static_cast<nrmc_common_RunPhase>(c.phase);
    out_.mode = c.cancelling ? runtime::TwistModeCode(mode_) : 0;
    // The safety envelope (docs/design.md, "Safety envelope"): the law limits its twist, and a
    // twist outside the limits is never published (camera-sim would refuse it).
    NRMC_RETURN_IF_ERROR(CheckTwistEnvelope(c.velocity, max_linear_mps_, max_angular_radps_)
                             .WithContext("frame " + std::to_string(c.frame)));
    for (int i = 0; i < 6; ++i) out_.velocity[i] = c.velocity[i];
    out_.limited = c.limited;
    out_.feedforward_used = c.feedforward_used;
    out_.error_norm = c.error_norm;
    out_.feedforward_skipped = c.feedforward_skipped;
    out_.limited_frames = c.limited_frames;
    out_.lost_feature_frames = c.lost_feature_frames;
    if (!c.warning.empty()) (void)status().Drop(c.warning);
    if (!c.note.empty()) Say("servo-controller: " + c.note);
    NRMC_RETURN_IF_ERROR(Publish(false));
  }
  const std::optional<int64_t> oldest = stage_.oldest_waiting();
  if (!oldest) {
    stamps_.clear();  // only ignored frames' are left
    return Status::Ok();
  }
  stamps_.erase(stamps_.begin(), stamps_.lower_bound(*oldest));
  if (run_qos().realtime) {
    // Realtime: do not wait longer than half a frame for the prediction.
    prediction_timeout_.Set(stamps_[*oldest].servo_in_ns + prediction_wait_ns_, [this] { return OnPredictionTimeout(); });
  }
  return Status::Ok();
}

Status ServoControllerNode::Publish(bool resend) {
  out_.stamps.servo_out_ns = dds_time();
  return Emit(twist_w_, out_, resend);
}

}  // namespace nrmc::servo_controller
