#include "manifold_learner/manifold_learner_node.h"

#include <chrono>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "config/config.h"
#include "core/stages/run_config.h"

namespace nrmc::manifold_learner {

namespace topics = runtime::topics;

runtime::NodeInfo ManifoldLearnerNode::Info() {
  return {"manifold-learner",
          "Learns the appearance model (PCA subspace + periodic manifold) from the learning phase's\n"
          "features and publishes it transient-local (late joiners get it).",
          "ManifoldLearnerConfig",
          {{"in", topics::kFeatures},
           {"out", topics::kModel},
           {"in", topics::kUpdateRequest},
           {"out", topics::kUpdateReply},
           {"out", topics::kStatus}}};
}

ManifoldLearnerNode::ManifoldLearnerNode(const Config& config, const runtime::Participant& participant,
                                         const LearnerStageOptions& options)
    : Component(participant, "manifold-learner", runtime::RunQosOf(config.run())), config_(config), stage_(options),
      dt_(1.0 / options.rate_hz) {}

Result<std::unique_ptr<ManifoldLearnerNode>> ManifoldLearnerNode::Create(const Config& config,
                                                                         const runtime::Participant& participant) {
  // The stage's options through the mapping the in-process driver uses.
  NRMC_ASSIGN_OR_RETURN(SimulationConfig sim, config::ToSimulationConfig(config));
  return Make<ManifoldLearnerNode>(config, participant, LearnerOptionsFor(sim));
}

Status ManifoldLearnerNode::Init() {
  SaySkippedAtEnd("features", &features_order_);
  NRMC_RETURN_IF_ERROR(Out(&model_w_, topics::kModel));
  NRMC_RETURN_IF_ERROR(In(&features_r_, topics::kFeatures, [this] { return OnFeatures(); }));
  if (config_.update().enabled()) {
    using Server = runtime::ServiceServer<nrmc_model_UpdateRequest, nrmc_model_UpdateReply>;
    NRMC_ASSIGN_OR_RETURN(update_srv_, Server::Create(participant_, runtime::UpdateServicePorts()));
    runtime::CountRefusedWriters(update_srv_.request_admission(), status());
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
    NRMC_RETURN_IF_ERROR(status().Drop("model store: rejected " + why));
  }
  if (!loaded.model) {
    std::printf("model store %s: no stored model; learning\n", store_->dir().c_str());
    std::fflush(stdout);
    return Status::Ok();
  }
  StoredModel& m = *loaded.model;
  const uint32_t version = m.version;
  Status restored = stage_.Restore({.version = m.version,
                                    .model = std::move(m.model),
                                    .reference_pose = m.reference_pose,
                                    .learned_frames = m.learned_frames,
                                    .pca = std::move(m.pca),
                                    .pca_options = m.pca_options,
                                    .origin = m.origin});
  if (!restored.ok()) return restored.WithContext("model store " + store_->dir() + " version " + std::to_string(version));
  const ModelVersion& v = *stage_.current();
  points_ = v.model.subspace.dim() / 2;
  runtime::ModelMsg msg(v.model, v.version, v.learned_frames, dt_, v.reference_pose);
  NRMC_RETURN_IF_ERROR(model_w_.Write(msg.msg()));
  std::printf("model v%u restored from the model store (%s) and published: k = %d, period %.4f s%s\n", v.version,
              v.origin.c_str(), v.model.subspace.k(), v.model.manifold.period(),
              loaded.rejected.empty() ? "" : " (newer files rejected, see stderr)");
  std::fflush(stdout);
  return status().Set(nrmc_system_STATE_RUNNING, "model v" + std::to_string(v.version) + " restored", 1.0);
}

Status ManifoldLearnerNode::StoreAndPublish(const ModelVersion& v) {
  if (store_) {
    const int64_t now_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                               std::chrono::system_clock::now().time_since_epoch())
                               .count();
    const StoredModel stored{.version = v.version,
                             .created_unix_ns = now_ns,
                             .origin = v.origin,
                             .learned_frames = v.learned_frames,
                             .dt = dt_,
                             .model = v.model,
                             .reference_pose = v.reference_pose,
                             .pca = v.pca.state(),
                             .pca_options = v.pca.options()};
    NRMC_RETURN_IF_ERROR(store_->Save(stored));
  }
  runtime::ModelMsg msg(v.model, v.version, v.learned_frames, dt_, v.reference_pose);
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
  const std::string who = std::string(req.client != nullptr ? req.client : "?") + "#" + std::to_string(req.seq);
  auto reply = [&](bool ok) {
    const ModelVersion* v = stage_.current();
    rep->ok = ok;
    rep->error = reply_error_.data();
    rep->version = v ? v->version : 0;
    rep->k = v ? v->model.subspace.k() : 0;
    rep->period_s = v ? v->model.manifold.period() : 0;
  };
  auto refuse = [&](const std::string& why) {
    reply_error_ = why;
    reply(false);
    const uint32_t version = stage_.current() ? stage_.current()->version : 0;
    std::printf("update %s refused: %s (model stays v%u)\n", who.c_str(), why.c_str(), version);
    std::fflush(stdout);
    (void)status().Drop("update " + who + " refused: " + why);
  };
  // The cheap checks first: nothing is copied for a request of the wrong shape.
  if (Status st = stage_.CheckUpdate(req.dim, req.times._length); !st.ok()) return refuse(st.message());
  auto frames = runtime::FromMsg(req);
  if (!frames.ok()) return refuse(frames.status().message());
  const UpdateBatch batch{.base_version = frames->base_version,
                          .appearances = std::move(frames->appearances),
                          .times = std::move(frames->times),
                          .error_px = frames->error_px,
                          .who = who};
  // Past every file in the store, so a newer file that was rejected at start-up is kept for inspection.
  uint32_t min_version = 0;
  if (store_)
    if (const std::vector<uint32_t> stored = store_->Versions(); !stored.empty()) min_version = stored.back() + 1;
  auto commit = [this](const ModelVersion& v) {
    Status st = StoreAndPublish(v);
    return st.ok() ? st : Status::Io("cannot store/publish the new version: " + st.message());
  };
  auto updated = stage_.Update(batch, commit, min_version);
  if (!updated.ok()) return refuse(updated.status().message());
  const ModelUpdateReport& r = updated->model;
  reply_error_.clear();
  reply(true);
  rep->elapsed_ms = updated->elapsed_ms;
  std::printf("model v%u published (update %d from %s, %lld frames, error %.3f px): k %d -> %d, period %.4f -> %.4f s"
              "%s, subspace moved %.3g rad, fit %.3g, %.1f ms\n",
              updated->version, updated->updates, who.c_str(), static_cast<long long>(updated->frames), batch.error_px,
              r.old_k, r.new_k, r.old_period_s, r.new_period_s, r.period_reestimated ? "" : " (kept)",
              r.max_principal_angle_rad, r.fit_rms, updated->elapsed_ms);
  std::fflush(stdout);
  (void)status().Set(nrmc_system_STATE_RUNNING, "model v" + std::to_string(updated->version) + " (update " +
                                                     std::to_string(updated->updates) + " from " + who + ")",
                      1.0);
}

Status ManifoldLearnerNode::OnFeatures() {
  NRMC_ASSIGN_OR_RETURN(std::vector<runtime::FeatureFrame> frames,
                        runtime::TakeFeatureFrames(features_r_, status(), &points_, nullptr, &features_order_));
  for (const runtime::FeatureFrame& f : frames) {
    stage_.NoteFrameTime(f.camera.t);  // bounds an update request's times
    const int64_t before = stage_.collected();
    if (Status st = stage_.Add(f); !st.ok()) {
      NRMC_RETURN_IF_ERROR(status().Drop(st.message()));
      continue;
    }
    if (stage_.collected() > before) NRMC_RETURN_IF_ERROR(status().CountFrame());
  }
  if (stage_.learned()) return Status::Ok();
  const int64_t n = stage_.collected(), total = stage_.learn_frames();
  while (next_progress_decile_ <= 10 && n * 10 >= next_progress_decile_ * total) {
    const double p = static_cast<double>(n) / total;
    std::printf("learning: %lld/%lld frames progress=%.2f\n", static_cast<long long>(n),
                static_cast<long long>(total), p);
    std::fflush(stdout);
    NRMC_RETURN_IF_ERROR(status().Set(nrmc_system_STATE_RUNNING, "learning", p));
    ++next_progress_decile_;
  }
  return stage_.ready_to_learn() ? Learn() : Status::Ok();
}

Status ManifoldLearnerNode::Learn() {
  auto learned = stage_.Learn([this](const ModelVersion& v) { return StoreAndPublish(v); });
  if (!learned.ok()) {
    (void)status().Set(nrmc_system_STATE_FAILED, "learning failed: " + learned.status().message());
    return learned.status();
  }
  std::printf("learning: %lld frames (%lld interpolated) from frame %lld; fitting the model\n",
              static_cast<long long>(learned->frames), static_cast<long long>(learned->interpolated),
              static_cast<long long>(learned->first_frame));
  const AppearanceModel& model = stage_.current()->model;
  const Subspace& s = model.subspace;
  std::printf("model v1 published: k = %d (energy %.6f), period %.4f s, manifold fit %.3g\n", s.k(),
              s.EnergyFraction(s.k()), model.manifold.period(), model.manifold.fit_rms());
  if (model.torus)
    std::printf("model v1 holds two rhythms: periods %.4f and %.4f s, torus %d x %d knots, fit %.3g\n",
                model.torus->period_fast(), model.torus->period_slow(), model.torus->knots_fast(),
                model.torus->knots_slow(), model.torus->fit_rms());
  std::fflush(stdout);
  return status().Set(nrmc_system_STATE_RUNNING, "model v1 published", 1.0);
}

}  // namespace nrmc::manifold_learner
