// manifold-learner: features of the learning phase -> the appearance model.
//
// Collects the reference-view appearances (normalised with the calibrated
// camera matrix carried by each frame) of the LEARNING frames, learns the
// PCA subspace and the periodic manifold (core/appearance_model) when the
// learning phase ends, and publishes the model transient-local, so a
// predictor that starts (or restarts) later still gets it. Frames lost in
// transport (realtime) are filled by linear interpolation and counted.
// Progress is printed as "learning: n/N frames progress=p".
//
// Update service (issue 5): requests on nrmc/model/update_request carry
// recent reference-view frames; the learner merges them into its incremental
// PCA (core/incremental_pca, with forgetting), re-fits the manifold in the
// new basis (core/model_update), stores, publishes version v+1 and replies
// with it. A bad request (wrong dimension, too few frames, non-finite values)
// is answered with the reason and changes nothing.
//
// Model store (store_dir): every version is written (atomically) before it is
// published, so no published model is ever lost; on start the newest good
// version is loaded and re-published (with its PCA state, so updates go on),
// and corrupt or truncated files are reported and skipped. Single-threaded.
#pragma once

#include <map>
#include <memory>
#include <optional>

#include "config.pb.h"
#include "core/appearance_model.h"
#include "core/incremental_pca.h"
#include "runtime/loop.h"
#include "runtime/messages.h"
#include "runtime/node_main.h"
#include "runtime/service.h"
#include "runtime/status_reporter.h"
#include "runtime/types.h"
#include "storage/model_store.h"

namespace nrmc::manifold_learner {

struct Ports {
  explicit Ports(const config::ManifoldLearnerConfig& c);
  runtime::Port features, model;
  runtime::ServicePorts update;
};
runtime::NodeInfo Info();

class ManifoldLearnerNode {
 public:
  static Result<std::unique_ptr<ManifoldLearnerNode>> Create(const config::ManifoldLearnerConfig& config,
                                                             const runtime::Participant& participant);
  Status Run();

 private:
  ManifoldLearnerNode(const config::ManifoldLearnerConfig& config, const runtime::Participant& participant);
  Status Init();
  Status OnFeatures();
  Status Learn();
  // Loads the newest good stored version (if any) and publishes it.
  Status Restore();
  // Stores, then publishes, the current model as `version_`.
  Status StoreAndPublish(const std::string& origin);
  Status OnUpdateRequests();
  // Handles one request; a bad one gets ok = false and the reason.
  void HandleUpdate(const nrmc_model_UpdateRequest& req, nrmc_model_UpdateReply* rep);

  config::ManifoldLearnerConfig config_;
  const runtime::Participant& participant_;
  Ports ports_;
  runtime::Loop loop_;
  std::optional<runtime::StatusReporter> status_;
  runtime::Reader<nrmc_vision_Features> features_r_;
  runtime::Writer<nrmc_model_AppearanceModel> model_w_;
  runtime::ServiceServer<nrmc_model_UpdateRequest, nrmc_model_UpdateReply> update_srv_;
  std::optional<ModelStore> store_;
  int64_t learn_frames_ = 0;
  int points_ = -1;  // set by the first valid frame
  std::map<int64_t, Eigen::VectorXd> appearances_;  // by frame
  std::optional<Pose> reference_pose_;
  bool learned_ = false;
  int next_progress_decile_ = 1;
  std::optional<AppearanceModel> model_;
  std::optional<IncrementalPca> pca_;  // the subspace's running state (updates)
  uint32_t version_ = 0;
  uint64_t learned_frames_ = 0;
  std::string reply_error_;  // the storage behind the reply being written
  int updates_ = 0;
};

}  // namespace nrmc::manifold_learner
