// predictor: features + model -> prediction.
//
// A thin adapter over core/stages/predictor_stage (the in-process driver
// runs the same stage; docs/design.md, "Stages"): it converts the IDL
// samples, takes the model transient-local (so also after a late start),
// publishes each prediction with the hop stamps of its frame, and carries the
// stage's update requests to the manifold learner's update service
// (request/reply with a timeout) and their outcomes back (docs/design.md,
// "Model update"). Every decision of the trigger is printed as
// "update trigger: ..." and put on the status topic. In lockstep the frames
// after a request wait for its outcome, so runs stay deterministic; in
// realtime they go on with the old model. Single-threaded.
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "config.pb.h"
#include "core/stages/predictor_stage.h"
#include "runtime/loop.h"
#include "runtime/messages.h"
#include "runtime/node_main.h"
#include "runtime/service.h"
#include "runtime/status_reporter.h"
#include "runtime/types.h"

namespace nrmc::predictor {

struct Ports {
  explicit Ports(const config::PredictorConfig& c);
  runtime::Port features, model, prediction;
  runtime::ServicePorts update;
};
runtime::NodeInfo Info();

class PredictorNode {
 public:
  static Result<std::unique_ptr<PredictorNode>> Create(const config::PredictorConfig& config,
                                                       const runtime::Participant& participant);
  Status Run();

 private:
  PredictorNode(const config::PredictorConfig& config, const runtime::Participant& participant,
                const PredictorStageOptions& options);
  Status Init();
  Status OnFeatures();
  Status OnModel();
  // Publishes the stage's predictions, then prints its log and sends its request.
  Status Emit(Result<std::vector<Prediction>> predictions);
  Status Publish(const Prediction& p);
  Status SendUpdateRequest(UpdateRequest request);
  Status OnUpdateReplies();
  Status OnUpdateTimeout();
  // The outcome of the request in flight; lets waiting frames go.
  Status CompleteUpdate(bool ok, const std::string& what, uint32_t new_version = 0);
  Status Log(const std::string& decision);

  config::PredictorConfig config_;
  const runtime::Participant& participant_;
  Ports ports_;
  runtime::Loop loop_;
  std::optional<runtime::StatusReporter> status_;
  runtime::Reader<nrmc_vision_Features> features_r_;
  runtime::Reader<nrmc_model_AppearanceModel> model_r_;
  runtime::Writer<nrmc_control_Prediction> prediction_w_;
  runtime::ServiceClient<nrmc_model_UpdateRequest, nrmc_model_UpdateReply> update_client_;
  PredictorStage stage_;
  bool hold_for_update_;
  int points_ = -1;
  std::map<uint64_t, nrmc_common_Stamps> stamps_;  // of the cancelling frames not yet answered
  nrmc_common_Stamps last_stamps_{};               // of the last answer (a resend repeats it)
  // The outgoing message's buffers.
  std::vector<double> out_ff_, out_lead_, out_ref_;
};

}  // namespace nrmc::predictor
