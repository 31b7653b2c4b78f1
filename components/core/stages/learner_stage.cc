#include "core/stages/learner_stage.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <utility>

#include "core/camera.h"

namespace nrmc {

namespace {

// How far past the newest frame seen a batch may end: the request and the
// features travel on different topics, so the learner may not have seen the
// batch's last frames yet.
constexpr double kFrameTimeSlackS = 1.0;

std::string Num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}
std::string Seconds(double t) { return Num(t) + " s"; }

// The model check of a version about to be committed.
Status CheckVersion(const ModelVersion& v, double dt) {
  return ValidateModel(v.model, {v.learned_frames, dt, v.reference_pose}, "version " + std::to_string(v.version));
}

}  // namespace

LearnerStage::LearnerStage(LearnerStageOptions options) : options_(std::move(options)) {}

Status LearnerStage::Restore(StoredVersion stored) {
  IncrementalPcaOptions pca_options = stored.pca_options;  // the stored rank limits, this run's forgetting
  pca_options.forgetting = options_.update.pca.forgetting;
  NRMC_ASSIGN_OR_RETURN(IncrementalPca pca,
                        IncrementalPca::FromState(stored.model.subspace.dim(), pca_options, std::move(stored.pca)));
  current_.emplace(ModelVersion{.version = stored.version,
                                .model = std::move(stored.model),
                                .reference_pose = stored.reference_pose,
                                .learned_frames = stored.learned_frames,
                                .pca = std::move(pca),
                                .origin = std::move(stored.origin)});
  return Status::Ok();
}

Status LearnerStage::Add(const FeatureFrame& f) {
  const int64_t k = static_cast<int64_t>(f.camera.frame);
  if (f.camera.phase != RunPhase::kLearning || k >= options_.learn_frames) {
    phase_over_ = true;
    return Status::Ok();
  }
  if (current_ || learn_tried_ || appearances_.count(k)) return Status::Ok();
  if (!f.all_valid) return Status::FailedPrecondition("features frame " + std::to_string(k) + ": a feature is lost");
  if (!appearances_.empty() && appearances_.begin()->second.size() != 2 * f.px.cols())
    return Status::InvalidArgument("features frame " + std::to_string(k) + ": " + std::to_string(f.px.cols()) +
                                   " points, the learning frames have " +
                                   std::to_string(appearances_.begin()->second.size() / 2));
  if (!reference_pose_) reference_pose_ = f.camera.pose;
  appearances_[k] = Flatten(f.Normalized());
  return Status::Ok();
}

bool LearnerStage::ready_to_learn() const {
  if (current_ || learn_tried_ || appearances_.empty()) return false;
  const bool complete = appearances_.rbegin()->first == options_.learn_frames - 1 &&
                        collected() == options_.learn_frames;
  return complete || phase_over_;
}

Result<LearnReport> LearnerStage::Learn(const Commit& commit) {
  if (current_ || learn_tried_) return Status::FailedPrecondition("the model was learned already");
  if (appearances_.empty()) return Status::FailedPrecondition("no learning frames");
  learn_tried_ = true;
  const double dt = 1.0 / options_.rate_hz;
  LearnReport report;
  report.first_frame = appearances_.begin()->first;
  const int64_t last = appearances_.rbegin()->first;
  report.frames = last - report.first_frame + 1;
  const Eigen::Index d = appearances_.begin()->second.size();
  training_.resize(d, report.frames);
  // Missing frames (lost in transport) are interpolated between their neighbours.
  auto prev = appearances_.begin();
  for (auto it = appearances_.begin(); it != appearances_.end(); prev = it, ++it) {
    training_.col(it->first - report.first_frame) = it->second;
    for (int64_t j = prev->first + 1; j < it->first; ++j) {
      const double w = static_cast<double>(j - prev->first) / (it->first - prev->first);
      training_.col(j - report.first_frame) = (1 - w) * prev->second + w * it->second;
      ++report.interpolated;
    }
  }
  const std::string frames = std::to_string(report.frames) + " frames";
  auto model = LearnAppearanceModel(training_, dt, options_.learn);
  if (!model.ok()) return model.status().WithContext("learning from " + frames);
  // The running PCA for later updates: one batch of all the training frames
  // is exactly FitPca's subspace (its other options at their defaults).
  IncrementalPcaOptions pca_options;
  pca_options.forgetting = options_.update.pca.forgetting;
  IncrementalPca pca(static_cast<int>(d), pca_options);
  NRMC_RETURN_IF_ERROR(pca.Update(training_).WithContext("incremental PCA of the training frames"));
  ModelVersion v{.version = 1,
                 .model = std::move(model).value(),
                 .reference_pose = *reference_pose_,
                 .learned_frames = static_cast<uint64_t>(report.frames),
                 .pca = std::move(pca),
                 .origin = "learned from " + frames};
  NRMC_RETURN_IF_ERROR(CheckVersion(v, dt).WithContext("learning from " + frames));
  NRMC_RETURN_IF_ERROR(commit(v));
  current_.emplace(std::move(v));
  return report;
}

Status LearnerStage::CheckUpdate(int64_t dim, int64_t frames) const {
  if (!current_) return Status::FailedPrecondition("no model yet");
  const int model_dim = current_->model.subspace.dim();
  if (dim != model_dim)
    return Status::InvalidArgument("dimension " + std::to_string(dim) + " does not match the model's " +
                                   std::to_string(model_dim));
  if (frames < options_.min_update_frames || frames > options_.max_update_frames)
    return Status::InvalidArgument(std::to_string(frames) + " frames, outside [" +
                                   std::to_string(options_.min_update_frames) + ", " +
                                   std::to_string(options_.max_update_frames) + "]");
  return Status::Ok();
}

void LearnerStage::NoteFrameTime(double t) {
  if (std::isfinite(t) && (!newest_frame_t_ || t > *newest_frame_t_)) newest_frame_t_ = t;
}

Status LearnerStage::CheckBatch(const UpdateBatch& batch) const {
  const int64_t m = batch.times.size();
  NRMC_RETURN_IF_ERROR(CheckUpdate(batch.appearances.rows(), m));
  if (batch.appearances.cols() != m)
    return Status::InvalidArgument(std::to_string(batch.appearances.cols()) + " appearances for " + std::to_string(m) +
                                   " times");
  if (batch.base_version != current_->version)
    return Status::InvalidArgument("base version " + std::to_string(batch.base_version) +
                                   " is not the current version " + std::to_string(current_->version) +
                                   " (a stale, replayed or foreign request)");
  if (!(std::isfinite(batch.error_px) && batch.error_px >= 0))
    return Status::InvalidArgument("error_px = " + Num(batch.error_px) + " is not finite and >= 0");
  const double half_frame = 0.5 / options_.rate_hz;
  for (int64_t j = 0; j < m; ++j) {
    const double t = batch.times(j);
    if (!(std::isfinite(t) && t >= 0))
      return Status::InvalidArgument("times[" + std::to_string(j) + "] = " + Seconds(t) + " is not finite and >= 0");
    if (j > 0 && !(t - batch.times(j - 1) >= half_frame))
      return Status::InvalidArgument("times[" + std::to_string(j) + "] = " + Seconds(t) +
                                     " is not half a frame after times[" + std::to_string(j - 1) + "] = " +
                                     Seconds(batch.times(j - 1)));
  }
  if (newest_frame_t_ && batch.times(m - 1) > *newest_frame_t_ + kFrameTimeSlackS)
    return Status::InvalidArgument("the last frame's time " + Seconds(batch.times(m - 1)) +
                                   " is after the newest frame seen (" + Seconds(*newest_frame_t_) + ")");
  if (last_update_end_t_ && !(batch.times(0) >= *last_update_end_t_ + options_.min_update_interval_s))
    return Status::InvalidArgument("the first frame's time " + Seconds(batch.times(0)) + " is not " +
                                   Seconds(options_.min_update_interval_s) + " after the last update's last frame (" +
                                   Seconds(*last_update_end_t_) + "): one update per min_interval_s");
  return Status::Ok();
}

Result<UpdateReport> LearnerStage::Update(const UpdateBatch& batch, const Commit& commit, uint32_t min_version) {
  const auto start = std::chrono::steady_clock::now();
  const int64_t m = batch.times.size();
  NRMC_RETURN_IF_ERROR(CheckBatch(batch));
  ModelUpdateOptions options = options_.update;
  options.pca = current_->pca.options();  // the running state's rank limits, this run's forgetting
  options.pca.forgetting = options_.update.pca.forgetting;
  IncrementalPca pca = current_->pca;  // advanced only on success
  UpdateReport report;
  NRMC_ASSIGN_OR_RETURN(AppearanceModel model,
                        UpdateAppearanceModel(current_->model, &pca, batch.appearances, batch.times,
                                              1.0 / options_.rate_hz, options, &report.model));
  // At least min_version: past every file a store holds, so a newer file it
  // rejected at start-up is kept for inspection.
  ModelVersion next{.version = std::max(current_->version + 1, min_version),
                    .model = std::move(model),
                    .reference_pose = current_->reference_pose,
                    .learned_frames = current_->learned_frames + static_cast<uint64_t>(m),
                    .pca = std::move(pca),
                    .origin = "update " + std::to_string(updates_ + 1) + " from " + batch.who};
  // Checked, then current only once committed: a refused or failed commit leaves the previous version.
  NRMC_RETURN_IF_ERROR(CheckVersion(next, 1.0 / options_.rate_hz).WithContext("the updated model is refused"));
  NRMC_RETURN_IF_ERROR(commit(next));
  current_.emplace(std::move(next));
  last_update_end_t_ = batch.times(m - 1);
  ++updates_;
  report.version = current_->version;
  report.updates = updates_;
  report.frames = m;
  report.elapsed_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return report;
}

}  // namespace nrmc
