#include "predictor/predictor_node.h"

#include <unistd.h>

#include <cstdio>
#include <random>

#include "config/config.h"
#include "core/stages/run_config.h"

namespace nrmc::predictor {

namespace topics = runtime::topics;

runtime::NodeInfo PredictorNode::Info() {
  return {"predictor",
          "Tracks the object's phase on the learned manifold and predicts its feature motion\n"
          "(features + model -> prediction).",
          "PredictorConfig",
          {{"in", topics::kFeatures},
           {"in", topics::kModel},
           {"out", topics::kPrediction},
           {"out", topics::kUpdateRequest},
           {"in", topics::kUpdateReply},
           {"out", topics::kStatus}}};
}

PredictorNode::PredictorNode(const Config& config, const runtime::Participant& participant,
                             const PredictorStageOptions& options)
    : Component(participant, "predictor", runtime::RunQosOf(config.run())), update_(config.update()),
      update_timeout_(loop_.NewTimer()), stage_(options), hold_for_update_(options.hold_for_update) {}

Result<std::unique_ptr<PredictorNode>> PredictorNode::Create(const Config& config,
                                                             const runtime::Participant& participant) {
  // The stage's options through the mapping the in-process driver uses; in
  // realtime the frames go on during an update.
  NRMC_ASSIGN_OR_RETURN(SimulationConfig sim, config::ToSimulationConfig(config));
  const PredictorStageOptions options = PredictorOptionsFor(sim, config.run().clock() == config::LOCKSTEP);
  return Make<PredictorNode>(config, participant, options);
}

Status PredictorNode::Init() {
  SaySkippedAtEnd("features", &features_order_);
  NRMC_RETURN_IF_ERROR(Out(&prediction_w_, topics::kPrediction));
  NRMC_RETURN_IF_ERROR(In(&model_r_, topics::kModel, [this] { return OnModel(); }));
  NRMC_RETURN_IF_ERROR(In(&features_r_, topics::kFeatures, [this] { return OnFeatures(); }));
  if (update_.enabled()) {
    UpdateTriggerOptions options = config::ToCore(update_);
    if (options.window_frames == 0) options.window_frames = 1;  // one period, set with the first model
    NRMC_RETURN_IF_ERROR(ValidateUpdateTriggerOptions(options));
    std::random_device rd;
    const std::string client = "predictor-" + std::to_string(getpid()) + "-" + std::to_string(rd() % 100000);
    using Client = runtime::ServiceClient<nrmc_model_UpdateRequest, nrmc_model_UpdateReply>;
    NRMC_ASSIGN_OR_RETURN(update_client_, Client::Create(participant_, runtime::UpdateServicePorts(), client));
    runtime::CountRefusedWriters(update_client_.reply_admission(), status());
    NRMC_RETURN_IF_ERROR(loop_.Watch(update_client_.reply_reader(), [this] { return OnUpdateReplies(); }));
  }
  return Status::Ok();
}

Status PredictorNode::Log(const std::string& decision) {
  Say("update trigger: " + decision);
  return status().Set(nrmc_system_STATE_RUNNING,
                      "model v" + std::to_string(stage_.model_version()) + "; update: " + decision);
}

Status PredictorNode::Handle(Result<std::vector<Prediction>> predictions) {
  if (!predictions.ok()) {
    NRMC_RETURN_IF_ERROR(status().Drop(predictions.status().message()));
  } else {
    for (const Prediction& p : *predictions) NRMC_RETURN_IF_ERROR(Publish(p));
  }
  for (const PredictorLogLine& line : stage_.TakeLog()) {
    if (line.trigger) {
      NRMC_RETURN_IF_ERROR(Log(line.text));
      continue;
    }
    Say("predictor: " + line.text);
    NRMC_RETURN_IF_ERROR(status().Set(nrmc_system_STATE_RUNNING, "model v" + std::to_string(stage_.model_version())));
  }
  if (std::optional<UpdateRequest> request = stage_.TakeRequest()) return SendUpdateRequest(std::move(*request));
  return Status::Ok();
}

Status PredictorNode::SendUpdateRequest(UpdateRequest request) {
  if (update_client_.ServersMatched() == 0)
    return CompleteUpdate(false, "no update service (manifold-learner) is matched; not sent");
  runtime::UpdateRequestMsg msg(request.appearances, request.times, request.base_version, request.error_px,
                                std::move(request.reason));
  request_base_version_ = request.base_version;
  auto seq = update_client_.Send(msg.msg(), update_.timeout_s());
  if (!seq.ok()) return CompleteUpdate(false, "cannot send the request: " + seq.status().message());
  update_timeout_.Set(update_client_.NextDeadline(), [this] { return OnUpdateTimeout(); });
  return Log("request " + update_client_.client() + "#" + std::to_string(*seq) + " sent (" +
             std::to_string(request.appearances.cols()) + " frames, base v" + std::to_string(request.base_version) +
             ")" + (hold_for_update_ ? "; lockstep: frames wait for the outcome" : ""));
}

Status PredictorNode::OnUpdateReplies() {
  Status st = Status::Ok();
  auto ignored = update_client_.TakeReplies([&](const nrmc_model_UpdateReply& rep) {
    if (!st.ok()) return;
    const std::string id = update_client_.client() + "#" + std::to_string(rep.seq);
    // A malformed reply is counted and fails the update (the request is no
    // longer pending, so waiting frames must not wait for it).
    if (Status bad = runtime::CheckUpdateReply(rep, request_base_version_); !bad.ok()) {
      st = status().Drop("reply " + id + ": " + bad.message());
      if (st.ok()) st = CompleteUpdate(false, "reply " + id + " refused: " + bad.message());
      return;
    }
    if (rep.ok) {
      char what[200];
      std::snprintf(what, sizeof(what), "reply %s: model v%u (k = %d, period %.4f s, %.1f ms)", id.c_str(), rep.version,
                    rep.k, rep.period_s, rep.elapsed_ms);
      st = CompleteUpdate(true, what, rep.version);
    } else {
      st = CompleteUpdate(false, "reply " + id + ": " + (rep.error != nullptr ? rep.error : "?"));
    }
  });
  if (!ignored.ok()) return ignored.status();
  return st;
}

Status PredictorNode::OnUpdateTimeout() {
  Status st = Status::Ok();
  update_client_.Expire(dds_time(), [&](uint64_t seq) {
    if (!st.ok()) return;
    st = CompleteUpdate(false, "request " + update_client_.client() + "#" + std::to_string(seq) + ": no reply within " +
                                   std::to_string(update_.timeout_s()) + " s (timeout)");
  });
  NRMC_RETURN_IF_ERROR(st);
  if (update_client_.pending() > 0)
    update_timeout_.Set(update_client_.NextDeadline(), [this] { return OnUpdateTimeout(); });
  return Status::Ok();
}

Status PredictorNode::CompleteUpdate(bool ok, const std::string& what, uint32_t new_version) {
  if (!ok) std::fprintf(stderr, "predictor: update failed: %s\n", what.c_str());
  return Handle(stage_.OnUpdateOutcome(ok, what, new_version));
}

Status PredictorNode::OnModel() {
  NRMC_ASSIGN_OR_RETURN(std::vector<runtime::ModelSample> models,
                        runtime::TakeChecked(model_r_, status(), "model", [&](const nrmc_model_AppearanceModel& m) {
                          if (points_ > 0 && m.dim != 2 * points_)
                            return Result<runtime::ModelSample>(Status::InvalidArgument(
                                "dim " + std::to_string(m.dim) + " for " + std::to_string(points_) + " points"));
                          return runtime::FromModelMsg(m);
                        }));
  // Each in turn through the stage's version policy (a refused one is dropped
  // and counted, and changes nothing). Swapped between frames: the loop runs
  // one handler at a time.
  for (runtime::ModelSample& m : models) {
    NRMC_RETURN_IF_ERROR(Handle(stage_.OnModel(std::move(m))));
    points_ = stage_.points();
  }
  return Status::Ok();
}

Status PredictorNode::OnFeatures() {
  NRMC_ASSIGN_OR_RETURN(std::vector<runtime::FeatureFrame> frames,
                        runtime::TakeFeatureFrames(features_r_, status(), &points_, &nrmc_common_Stamps::predictor_in_ns,
                                                   &features_order_));
  for (const runtime::FeatureFrame& f : frames) {
    if (f.camera.phase == RunPhase::kCancelling) stamps_.emplace(f.camera.frame, f.stamps);
    NRMC_RETURN_IF_ERROR(Handle(stage_.OnFeatures(f)));
  }
  return Status::Ok();
}

Status PredictorNode::Publish(const Prediction& p) {
  nrmc_control_Prediction out{};
  if (p.resend) {
    out.stamps = last_stamps_;  // a resend: the same answer
  } else {
    if (auto it = stamps_.find(p.frame); it != stamps_.end()) out.stamps = it->second;
    last_stamps_ = out.stamps;
    stamps_.erase(stamps_.begin(), stamps_.upper_bound(p.frame));
  }
  out.frame = p.frame;
  out.t = p.t;
  out.model_version = p.model_version;
  out.observed = p.observed;
  out.usable = p.usable();
  out.phase = p.phase;
  out.rate_hz = p.rate_hz;
  out_ff_ = runtime::ToVector(p.feedforward);
  out_lead_ = runtime::ToVector(p.lead);
  out_ref_ = runtime::ToVector(p.predicted_reference);
  runtime::Borrow(&out.feedforward, out_ff_);
  runtime::Borrow(&out.object_lead, out_lead_);
  runtime::Borrow(&out.predicted_reference, out_ref_);
  out_ahead_.assign(p.predicted_ahead.data(), p.predicted_ahead.data() + p.predicted_ahead.size());
  runtime::Borrow(&out.predicted_ahead, out_ahead_);
  out.rejected_observations = p.rejected_observations;
  out.reacquisitions = p.reacquisitions;
  out.stamps.predictor_out_ns = dds_time();
  return Emit(prediction_w_, out, p.resend);
}

}  // namespace nrmc::predictor
