// The learner stage: the learning phase's features -> the appearance model,
// and the incremental update of that model.
//
// Collects the reference-view appearances (normalised with each frame's
// calibrated K) of the LEARNING frames; when all learn_frames are in (or the
// learning phase is over) it learns the PCA subspace and the periodic
// manifold (core/appearance_model) and starts the running incremental PCA
// with the same frames (one batch of them is exactly FitPca's subspace).
// Frames missing (lost in transport) are interpolated and counted.
//
// Update (docs/design.md, "Model update"): a batch of recent reference-view
// frames is merged into a copy of the incremental PCA (with forgetting), the
// manifold re-fitted in the new basis (core/model_update), and version v+1
// committed. Every new version goes through `commit` (the node stores, then
// publishes; the in-process driver hands it to the predictor); a failing
// commit leaves the previous version current. A bad batch is refused with the
// reason and changes nothing: it must be based on the current version, hold
// the model's dimension and a configured number of frames whose times are
// plausible (finite, >= 0, at least half a frame apart, starting
// min_update_interval_s after the last accepted batch's last frame, ending at
// most 1 s after the newest frame seen), with a finite error_px >= 0. A new
// version passes the model check (core/appearance_model.h, ValidateModel)
// before it is committed. No transport, no files. Not thread-safe.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>

#include "core/appearance_model.h"
#include "core/incremental_pca.h"
#include "core/model_update.h"
#include "core/stages/frame.h"
#include "core/status.h"

namespace nrmc {

struct LearnerStageOptions {
  int64_t learn_frames = 1000;
  double rate_hz = 100;
  LearnOptions learn;
  ModelUpdateOptions update;  // update.pca.forgetting: the running PCA's forgetting
  int min_update_frames = 50, max_update_frames = 100000;  // the schema's defaults
  double min_update_interval_s = 1;  // simulation time from one accepted update's last frame to the next's first
};

// One version of the model with what an update needs to go on from it.
struct ModelVersion {
  uint32_t version = 0;
  AppearanceModel model;
  Pose reference_pose = Pose::Identity();  // the pose it was learned from
  uint64_t learned_frames = 0;
  IncrementalPca pca;  // the subspace's running state
  std::string origin;  // "learned from N frames", "update 2 from predictor-12#3"
};

// An update request's frames (reference view, normalised).
struct UpdateBatch {
  uint32_t base_version = 0;
  Eigen::MatrixXd appearances;  // D x m
  Eigen::VectorXd times;        // m, strictly increasing
  double error_px = 0;          // the windowed prediction error that asked for it
  std::string who = "?";        // the requester, for the log
};

// A version as a store keeps it: the PCA as its state and the options it ran
// with (a restarted run goes on with its own forgetting).
struct StoredVersion {
  uint32_t version = 0;
  AppearanceModel model;
  Pose reference_pose = Pose::Identity();
  uint64_t learned_frames = 0;
  IncrementalPcaState pca;
  IncrementalPcaOptions pca_options;
  std::string origin;
};

struct LearnReport {
  int64_t frames = 0, interpolated = 0, first_frame = 0;
};

struct UpdateReport {
  uint32_t version = 0;
  int updates = 0;
  int64_t frames = 0;
  double elapsed_ms = 0;
  ModelUpdateReport model;
};

class LearnerStage {
 public:
  // Stores and publishes (node) or hands on (in-process) a new version.
  using Commit = std::function<Status(const ModelVersion&)>;

  explicit LearnerStage(LearnerStageOptions options);

  // Continues from a stored version (a restarted learner): no learning, and
  // updates go on from its PCA state with this run's forgetting. Errors: the
  // PCA state does not fit the model.
  Status Restore(StoredVersion stored);

  // One feature frame. Frames outside the learning phase mark it over; a
  // frame with a lost feature is an error (the caller counts it); repeated
  // frames and frames after learning are ignored.
  Status Add(const FeatureFrame& f);
  // Learning frames collected so far, of learn_frames.
  int64_t collected() const { return static_cast<int64_t>(appearances_.size()); }
  int64_t learn_frames() const { return options_.learn_frames; }
  // All learning frames are in, or the phase is over with some: Learn() may
  // run. False once Learn() was tried (a failed learn is not retried).
  bool ready_to_learn() const;
  bool learned() const { return current_.has_value(); }

  // Learns version 1 from the collected frames and commits it. Errors: too
  // few frames, a degenerate subspace or manifold, the commit's error.
  Result<LearnReport> Learn(const Commit& commit);
  // The training appearances (2N x M, reference view) of the last Learn().
  const Eigen::MatrixXd& training() const { return training_; }

  // Updates the current version with `batch` and commits v+1 (at least
  // `min_version`: past every file a store holds). Errors (the reply's
  // reason; nothing changes): no model yet, dimension, frame count, the
  // update's own checks, the commit's error.
  Result<UpdateReport> Update(const UpdateBatch& batch, const Commit& commit, uint32_t min_version = 0);
  // Update's cheap checks alone (no model, dimension, frame count), for a
  // caller that can refuse a request before converting its frames.
  Status CheckUpdate(int64_t dim, int64_t frames) const;
  // The simulation time of a frame seen (any phase): a batch may not end
  // more than 1 s after the newest (never bounded before the first).
  void NoteFrameTime(double t);

  // The current version (learned, restored or updated), if any.
  const ModelVersion* current() const { return current_ ? &*current_ : nullptr; }

 private:
  // Every check of Update before any work (CheckUpdate and the batch's content).
  Status CheckBatch(const UpdateBatch& batch) const;

  LearnerStageOptions options_;
  std::map<int64_t, Eigen::VectorXd> appearances_;  // by frame
  std::optional<Pose> reference_pose_;
  bool phase_over_ = false;
  bool learn_tried_ = false;
  std::optional<ModelVersion> current_;
  Eigen::MatrixXd training_;
  int updates_ = 0;
  std::optional<double> newest_frame_t_;
  std::optional<double> last_update_end_t_;  // the last accepted batch's last frame time
};

}  // namespace nrmc
