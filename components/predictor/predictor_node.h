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
// A new model version is swapped in between frames. Single-threaded.
#pragma once

#include <deque>
#include <map>
#include <memory>
#include <optional>

#include "config.pb.h"
#include "core/appearance_model.h"
#include "core/view_predictor.h"
#include "runtime/loop.h"
#include "runtime/messages.h"
#include "runtime/node_main.h"
#include "runtime/status_reporter.h"
#include "runtime/types.h"

namespace nrmc::predictor {

struct Ports {
  explicit Ports(const config::PredictorConfig& c);
  runtime::Port features, model, prediction;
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

  config::PredictorConfig config_;
  const runtime::Participant& participant_;
  Ports ports_;
  runtime::Loop loop_;
  std::optional<runtime::StatusReporter> status_;
  runtime::Reader<nrmc_vision_Features> features_r_;
  runtime::Reader<nrmc_model_AppearanceModel> model_r_;
  runtime::Writer<nrmc_control_Prediction> prediction_w_;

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
