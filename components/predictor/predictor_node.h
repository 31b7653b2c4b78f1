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
#include "config/config.h"
#include "core/stages/predictor_stage.h"
#include "runtime/component.h"
#include "runtime/messages.h"
#include "runtime/service.h"

namespace nrmc::predictor {

class PredictorNode : public runtime::Component {
 public:
  using Config = config::PredictorConfig;
  static runtime::NodeInfo Info();
  static Status Validate(const Config& c, const std::string& source) { return config::ValidatePredictor(c, source); }
  static Result<std::unique_ptr<PredictorNode>> Create(const Config& config, const runtime::Participant& participant);

 private:
  friend class runtime::Component;
  PredictorNode(const Config& config, const runtime::Participant& participant, const PredictorStageOptions& options);
  Status Init() override;
  bool Ready() override { return features_r_.Matched() > 0; }
  std::string ReadyDetail() const override { return stage_.has_model() ? "predicting" : "waiting for the model"; }
  Status OnFeatures();
  Status OnModel();
  // Publishes the stage's predictions, then prints its log and sends its request.
  Status Handle(Result<std::vector<Prediction>> predictions);
  Status Publish(const Prediction& p);
  Status SendUpdateRequest(UpdateRequest request);
  Status OnUpdateReplies();
  Status OnUpdateTimeout();
  // The outcome of the request in flight; lets waiting frames go.
  Status CompleteUpdate(bool ok, const std::string& what, uint32_t new_version = 0);
  Status Log(const std::string& decision);

  config::UpdateTriggerConfig update_;
  runtime::Reader<nrmc_vision_Features> features_r_;
  runtime::Reader<nrmc_model_AppearanceModel> model_r_;
  runtime::Writer<nrmc_control_Prediction> prediction_w_;
  runtime::ServiceClient<nrmc_model_UpdateRequest, nrmc_model_UpdateReply> update_client_;
  runtime::Loop::Timer update_timeout_;  // the next request deadline
  PredictorStage stage_;
  bool hold_for_update_;
  uint32_t request_base_version_ = 0;  // of the request in flight (one at a time)
  int points_ = -1;
  std::map<uint64_t, nrmc_common_Stamps> stamps_;  // of the cancelling frames not yet answered
  // Features that cannot be the next frame are refused (runtime/frame_order.h).
  runtime::FrameOrder features_order_{run_qos().realtime, run_qos().rate_hz};
  nrmc_common_Stamps last_stamps_{};               // of the last answer (a resend repeats it)
  // The outgoing message's buffers.
  std::vector<double> out_ff_, out_lead_, out_ref_, out_ahead_;
};

}  // namespace nrmc::predictor
