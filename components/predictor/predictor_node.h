// predictor: features + model -> prediction.
//
// Keeps the last window of learning-phase appearances; when the model
// arrives (transient-local, so also after a late start) it builds the view
// predictor (core/view_predictor), warms its phase tracker on that window,
// and then for every cancelling frame maps the features to the reference
// view (eq. 2), updates the phase, and publishes the feed-forward s_obj'
// over the interval the twist will act on and the predicted reference-view
// appearance one frame ahead (for the judge). Cancelling frames that come
// before the model wait for it. A repeated frame gets the same answer.
// A new model version is swapped in between frames (its phase tracker warmed
// on the last cancelling frames).
//
// Update trigger (issue 5): each frame's reference-view appearance is compared
// with the one predicted for it a frame earlier (pixels); core/update_trigger
// decides when a persistent error asks the manifold learner's update service
// for a new model (request/reply with a timeout; every decision is printed
// and put on the status topic). In lockstep the frames after a request wait
// for its outcome, so runs stay deterministic; in realtime they go on with
// the old model. Single-threaded.
#pragma once

#include <deque>
#include <map>
#include <memory>
#include <optional>

#include "config.pb.h"
#include "core/appearance_model.h"
#include "core/update_trigger.h"
#include "core/view_predictor.h"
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
  PredictorNode(const config::PredictorConfig& config, const runtime::Participant& participant);
  Status Init();
  Status OnFeatures();
  Status OnModel();
  Status Process(const runtime::FeatureFrame& f);
  Status Publish();
  // Processes the frames that waited (for the model or an update's outcome).
  Status Drain();
  // Feeds the trigger with frame k's prediction error; may send a request.
  Status CheckPrediction(const runtime::FeatureFrame& f);
  Status SendUpdateRequest(double t);
  Status OnUpdateReplies();
  Status OnUpdateTimeout();
  // The trigger's outcome for the request in flight; lets waiting frames go.
  Status CompleteUpdate(bool ok, const std::string& what);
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
  std::optional<UpdateTrigger> trigger_;
  bool holding_ = false;        // lockstep: frames wait for the update's outcome
  uint32_t awaited_version_ = 0;  // ... or for a model newer than this
  std::deque<std::pair<Eigen::VectorXd, double>> recent_;  // last cancelling appearances (reference view), t
  Eigen::VectorXd predicted_next_;  // reference-view appearance predicted for frame predicted_frame_
  int64_t predicted_frame_ = -1;

  std::unique_ptr<AppearanceModel> model_;
  uint32_t model_version_ = 0;
  std::unique_ptr<ViewPredictor> predictor_;
  std::deque<std::pair<Eigen::VectorXd, double>> warm_;  // last learning appearances (reference view), t
  std::deque<runtime::FeatureFrame> waiting_;            // cancelling frames before the model
  int points_ = -1;
  int64_t last_frame_ = -1;
  uint32_t rejected_ = 0;
  // The last output, kept for resends.
  nrmc_control_Prediction out_{};
  std::vector<double> out_ff_, out_lead_, out_ref_;
};

}  // namespace nrmc::predictor
