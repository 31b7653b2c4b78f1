#include "predictor/predictor_node.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "config/config.h"
#include "core/camera.h"

namespace nrmc::predictor {
namespace {
using runtime::QosParams;
using runtime::QosProfile;
namespace topics = runtime::topics;
}  // namespace

Ports::Ports(const config::PredictorConfig&) {
  features = {topics::kFeatures, QosProfile::kStream, QosParams{256}};
  model = {topics::kModel, QosProfile::kLatched};
  prediction = {topics::kPrediction, QosProfile::kStream, QosParams{64}};
  update = runtime::UpdateServicePorts();
}

runtime::NodeInfo Info() {
  config::PredictorConfig c;
  const Ports p(c);
  return {"predictor",
          "Tracks the object's phase on the learned manifold and predicts its feature motion\n"
          "(features + model -> prediction).",
          "PredictorConfig",
          {{"in", topics::kFeatures, "nrmc::vision::Features", runtime::DescribeQos(p.features.qos, p.features.params)},
           {"in", topics::kModel, "nrmc::model::AppearanceModel", runtime::DescribeQos(p.model.qos)},
           {"out", topics::kPrediction, "nrmc::control::Prediction",
            runtime::DescribeQos(p.prediction.qos, p.prediction.params)},
           {"out", topics::kUpdateRequest, "nrmc::model::UpdateRequest",
            runtime::DescribeQos(p.update.request.qos, p.update.request.params)},
           {"in", topics::kUpdateReply, "nrmc::model::UpdateReply",
            runtime::DescribeQos(p.update.reply.qos, p.update.reply.params)},
           {"out", topics::kStatus, "nrmc::system::ComponentStatus", runtime::DescribeQos(QosProfile::kStatus)}}};
}

PredictorNode::PredictorNode(const config::PredictorConfig& config, const runtime::Participant& participant)
    : config_(config), participant_(participant), ports_(config), loop_(participant) {}

Result<std::unique_ptr<PredictorNode>> PredictorNode::Create(const config::PredictorConfig& config,
                                                             const runtime::Participant& participant) {
  std::unique_ptr<PredictorNode> node(new PredictorNode(config, participant));
  NRMC_RETURN_IF_ERROR(node->Init());
  return node;
}

Status PredictorNode::Init() {
  NRMC_ASSIGN_OR_RETURN(auto status, runtime::StatusReporter::Create(participant_, "predictor"));
  status_.emplace(std::move(status));
  NRMC_ASSIGN_OR_RETURN(features_r_, runtime::Reader<nrmc_vision_Features>::Create(participant_, ports_.features));
  NRMC_ASSIGN_OR_RETURN(model_r_, runtime::Reader<nrmc_model_AppearanceModel>::Create(participant_, ports_.model));
  NRMC_ASSIGN_OR_RETURN(prediction_w_, runtime::Writer<nrmc_control_Prediction>::Create(participant_, ports_.prediction));
  NRMC_RETURN_IF_ERROR(loop_.Watch(model_r_.get(), [this] { return OnModel(); }));
  NRMC_RETURN_IF_ERROR(loop_.Watch(features_r_.get(), [this] { return OnFeatures(); }));
  if (config_.update().enabled()) {
    UpdateTriggerOptions options = config::ToCore(config_.update());
    if (options.window_frames == 0) options.window_frames = 1;  // one period, set with the first model
    NRMC_RETURN_IF_ERROR(ValidateUpdateTriggerOptions(options));
    std::random_device rd;
    const std::string client = "predictor-" + std::to_string(getpid()) + "-" + std::to_string(rd() % 100000);
    using Client = runtime::ServiceClient<nrmc_model_UpdateRequest, nrmc_model_UpdateReply>;
    NRMC_ASSIGN_OR_RETURN(update_client_, Client::Create(participant_, ports_.update, client));
    NRMC_RETURN_IF_ERROR(loop_.Watch(update_client_.reply_reader(), [this] { return OnUpdateReplies(); }));
  }
  return Status::Ok();
}

Status PredictorNode::Log(const std::string& decision) {
  std::printf("update trigger: %s\n", decision.c_str());
  std::fflush(stdout);
  return status_->Set(nrmc_system_STATE_RUNNING, "model v" + std::to_string(model_version_) + "; update: " + decision);
}

Status PredictorNode::CheckPrediction(const runtime::FeatureFrame& f) {
  if (!trigger_) {
    // The view mapping's bias varies with the phase: a window of one period has a steady RMS.
    UpdateTriggerOptions options = config::ToCore(config_.update());
    if (options.window_frames == 0)
      options.window_frames = std::clamp(static_cast<int>(std::lround(model_->manifold.period() * config_.run().rate_hz())),
                                         1, options.request_frames);
    trigger_.emplace(options);
    NRMC_RETURN_IF_ERROR(Log("watching the prediction error over windows of " + std::to_string(options.window_frames) +
                             " frames"));
  }
  const int64_t k = static_cast<int64_t>(f.camera.frame);
  const Eigen::VectorXd& actual = predictor_->reference_appearance();
  double error_px = -1;
  if (predicted_frame_ == k && predicted_next_.size() == actual.size()) {
    // RMS over the points of the pixel distance (normalised -> pixels with the calibrated K).
    const Intrinsics& K = f.camera.intrinsics;
    double sum = 0;
    for (Eigen::Index i = 0; i + 1 < actual.size(); i += 2) {
      const double du = (actual(i) - predicted_next_(i)) * K.fx, dv = (actual(i + 1) - predicted_next_(i + 1)) * K.fy;
      sum += du * du + dv * dv;
    }
    error_px = std::sqrt(sum / (actual.size() / 2));
  }
  const UpdateTrigger::Event e = trigger_->Observe(actual, f.camera.t, error_px);
  if (e == UpdateTrigger::Event::kNone) return Status::Ok();
  NRMC_RETURN_IF_ERROR(Log(trigger_->last_decision()));
  if (e == UpdateTrigger::Event::kRequest) return SendUpdateRequest(f.camera.t);
  return Status::Ok();
}

Status PredictorNode::SendUpdateRequest(double t) {
  if (update_client_.ServersMatched() == 0)
    return CompleteUpdate(false, "no update service (manifold-learner) is matched; not sent");
  runtime::UpdateRequestMsg msg(trigger_->batch(), trigger_->batch_times(), model_version_,
                                trigger_->windowed_error_px(),
                                "persistent prediction error at t = " + std::to_string(t) + " s");
  auto seq = update_client_.Send(msg.msg(), config_.update().timeout_s());
  if (!seq.ok()) return CompleteUpdate(false, "cannot send the request: " + seq.status().message());
  if (config_.run().clock() == config::LOCKSTEP) {
    holding_ = true;
    awaited_version_ = model_version_;
  }
  loop_.SetTimer(update_client_.NextDeadline(), [this] { return OnUpdateTimeout(); });
  return Log("request " + update_client_.client() + "#" + std::to_string(*seq) + " sent (" +
             std::to_string(trigger_->batch().cols()) + " frames, base v" + std::to_string(model_version_) + ")" +
             (holding_ ? "; lockstep: frames wait for the outcome" : ""));
}

Status PredictorNode::OnUpdateReplies() {
  Status st = Status::Ok();
  auto ignored = update_client_.TakeReplies([&](const nrmc_model_UpdateReply& rep) {
    if (!st.ok()) return;
    const std::string id = update_client_.client() + "#" + std::to_string(rep.seq);
    if (rep.ok) {
      char what[200];
      std::snprintf(what, sizeof(what), "reply %s: model v%u (k = %d, period %.4f s, %.1f ms)", id.c_str(), rep.version,
                    rep.k, rep.period_s, rep.elapsed_ms);
      awaited_version_ = std::max(awaited_version_, rep.version - 1);
      st = CompleteUpdate(true, what);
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
                                   std::to_string(config_.update().timeout_s()) + " s (timeout)");
  });
  NRMC_RETURN_IF_ERROR(st);
  if (update_client_.pending() > 0) loop_.SetTimer(update_client_.NextDeadline(), [this] { return OnUpdateTimeout(); });
  return Status::Ok();
}

Status PredictorNode::CompleteUpdate(bool ok, const std::string& what) {
  trigger_->Completed(ok, what);
  if (!ok) std::fprintf(stderr, "predictor: update failed: %s\n", what.c_str());
  NRMC_RETURN_IF_ERROR(Log(trigger_->last_decision()));
  // A failed update lets the frames go at once; a good one when its model is here.
  if (holding_ && (!ok || model_version_ > awaited_version_)) {
    holding_ = false;
    return Drain();
  }
  return Status::Ok();
}

Status PredictorNode::Drain() {
  while (!waiting_.empty() && predictor_ && !holding_) {
    runtime::FeatureFrame f = std::move(waiting_.front());
    waiting_.pop_front();
    NRMC_RETURN_IF_ERROR(Process(f));
  }
  return Status::Ok();
}

Status PredictorNode::OnModel() {
  NRMC_ASSIGN_OR_RETURN(std::vector<runtime::ModelSample> models,
                        runtime::TakeChecked(model_r_, *status_, "model", [&](const nrmc_model_AppearanceModel& m) {
                          if (points_ > 0 && m.dim != 2 * points_)
                            return Result<runtime::ModelSample>(Status::InvalidArgument(
                                "dim " + std::to_string(m.dim) + " for " + std::to_string(points_) + " points"));
                          return runtime::FromModelMsg(m);
                        }));
  // The newest version wins; older or repeated versions are ignored.
  runtime::ModelSample* newest = nullptr;
  for (runtime::ModelSample& m : models)
    if (m.version > model_version_ && (newest == nullptr || m.version > newest->version)) newest = &m;
  if (newest == nullptr) return Status::Ok();
  const uint32_t version = newest->version;
  const Pose reference = newest->reference_pose;
  // Swapped between frames: the loop runs one handler at a time.
  // The old model (and its predictor) go only now: nothing else runs meanwhile.
  model_ = std::make_unique<AppearanceModel>(std::move(newest->model));
  model_version_ = version;
  points_ = model_->subspace.dim() / 2;
  predictor_ = std::make_unique<ViewPredictor>(model_.get(), config::ToCore(config_.phase()), reference);
  predicted_frame_ = -1;  // no error against a prediction of the old model
  // Warm the phase tracker on the latest frames: cancelling ones after an update, else the learning window.
  const auto& warm = recent_.empty() ? warm_ : recent_;
  int warmed = 0;
  for (const auto& [a, t] : warm)
    if (predictor_->ObserveReference(a, t).ok()) ++warmed;
  std::printf("predictor: model v%u (k = %d, period %.4f s); phase tracker warmed on %d %s frames\n", version,
              model_->subspace.k(), model_->manifold.period(), warmed, recent_.empty() ? "learning" : "recent");
  std::fflush(stdout);
  NRMC_RETURN_IF_ERROR(status_->Set(nrmc_system_STATE_RUNNING, "model v" + std::to_string(version)));
  if (holding_ && model_version_ > awaited_version_ && trigger_ && trigger_->state() != UpdateTrigger::State::kInFlight)
    holding_ = false;
  return Drain();
}

Status PredictorNode::OnFeatures() {
  NRMC_ASSIGN_OR_RETURN(std::vector<runtime::FeatureFrame> frames,
                        runtime::TakeFeatureFrames(features_r_, *status_, &points_, &nrmc_common_Stamps::predictor_in_ns));
  for (const runtime::FeatureFrame& f : frames) {
    if (f.camera.phase == nrmc_common_PHASE_CANCELLING) {
      if (!predictor_ || holding_ || !waiting_.empty()) {
        waiting_.push_back(f);
        continue;
      }
      NRMC_RETURN_IF_ERROR(Process(f));
    } else if (f.camera.phase != nrmc_common_PHASE_DONE && f.all_valid) {
      warm_.emplace_back(Flatten(PixelsToNormalized(f.camera.intrinsics, f.px)), f.camera.t);
      while (static_cast<int>(warm_.size()) > config_.phase().window_frames()) warm_.pop_front();
    }
  }
  return Drain();
}

Status PredictorNode::Process(const runtime::FeatureFrame& f) {
  const int64_t k = static_cast<int64_t>(f.camera.frame);
  if (k == last_frame_) return Publish();  // a resend: the same answer
  if (k < last_frame_) return Status::Ok();
  const double dt = 1.0 / config_.run().rate_hz(), t = f.camera.t;
  const double h = config::Horizon(config_.run());
  const Pose& T = f.camera.pose;
  const Eigen::Matrix2Xd xy = PixelsToNormalized(f.camera.intrinsics, f.px);
  out_ = nrmc_control_Prediction{};
  out_.stamps = f.stamps;
  out_.frame = f.camera.frame;
  out_.t = t;
  out_.model_version = model_version_;
  auto obs = f.all_valid ? predictor_->Observe(xy, f.camera.depth, T, t)
                         : Result<Observation>(Status::FailedPrecondition("a feature is lost"));
  out_.observed = obs.ok();
  if (!obs.ok()) ++rejected_;
  const PhaseTracker& tracker = predictor_->predictor().tracker();
  out_.phase = obs.ok() ? obs->phase : tracker.PhaseAt(t);
  out_.rate_hz = tracker.rate();
  out_ff_.clear();
  out_lead_.clear();
  out_ref_.clear();
  if (predictor_->predictor().ready()) {
    out_ref_ = runtime::ToVector(predictor_->predictor().PredictAppearance(t + dt));
    const double t1 = t + h, t0 = t1 - dt;
    auto ff = predictor_->FeatureVelocity(t0, t1, T);
    auto lead = t0 > t + 0.5 * dt ? predictor_->FeatureVelocity(t, t0, T) : Result<Eigen::VectorXd>(Eigen::VectorXd());
    if (ff.ok() && lead.ok()) {
      out_ff_ = runtime::ToVector(*ff);
      if (lead->size() > 0) out_lead_ = runtime::ToVector(*lead * (t0 - t));
    }
  }
  if (obs.ok()) {
    recent_.emplace_back(predictor_->reference_appearance(), t);
    while (static_cast<int>(recent_.size()) > config_.phase().window_frames()) recent_.pop_front();
    // The trigger watches the settled loop only (the metric's window too).
    const bool settled = t - static_cast<double>(f.camera.cancel_start) * dt >= config_.run().settle_seconds();
    if (config_.update().enabled() && settled) NRMC_RETURN_IF_ERROR(CheckPrediction(f));
    if (!out_ref_.empty()) {
      predicted_next_ = Eigen::Map<const Eigen::VectorXd>(out_ref_.data(), static_cast<Eigen::Index>(out_ref_.size()));
      predicted_frame_ = k + 1;
    }
  } else {
    predicted_frame_ = -1;
  }
  out_.usable = !out_ff_.empty();
  runtime::Borrow(&out_.feedforward, out_ff_);
  runtime::Borrow(&out_.object_lead, out_lead_);
  runtime::Borrow(&out_.predicted_reference, out_ref_);
  out_.rejected_observations = rejected_;
  out_.reacquisitions = static_cast<uint32_t>(tracker.reacquisitions());
  last_frame_ = k;
  NRMC_RETURN_IF_ERROR(Publish());
  return status_->CountFrame();
}

Status PredictorNode::Publish() {
  out_.stamps.predictor_out_ns = dds_time();
  return prediction_w_.Write(out_);
}

Status PredictorNode::Run() {
  runtime::WhenReady(
      &loop_, [this] { return features_r_.Matched() > 0; },
      [this] { return status_->Set(nrmc_system_STATE_READY, model_ ? "predicting" : "waiting for the model"); });
  return loop_.Run();
}

}  // namespace nrmc::predictor
