// manifold-learner: features of the learning phase -> the appearance model.
//
// A thin adapter over core/stages/learner_stage (the in-process driver runs
// the same stage; docs/design.md, "Stages"): it converts the IDL samples,
// publishes each version transient-local (a predictor that starts or restarts
// later still gets it), serves the update service and keeps the model store.
// Progress is printed as "learning: n/N frames progress=p".
//
// Update service (docs/design.md, "Model update"): requests on
// nrmc/model/update_request carry recent reference-view frames; the stage
// merges them into its incremental PCA and re-fits the manifold; the node
// stores, publishes version v+1 and replies with it. A bad request is
// answered with the reason and changes nothing.
//
// Model store (store_dir): every version is written (atomically) before it is
// published, so no published model is ever lost; on start the newest good
// version is loaded and re-published (with its PCA state, so updates go on),
// and corrupt or truncated files are reported and skipped. Single-threaded.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "config.pb.h"
#include "config/config.h"
#include "core/stages/learner_stage.h"
#include "runtime/component.h"
#include "runtime/messages.h"
#include "runtime/service.h"
#include "storage/model_store.h"

namespace nrmc::manifold_learner {

class ManifoldLearnerNode : public runtime::Component {
 public:
  using Config = config::ManifoldLearnerConfig;
  static runtime::NodeInfo Info();
  static Status Validate(const Config& c, const std::string& source) { return config::ValidateManifoldLearner(c, source); }
  static Result<std::unique_ptr<ManifoldLearnerNode>> Create(const Config& config, const runtime::Participant& participant);

 private:
  friend class runtime::Component;
  ManifoldLearnerNode(const Config& config, const runtime::Participant& participant, const LearnerStageOptions& options);
  Status Init() override;
  bool Ready() override { return features_r_.Matched() > 0; }
  std::string ReadyDetail() const override { return "waiting for learning frames"; }
  double ReadyProgress() const override { return 0; }
  Status OnFeatures();
  Status Learn();
  // Loads the newest good stored version (if any) and publishes it.
  Status Restore();
  // The stage's commit: stores, then publishes, a new version.
  Status StoreAndPublish(const ModelVersion& v);
  Status OnUpdateRequests();
  // Handles one request; a bad one gets ok = false and the reason.
  void HandleUpdate(const nrmc_model_UpdateRequest& req, nrmc_model_UpdateReply* rep);

  Config config_;
  runtime::Reader<nrmc_vision_Features> features_r_;
  runtime::Writer<nrmc_model_AppearanceModel> model_w_;
  runtime::ServiceServer<nrmc_model_UpdateRequest, nrmc_model_UpdateReply> update_srv_;
  std::optional<ModelStore> store_;
  LearnerStage stage_;
  double dt_;
  int points_ = -1;  // set by the first valid frame
  // Features that cannot be the next frame are refused (runtime/frame_order.h).
  runtime::FrameOrder features_order_{run_qos().realtime, run_qos().rate_hz};
  int next_progress_decile_ = 1;
  std::string reply_error_;  // the storage behind the reply being written
};

}  // namespace nrmc::manifold_learner
