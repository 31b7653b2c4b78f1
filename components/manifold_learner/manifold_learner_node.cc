#include "manifold_learner/manifold_learner_node.h"

#include <chrono>
#include <cmath>
#include <cstdio>

#include "config/config.h"
#include "core/camera.h"
#include "core/model_update.h"

namespace nrmc::manifold_learner {
namespace {
using runtime::QosParams;
using runtime::QosProfile;
namespace topics = runtime::topics;
}  // namespace

Ports::Ports(const config::ManifoldLearnerConfig&) {
  features = {topics::kFeatures, QosProfile::kStream, QosParams{256}};
  model = {topics::kModel, QosProfile::kLatched};
  update = runtime::UpdateServicePorts();
}

runtime::NodeInfo Info() {
  config::ManifoldLearnerConfig c;
  const Ports p(c);
  return {"manifold-learner",
          "Learns the appearance model (PCA subspace + periodic manifold) from the learning phase's\n"
          "features and publishes it transient-local (late joiners get it).",
          "ManifoldLearnerConfig",
          {{"in", topics::kFeatures, "nrmc::vision::Features", runtime::DescribeQos(p.features.qos, p.features.params)},
           {"out", topics::kModel, "nrmc::model::AppearanceModel", runtime::DescribeQos(p.model.qos)},
           {"in", topics::kUpdateRequest, "nrmc::model::UpdateRequest",
            runtime::DescribeQos(p.update.request.qos, p.update.request.params)},
           {"out", topics::kUpdateReply, "nrmc::model::UpdateReply",
            runtime::DescribeQos(p.update.reply.qos, p.update.reply.params)},
           {"out", topics::kStatus, "nrmc::system::ComponentStatus", runtime::DescribeQos(QosProfile::kStatus)}}};
}

ManifoldLearnerNode::ManifoldLearnerNode(const config::ManifoldLearnerConfig& config,
                                         const runtime::Participant& participant)
    : config_(config), participant_(participant), ports_(config), loop_(participant),
      learn_frames_(std::lround(config.run().learn_seconds() * config.run().rate_hz())) {}

Result<std::unique_ptr<ManifoldLearnerNode>> ManifoldLearnerNode::Create(const config::ManifoldLearnerConfig& config,
                                                                         const runtime::Participant& participant) {
  std::unique_ptr<ManifoldLearnerNode> node(new ManifoldLearnerNode(config, participant));
  NRMC_RETURN_IF_ERROR(node->Init());
  return node;
}

Status ManifoldLearnerNode::Init() {
  NRMC_ASSIGN_OR_RETURN(auto status, runtime::StatusReporter::Create(participant_, "manifold-learner"));
  status_.emplace(std::move(status));
  NRMC_ASSIGN_OR_RETURN(features_r_, runtime::Reader<nrmc_vision_Features>::Create(participant_, ports_.features));
  NRMC_ASSIGN_OR_RETURN(model_w_, runtime::Writer<nrmc_model_AppearanceModel>::Create(participant_, ports_.model));
  NRMC_RETURN_IF_ERROR(loop_.Watch(features_r_.get(), [this] { return OnFeatures(); }));
  if (config_.update().enabled()) {
    using Server = runtime::ServiceServer<nrmc_model_UpdateRequest, nrmc_model_UpdateReply>;
    NRMC_ASSIGN_OR_RETURN(update_srv_, Server::Create(participant_, ports_.update));
    NRMC_RETURN_IF_ERROR(loop_.Watch(update_srv_.request_reader(), [this] { return OnUpdateRequests(); }));
  }
  if (!config_.store_dir().empty()) {
    NRMC_ASSIGN_OR_RETURN(auto store, ModelStore::Open(config_.store_dir()));
    store_.emplace(std::move(store));
    NRMC_RETURN_IF_ERROR(Restore());
  }
  return Status::Ok();
}

Status ManifoldLearnerNode::Restore() {
  NRMC_ASSIGN_OR_RETURN(ModelStore::Loaded loaded, store_->LoadLatest());
  for (const std::string& why : loaded.rejected) {
    std::fprintf(stderr, "manifold-learner: model store: rejected %s\n", why.c_str());
    NRMC_RETURN_IF_ERROR(status_->Drop("model store: rejected " + why));
  }
  if (!loaded.model) {
    std::printf("model store %s: no stored model; learning\n", store_->dir().c_str());
    std::fflush(stdout);
    return Status::Ok();
  }
  StoredModel& m = *loaded.model;
  IncrementalPcaOptions options = m.pca_options;
  options.forgetting = config_.update().forgetting();
  auto pca = IncrementalPca::FromState(m.model.subspace.dim(), options, m.pca);
  if (!pca.ok()) return pca.status().WithContext("model store " + store_->dir() + " version " + std::to_string(m.version));
  pca_.emplace(std::move(pca).value());
  model_.emplace(std::move(m.model));
  reference_pose_ = m.reference_pose;
  version_ = m.version;
  learned_frames_ = m.learned_frames;
  learned_ = true;
  points_ = model_->subspace.dim() / 2;
  runtime::ModelMsg msg(*model_, version_, learned_frames_, 1.0 / config_.run().rate_hz(), *reference_pose_);
  NRMC_RETURN_IF_ERROR(model_w_.Write(msg.msg()));
  std::printf("model v%u restored from the model store (%s) and published: k = %d, period %.4f s%s\n", version_,
              m.origin.c_str(), model_->subspace.k(), model_->manifold.period(),
              loaded.rejected.empty() ? "" : " (newer files rejected, see stderr)");
  std::fflush(stdout);
  return status_->Set(nrmc_system_STATE_RUNNING, "model v" + std::to_string(version_) + " restored", 1.0);
}

Status ManifoldLearnerNode::StoreAndPublish(const std::string& origin) {
  const double dt = 1.0 / config_.run().rate_hz();
  if (store_) {
    const int64_t now_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                               std::chrono::system_clock::now().time_since_epoch())
                               .count();
    const StoredModel stored{.version = version_,
                             .created_unix_ns = now_ns,
                             .origin = origin,
                             .learned_frames = learned_frames_,
                             .dt = dt,
                             .model = *model_,
                             .reference_pose = *reference_pose_,
                             .pca = pca_->state(),
                             .pca_options = pca_->options()};
    NRMC_RETURN_IF_ERROR(store_->Save(stored));
  }
  runtime::ModelMsg msg(*model_, version_, learned_frames_, dt, *reference_pose_);
  return model_w_.Write(msg.msg());
}

Status ManifoldLearnerNode::OnUpdateRequests() {
  auto served = update_srv_.Serve([this](const nrmc_model_UpdateRequest& req, nrmc_model_UpdateReply* rep) {
    HandleUpdate(req, rep);
    return Status::Ok();
  });
  return served.status();
}

void ManifoldLearnerNode::HandleUpdate(const nrmc_model_UpdateRequest& req, nrmc_model_UpdateReply* rep) {
  const auto start = std::chrono::steady_clock::now();
  const std::string who = std::string(req.client != nullptr ? req.client : "?") + "#" + std::to_string(req.seq);
  auto refuse = [&](const std::string& why) {
    reply_error_ = why;
    rep->ok = false;
    rep->error = reply_error_.data();
    rep->version = version_;
    rep->k = model_ ? model_->subspace.k() : 0;
    rep->period_s = model_ ? model_->manifold.period() : 0;
    std::printf("update %s refused: %s (model stays v%u)\n", who.c_str(), why.c_str(), version_);
    std::fflush(stdout);
    (void)status_->Drop("update " + who + " refused: " + why);
  };
  if (!model_ || !pca_) return refuse("no model yet");
  // The cheap checks first: nothing is copied for a request of the wrong shape.
  if (req.dim != model_->subspace.dim())
    return refuse("dimension " + std::to_string(req.dim) + " does not match the model's " +
                  std::to_string(model_->subspace.dim()));
  const int64_t m = req.times._length;
  if (m < config_.update().min_frames() || m > config_.update().max_frames())
    return refuse(std::to_string(m) + " frames, outside [" + std::to_string(config_.update().min_frames()) + ", " +
                  std::to_string(config_.update().max_frames()) + "]");
  auto frames = runtime::FromMsg(req);
  if (!frames.ok()) return refuse(frames.status().message());
  ModelUpdateOptions options = config::ToCore(config_.update(), config_.pca(), config_.manifold());
  const double forgetting = options.pca.forgetting;
  options.pca = pca_->options();  // the running state's rank limits, this run's forgetting
  options.pca.forgetting = forgetting;
  IncrementalPca pca = *pca_;
  ModelUpdateReport report;
  auto updated = UpdateAppearanceModel(*model_, &pca, frames->appearances, frames->times,
                                       1.0 / config_.run().rate_hz(), options, &report);
  if (!updated.ok()) return refuse(updated.status().message());
  // Commit only once stored: a failed store leaves the previous version current.
  std::optional<AppearanceModel> previous = std::move(model_);
  std::optional<IncrementalPca> previous_pca = std::move(pca_);
  model_.emplace(std::move(updated).value());
  pca_.emplace(std::move(pca));
  const uint32_t previous_version = version_;
  // Past every file in the store, so a newer file that was rejected at start-up is kept for inspection.
  ++version_;
  if (store_)
    if (const std::vector<uint32_t> stored = store_->Versions(); !stored.empty())
      version_ = std::max(version_, stored.back() + 1);
  learned_frames_ += static_cast<uint64_t>(m);
  if (Status st = StoreAndPublish("update " + std::to_string(updates_ + 1) + " from " + who); !st.ok()) {
    model_ = std::move(previous);
    pca_ = std::move(previous_pca);
    version_ = previous_version;
    learned_frames_ -= static_cast<uint64_t>(m);
    return refuse("cannot store/publish the new version: " + st.message());
  }
  ++updates_;
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  rep->ok = true;
  rep->error = const_cast<char*>("");
  rep->version = version_;
  rep->k = model_->subspace.k();
  rep->period_s = model_->manifold.period();
  rep->elapsed_ms = ms;
  std::printf("model v%u published (update %d from %s, %lld frames, error %.3f px): k %d -> %d, period %.4f -> %.4f s"
              "%s, subspace moved %.3g rad, fit %.3g, %.1f ms\n",
              version_, updates_, who.c_str(), static_cast<long long>(m), frames->error_px, report.old_k, report.new_k,
              report.old_period_s, report.new_period_s, report.period_reestimated ? "" : " (kept)",
              report.max_principal_angle_rad, report.fit_rms, ms);
  std::fflush(stdout);
  (void)status_->Set(nrmc_system_STATE_RUNNING, "model v" + std::to_string(version_) + " (update " +
                                                    std::to_string(updates_) + " from " + who + ")",
                     1.0);
}

Status ManifoldLearnerNode::OnFeatures() {
  bool learning_over = false;
  NRMC_ASSIGN_OR_RETURN(std::vector<runtime::FeatureFrame> frames,
                        runtime::TakeFeatureFrames(features_r_, *status_, &points_, nullptr));
  for (const runtime::FeatureFrame& f : frames) {
    const int64_t k = static_cast<int64_t>(f.camera.frame);
    if (f.camera.phase != nrmc_common_PHASE_LEARNING || k >= learn_frames_) {
      learning_over = true;
      continue;
    }
    if (learned_ || appearances_.count(k)) continue;
    if (!f.all_valid) {
      NRMC_RETURN_IF_ERROR(status_->Drop("features frame " + std::to_string(k) + ": a feature is lost"));
      continue;
    }
    if (!reference_pose_) reference_pose_ = f.camera.pose;
    appearances_[k] = Flatten(PixelsToNormalized(f.camera.intrinsics, f.px));
    NRMC_RETURN_IF_ERROR(status_->CountFrame());
  }
  if (learned_) return Status::Ok();
  const int64_t n = static_cast<int64_t>(appearances_.size());
  while (next_progress_decile_ <= 10 && n * 10 >= next_progress_decile_ * learn_frames_) {
    const double p = static_cast<double>(n) / learn_frames_;
    std::printf("learning: %lld/%lld frames progress=%.2f\n", static_cast<long long>(n),
                static_cast<long long>(learn_frames_), p);
    std::fflush(stdout);
    NRMC_RETURN_IF_ERROR(status_->Set(nrmc_system_STATE_RUNNING, "learning", p));
    ++next_progress_decile_;
  }
  const bool complete = !appearances_.empty() && appearances_.rbegin()->first == learn_frames_ - 1 &&
                        n == learn_frames_;
  if (complete || (learning_over && !appearances_.empty())) return Learn();
  return Status::Ok();
}

Status ManifoldLearnerNode::Learn() {
  learned_ = true;
  const double dt = 1.0 / config_.run().rate_hz();
  const int64_t first = appearances_.begin()->first, last = appearances_.rbegin()->first;
  const int64_t m = last - first + 1;
  const Eigen::Index d = appearances_.begin()->second.size();
  Eigen::MatrixXd a(d, m);
  int filled = 0;
  // Missing frames (lost in transport) are interpolated between their neighbours.
  auto prev = appearances_.begin();
  for (auto it = appearances_.begin(); it != appearances_.end(); prev = it, ++it) {
    a.col(it->first - first) = it->second;
    for (int64_t j = prev->first + 1; j < it->first; ++j) {
      const double w = static_cast<double>(j - prev->first) / (it->first - prev->first);
      a.col(j - first) = (1 - w) * prev->second + w * it->second;
      ++filled;
    }
  }
  std::printf("learning: %lld frames (%d interpolated) from frame %lld; fitting the model\n",
              static_cast<long long>(m), filled, static_cast<long long>(first));
  std::fflush(stdout);
  auto model = LearnAppearanceModel(a, dt, config::ToCore(config_.pca(), config_.manifold()));
  if (!model.ok()) {
    (void)status_->Set(nrmc_system_STATE_FAILED, "learning failed: " + model.status().message());
    return model.status().WithContext("learning from " + std::to_string(m) + " frames");
  }
  model_.emplace(std::move(model).value());
  const Subspace& s = model_->subspace;
  // The running PCA state for later updates: one batch of all the training
  // frames is exactly FitPca's subspace.
  IncrementalPcaOptions pca_options;
  pca_options.forgetting = config_.update().forgetting();
  IncrementalPca pca(static_cast<int>(d), pca_options);
  NRMC_RETURN_IF_ERROR(pca.Update(a).WithContext("incremental PCA of the training frames"));
  pca_.emplace(std::move(pca));
  version_ = 1;
  learned_frames_ = static_cast<uint64_t>(m);
  NRMC_RETURN_IF_ERROR(StoreAndPublish("learned from " + std::to_string(m) + " frames"));
  std::printf("model v1 published: k = %d (energy %.6f), period %.4f s, manifold fit %.3g\n", s.k(),
              s.EnergyFraction(s.k()), model_->manifold.period(), model_->manifold.fit_rms());
  std::fflush(stdout);
  return status_->Set(nrmc_system_STATE_RUNNING, "model v1 published", 1.0);
}

Status ManifoldLearnerNode::Run() {
  runtime::WhenReady(
      &loop_, [this] { return features_r_.Matched() > 0; },
      [this] { return status_->Set(nrmc_system_STATE_READY, "waiting for learning frames", 0); });
  return loop_.Run();
}

}  // namespace nrmc::manifold_learner
