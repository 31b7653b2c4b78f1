#include "core/closed_loop.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace nrmc {
namespace {

// One run: the stages and the wiring a process graph does over DDS.
class Driver {
 public:
  explicit Driver(const SimulationConfig& c)
      : c_(c),
        tracker_(TrackerOptionsFor(c)),
        learner_(LearnerOptionsFor(c)),
        predictor_(PredictorOptionsFor(c, /*hold_for_update=*/true)),
        servo_(ServoOptionsFor(c)) {}

  Status Init() {
    NRMC_ASSIGN_OR_RETURN(world_, CameraWorld::Make(WorldOptionsFor(c_)));
    NRMC_ASSIGN_OR_RETURN(std::optional<TrackerOutput> none, tracker_.SetObjectModel(world_->object_model()));
    (void)none;  // no frame waited for it
    return Status::Ok();
  }
  Result<SimulationResult> Run();
  Result<Learning> LearnOnly();

 private:
  // Frame k through the tracker; the features.
  Result<FeatureFrame> Track(const WorldFrame& wf);
  // A learning frame to the learner; the model when it has them all.
  Status Learn(const FeatureFrame& f);
  // The commit of a new model version: the predictor and the judge get it.
  Status Deliver(const ModelVersion& v);
  // Predictions to the judge and the servo; twists collected.
  Status Forward(std::vector<Prediction> predictions);
  Status Collect(Result<std::vector<TwistCommand>> twists);
  // The update the predictor asked for, answered by the learner at once.
  Status ServeUpdates();
  // Frame k's twist, after every stage had it.
  Result<TwistCommand> Step(const WorldFrame& wf);

  const SimulationConfig& c_;
  std::unique_ptr<CameraWorld> world_;
  TrackerStage tracker_;
  LearnerStage learner_;
  PredictorStage predictor_;
  ServoStage servo_;
  std::vector<TwistCommand> twists_;
  LoopCounters counters_;
  double trace_prediction_error_ = std::numeric_limits<double>::quiet_NaN();
  double trace_phase_ = 0;
  double max_track_error_px_ = 0;
  std::vector<FrameTrace> trace_;
};

Result<FeatureFrame> Driver::Track(const WorldFrame& wf) {
  NRMC_ASSIGN_OR_RETURN(std::optional<TrackerOutput> out, tracker_.Process({wf.camera, wf.image}));
  NRMC_RETURN_IF_ERROR(tracker_.Healthy());
  if (!out) return Status::Internal("the tracker gave no features");
  if (out->features.px.cols() == wf.true_px.cols())
    for (Eigen::Index i = 0; i < wf.true_px.cols(); ++i)
      max_track_error_px_ = std::max(max_track_error_px_, (out->features.px.col(i) - wf.true_px.col(i)).norm());
  if (out->desired) servo_.SetDesired(out->features);
  return std::move(out->features);
}

Status Driver::Learn(const FeatureFrame& f) {
  learner_.NoteFrameTime(f.camera.t);  // as the node, which reads every frame
  if (f.camera.phase != RunPhase::kLearning || learner_.learned()) return Status::Ok();
  NRMC_RETURN_IF_ERROR(learner_.Add(f));
  if (!learner_.ready_to_learn()) return Status::Ok();
  return learner_.Learn([this](const ModelVersion& v) { return Deliver(v); }).status();
}

Status Driver::Deliver(const ModelVersion& v) {
  NRMC_ASSIGN_OR_RETURN(std::vector<Prediction> waited,
                        predictor_.OnModel(VersionedModel{v.version, v.reference_pose, v.model}));
  world_->judge().SetModel(v.model, v.version, world_->t());
  return Forward(std::move(waited));
}

Status Driver::Forward(std::vector<Prediction> predictions) {
  for (Prediction& p : predictions) {
    if (p.resend) continue;
    if (p.predicted_reference.size() > 0) {
      world_->judge().AddPrediction(static_cast<int64_t>(p.frame), world_->first_cancel(), p.predicted_reference,
                                    p.predicted_ahead);
      trace_prediction_error_ = world_->judge().PredictionError(static_cast<int64_t>(p.frame), p.predicted_reference);
      counters_.rejected_observations = static_cast<int>(p.rejected_observations);
      counters_.reacquisitions = static_cast<int>(p.reacquisitions);
    }
    trace_phase_ = p.phase;
    if (c_.control.mode != ControlMode::kPredictive) continue;
    Feedforward ff;
    ff.usable = p.usable();
    ff.velocity = std::move(p.feedforward);
    ff.lead = std::move(p.lead);
    NRMC_RETURN_IF_ERROR(Collect(servo_.OnFeedforward(static_cast<int64_t>(p.frame), std::move(ff))));
  }
  return Status::Ok();
}

Status Driver::Collect(Result<std::vector<TwistCommand>> twists) {
  if (!twists.ok()) return twists.status();
  for (TwistCommand& t : *twists) {
    // A warning a node counts (a feature lost, the control law failed) ends the run here.
    if (!t.warning.empty()) return Status::FailedPrecondition(t.warning);
    twists_.push_back(std::move(t));
  }
  return Status::Ok();
}

Status Driver::ServeUpdates() {
  while (std::optional<UpdateRequest> req = predictor_.TakeRequest()) {
    UpdateBatch batch;
    batch.base_version = req->base_version;
    batch.appearances = std::move(req->appearances);
    batch.times = std::move(req->times);
    batch.error_px = req->error_px;
    batch.who = "in-process";
    auto report = learner_.Update(batch, [this](const ModelVersion& v) { return Deliver(v); });
    NRMC_ASSIGN_OR_RETURN(
        std::vector<Prediction> waited,
        report.ok() ? predictor_.OnUpdateOutcome(true, "model v" + std::to_string(report->version), report->version)
                    : predictor_.OnUpdateOutcome(false, report.status().message()));
    NRMC_RETURN_IF_ERROR(Forward(std::move(waited)));
  }
  return Status::Ok();
}

Result<TwistCommand> Driver::Step(const WorldFrame& wf) {
  twists_.clear();
  NRMC_ASSIGN_OR_RETURN(FeatureFrame features, Track(wf));
  trace_prediction_error_ = std::numeric_limits<double>::quiet_NaN();
  NRMC_ASSIGN_OR_RETURN(std::vector<Prediction> predictions, predictor_.OnFeatures(features));
  NRMC_RETURN_IF_ERROR(Forward(std::move(predictions)));
  // The learner after the predictor: the last learning frame is in the
  // predictor's warm-up window before the model it completes arrives (as in
  // the graph, where learning takes longer than the features' hop).
  NRMC_RETURN_IF_ERROR(Learn(features));
  NRMC_RETURN_IF_ERROR(ServeUpdates());
  NRMC_RETURN_IF_ERROR(Collect(servo_.OnFeatures(features)));
  if (c_.control.mode == ControlMode::kOracle && wf.camera.phase == RunPhase::kCancelling) {
    Feedforward ff;
    ff.usable = true;
    ff.velocity = wf.oracle_feedforward;
    ff.lead = wf.oracle_lead;
    NRMC_RETURN_IF_ERROR(Collect(servo_.OnFeedforward(static_cast<int64_t>(wf.camera.frame), std::move(ff))));
  }
  // Lockstep: every frame has exactly its own twist once every stage had it.
  if (twists_.size() != 1 || twists_.front().frame != wf.camera.frame)
    return Status::Internal(std::to_string(twists_.size()) + " twists for one frame");
  counters_.limited_frames = static_cast<int>(twists_.front().limited_frames);
  counters_.feedforward_skipped = static_cast<int>(twists_.front().feedforward_skipped);
  counters_.lost_feature_frames = static_cast<int>(twists_.front().lost_feature_frames);
  return twists_.front();
}

Result<SimulationResult> Driver::Run() {
  for (;;) {
    const std::string where = std::string(RunPhaseName(world_->phase())) + " frame " + std::to_string(world_->frame());
    auto wf = world_->Render();
    if (!wf.ok()) return wf.status().WithContext(where);
    auto twist = Step(*wf);
    if (!twist.ok()) return twist.status().WithContext(where);
    const CameraWorld::Step next = world_->Advance(twist->velocity, predictor_.has_model());
    if (c_.record_trace && wf->camera.phase == RunPhase::kCancelling)
      trace_.push_back({wf->camera.t, wf->residual_px, wf->passive_px, trace_prediction_error_, trace_phase_,
                        world_->applied()});
    if (next == CameraWorld::Step::kDone) break;
    if (next == CameraWorld::Step::kWaitForModel)
      return Status::FailedPrecondition("no model after " + std::to_string(world_->learn_frames()) +
                                        " learning frames (" + where + ")");
  }
  NRMC_ASSIGN_OR_RETURN(SimulationResult r,
                        world_->judge().Summary(ControlModeName(c_.control.mode), world_->frame(),
                                                world_->learn_frames(), world_->cancel_frames(), counters_));
  r.trace = std::move(trace_);
  r.max_track_error_px = max_track_error_px_;
  return r;
}

Result<Learning> Driver::LearnOnly() {
  while (!learner_.learned()) {
    const std::string where = "learning frame " + std::to_string(world_->frame());
    if (world_->phase() != RunPhase::kLearning) return Status::FailedPrecondition("no model after learning");
    auto wf = world_->Render();
    if (!wf.ok()) return wf.status().WithContext(where);
    auto features = Track(*wf);
    if (!features.ok()) return features.status().WithContext(where);
    if (Status s = Learn(*features); !s.ok()) return s.WithContext(where);
    (void)world_->Advance(Vector6d::Zero(), false);
  }
  NRMC_ASSIGN_OR_RETURN(std::unique_ptr<MotionModel> motion, MakeMotion(c_.motion, c_.object));
  return Learning{learner_.current()->model, learner_.training(), world_->calibrated_camera(), std::move(motion),
                  world_->object_model()};
}

}  // namespace

Result<SimulationResult> RunSimulation(const SimulationConfig& config) {
  NRMC_RETURN_IF_ERROR(ValidateSimulationConfig(config));
  Driver driver(config);
  NRMC_RETURN_IF_ERROR(driver.Init());
  return driver.Run();
}

Result<Learning> LearnFromReference(const SimulationConfig& config) {
  NRMC_RETURN_IF_ERROR(ValidateSimulationConfig(config));
  Driver driver(config);
  NRMC_RETURN_IF_ERROR(driver.Init());
  return driver.LearnOnly();
}

}  // namespace nrmc
