#include "predictor/predictor_node.h"

#include <cstdio>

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
  model_ = std::make_unique<AppearanceModel>(std::move(newest->model));
  model_version_ = version;
  points_ = model_->subspace.dim() / 2;
  predictor_ = std::make_unique<ViewPredictor>(model_.get(), config::ToCore(config_.phase()), reference);
  int warmed = 0;
  for (const auto& [a, t] : warm_)
    if (predictor_->ObserveReference(a, t).ok()) ++warmed;
  std::printf("predictor: model v%u (k = %d, period %.4f s); phase tracker warmed on %d learning frames\n", version,
              model_->subspace.k(), model_->manifold.period(), warmed);
  std::fflush(stdout);
  NRMC_RETURN_IF_ERROR(status_->Set(nrmc_system_STATE_RUNNING, "model v" + std::to_string(version)));
  while (!waiting_.empty()) {
    runtime::FeatureFrame f = std::move(waiting_.front());
    waiting_.pop_front();
    NRMC_RETURN_IF_ERROR(Process(f));
  }
  return Status::Ok();
}

Status PredictorNode::OnFeatures() {
  NRMC_ASSIGN_OR_RETURN(std::vector<runtime::FeatureFrame> frames,
                        runtime::TakeFeatureFrames(features_r_, *status_, &points_, &nrmc_common_Stamps::predictor_in_ns));
  for (const runtime::FeatureFrame& f : frames) {
    if (f.camera.phase == nrmc_common_PHASE_CANCELLING) {
      if (!predictor_) {
        waiting_.push_back(f);
        continue;
      }
      NRMC_RETURN_IF_ERROR(Process(f));
    } else if (f.camera.phase != nrmc_common_PHASE_DONE && f.all_valid) {
      warm_.emplace_back(Flatten(PixelsToNormalized(f.camera.intrinsics, f.px)), f.camera.t);
      while (static_cast<int>(warm_.size()) > config_.phase().window_frames()) warm_.pop_front();
    }
  }
  return Status::Ok();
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
