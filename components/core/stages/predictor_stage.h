// The predictor stage: features + model -> the object's predicted motion,
// and the update trigger.
//
// Keeps the last window of learning-phase appearances; when a model arrives
// it builds the view predictor (core/view_predictor), warms its phase tracker
// on that window (after an update: on the last cancelling frames), and then
// for every cancelling frame maps the features to the reference view (eq. 2),
// updates the phase and predicts: the feed-forward s_obj' over the frame
// interval the twist will act on, ending at t + horizon, the object's lead
// until then (with an actuation delay), and the reference-view appearance one
// frame ahead (for the judge). Cancelling frames that come before the model
// wait for it; a repeated frame returns the cached prediction.
//
// Update trigger (docs/design.md, "Model update"): each settled frame's
// reference-view appearance is compared with the one predicted for it a frame
// earlier; core/update_trigger decides when a persistent error asks for a new
// model. The request is taken with TakeRequest() and its outcome reported with
// OnUpdateOutcome (the node: the update service's reply or timeout; the
// in-process driver: the learner stage's direct answer). With hold_for_update
// (lockstep) the frames after a request wait for its outcome, so runs stay
// deterministic. Decisions and model swaps are logged (TakeLog). No transport.
// Not thread-safe.
#pragma once

#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/appearance_model.h"
#include "core/stages/frame.h"
#include "core/status.h"
#include "core/update_trigger.h"
#include "core/view_predictor.h"

namespace nrmc {

struct PredictorStageOptions {
  double rate_hz = 100;
  double horizon_s = 0.01;  // time to the predicted appearance (StageHorizon)
  double settle_s = 2;      // the trigger watches the settled loop only
  PhaseTrackerOptions phase;
  ManifoldDepthOptions depth;  // parallax (the default) or the paper's model depths
  // The baseline (predictor.predictor FOURIER_EKF, docs/design.md "Two
  // rhythms"): learned from the learning frames when the first model
  // arrives, then it predicts instead of the manifold.
  bool fourier_ekf = false;
  FourierEkfOptions fourier;
  bool update_enabled = false;
  UpdateTriggerOptions trigger;  // window_frames 0: one period (set with the first model)
  bool hold_for_update = true;   // lockstep: frames wait for an update's outcome
};

// The open-loop judge's longer horizons (docs/design.md, "Real video in"):
// 50, 150 and 200 ms, each as a whole number of frames at rate_hz (rounded,
// at least one). The predictor predicts the reference-view appearance that
// far ahead of every frame, the judge compares it with that frame's features.
inline constexpr double kAheadHorizonsS[] = {0.05, 0.15, 0.2};
std::vector<int> AheadFrames(double rate_hz);

// A model as received: its version and the pose it was learned from.
struct VersionedModel {
  uint32_t version = 0;
  Pose reference_pose = Pose::Identity();
  AppearanceModel model;
};

struct Prediction {
  uint64_t frame = 0;
  double t = 0;
  uint32_t model_version = 0;
  bool observed = false;  // the frame mapped to the reference view
  double phase = 0, rate_hz = 0;
  Eigen::VectorXd feedforward;          // 2N; empty: not usable
  Eigen::VectorXd lead;                 // 2N or empty
  Eigen::VectorXd predicted_reference;  // 2N, one frame ahead, reference view; empty before the predictor is ready
  Eigen::MatrixXd predicted_ahead;      // 2N x AheadFrames: column h, AheadFrames(rate)[h] frames ahead (as above)
  uint32_t rejected_observations = 0, reacquisitions = 0;  // running counts
  bool resend = false;
  bool usable() const { return feedforward.size() > 0; }
};

// A request for a model update (the batch the trigger collected).
struct UpdateRequest {
  uint32_t base_version = 0;
  Eigen::MatrixXd appearances;  // D x m
  Eigen::VectorXd times;
  double error_px = 0;
  std::string reason;
};

// The node prints a line as "update trigger: <text>" (trigger) or
// "predictor: <text>" (a model swap).
struct PredictorLogLine {
  bool trigger = false;  // an update-trigger decision (else a model swap)
  std::string text;
};

class PredictorStage {
 public:
  explicit PredictorStage(PredictorStageOptions options);
  ~PredictorStage();

  // A model; returns the predictions of the frames that waited for it.
  // Version policy (docs/design.md, "Model update"): the first model is
  // taken whatever its version; after it only the next version (current + 1)
  // or the one the learner's reply to this predictor's request named
  // (OnUpdateOutcome), with the current model's dimension, knots and
  // reference pose. A repeat of the current version is ignored (Ok). Errors
  // (the sample is refused and nothing changes, so a refused sample never
  // blocks a later real version): an older version, one that skips ahead,
  // one that changes what an update keeps, a dimension that does not fit
  // the frames seen. A version ahead is kept aside (the newest one) and taken
  // if the reply then names it (the learner skips versions past files its
  // store refused).
  Result<std::vector<Prediction>> OnModel(VersionedModel m);
  // A feature frame: learning frames fill the warm-up window; cancelling
  // frames are predicted (or wait). Returns the predictions made. Errors: a
  // point count other than the model's (or the first frame's).
  Result<std::vector<Prediction>> OnFeatures(const FeatureFrame& f);

  // The request the trigger asked for, once (nullopt: none).
  std::optional<UpdateRequest> TakeRequest();
  // The outcome of the request in flight; returns the predictions of the
  // frames that waited for it. `what` is logged.
  Result<std::vector<Prediction>> OnUpdateOutcome(bool ok, const std::string& what, uint32_t new_version = 0);

  std::vector<PredictorLogLine> TakeLog();
  uint32_t model_version() const { return model_version_; }
  bool has_model() const { return active_ != nullptr; }
  int points() const { return points_; }

 private:
  struct Active;  // a model and the view predictor over it, replaced together
  Result<std::optional<Prediction>> Process(const FeatureFrame& f);
  Result<std::vector<Prediction>> Drain();
  Result<std::vector<Prediction>> Adopt(VersionedModel m);
  void CheckPrediction(const FeatureFrame& f);
  void Log(bool trigger, std::string text);

  PredictorStageOptions options_;
  std::vector<int> ahead_frames_;  // AheadFrames(options_.rate_hz), once
  std::unique_ptr<Active> active_;
  uint32_t model_version_ = 0;
  int points_ = -1;
  std::deque<std::pair<Eigen::VectorXd, double>> warm_, recent_;  // (reference appearance, t)
  std::deque<std::pair<Eigen::VectorXd, double>> learning_;       // every learning frame (the baseline's)
  std::deque<FeatureFrame> waiting_;
  std::optional<UpdateTrigger> trigger_;
  bool trigger_off_ = false;  // a two-rhythm model: no trigger (said once)
  std::optional<UpdateRequest> request_;
  bool holding_ = false;
  uint32_t awaited_version_ = 0;
  uint32_t announced_version_ = 0;      // named by the last good reply
  std::optional<VersionedModel> ahead_;  // a version ahead of the next, until a reply names it
  Eigen::VectorXd predicted_next_;
  int64_t predicted_frame_ = -1;
  int64_t last_frame_ = -1;
  uint32_t rejected_ = 0;
  std::optional<Prediction> last_;
  std::vector<PredictorLogLine> log_;
};

}  // namespace nrmc
