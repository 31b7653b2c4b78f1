#include "core/stages/predictor_stage.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>

#include "core/camera.h"

namespace nrmc {

// The view predictor points at the model: they live and go together, so a
// swap never leaves a predictor over a freed model.
struct PredictorStage::Active {
  Active(AppearanceModel m, const PhaseTrackerOptions& options, const Pose& reference_pose,
         const ManifoldDepthOptions& depth)
      : model(std::move(m)), reference_pose(reference_pose), predictor(&model, options, reference_pose, depth) {}
  Active(const Active&) = delete;
  Active& operator=(const Active&) = delete;
  AppearanceModel model;
  Pose reference_pose;
  ViewPredictor predictor;
};

std::vector<int> AheadFrames(double rate_hz) {
  std::vector<int> frames;
  for (double h : kAheadHorizonsS) frames.push_back(std::max(1, static_cast<int>(std::lround(h * rate_hz))));
  return frames;
}

PredictorStage::PredictorStage(PredictorStageOptions options)
    : options_(std::move(options)), ahead_frames_(AheadFrames(options_.rate_hz)) {}
PredictorStage::~PredictorStage() = default;

void PredictorStage::Log(bool trigger, std::string text) { log_.push_back({trigger, std::move(text)}); }

std::vector<PredictorLogLine> PredictorStage::TakeLog() { return std::exchange(log_, {}); }

std::optional<UpdateRequest> PredictorStage::TakeRequest() { return std::exchange(request_, std::nullopt); }

Result<std::vector<Prediction>> PredictorStage::OnModel(VersionedModel m) {
  const int dim = m.model.subspace.dim();
  if (points_ > 0 && dim != 2 * points_)
    return Status::InvalidArgument("dim " + std::to_string(dim) + " for " + std::to_string(points_) + " points");
  if (!active_) return Adopt(std::move(m));
  const std::string v = "model v" + std::to_string(m.version);
  const std::string current = "the current v" + std::to_string(model_version_);
  if (m.version == model_version_) return std::vector<Prediction>{};  // a repeat (latched, a restarted learner)
  if (m.version < model_version_) return Status::InvalidArgument(v + " is older than " + current + " (a replay?)");
  // An update keeps the dimension, the knots and the reference pose (core/model_update.h).
  const AppearanceModel& now = active_->model;
  if (m.model.manifold.knots() != now.manifold.knots())
    return Status::InvalidArgument(v + " has " + std::to_string(m.model.manifold.knots()) + " knots, " + current +
                                   " " + std::to_string(now.manifold.knots()) + " (an update keeps them)");
  if (m.reference_pose.matrix() != active_->reference_pose.matrix())
    return Status::InvalidArgument(v + " has another reference pose than " + current + " (an update keeps it)");
  if (m.version != model_version_ + 1 && m.version != announced_version_) {
    const std::string why = v + " does not follow " + current + " (expected v" + std::to_string(model_version_ + 1) +
                            " or one the learner's reply names)";
    if (!ahead_ || m.version >= ahead_->version) ahead_ = std::move(m);
    return Status::InvalidArgument(why + "; kept aside until a reply names it");
  }
  return Adopt(std::move(m));
}

Result<std::vector<Prediction>> PredictorStage::Adopt(VersionedModel m) {
  const int dim = m.model.subspace.dim();
  if (ahead_ && ahead_->version <= m.version) ahead_.reset();
  // The new model and its predictor are built first and replace the old pair
  // at once (between frames).
  auto next = std::make_unique<Active>(std::move(m.model), options_.phase, m.reference_pose, options_.depth);
  // An update keeps the phase origin and the pose: the depths along the manifold carry over.
  if (active_) next->predictor.InheritDepth(active_->predictor);
  if (options_.fourier_ekf) {
    std::optional<FourierEkf> f = active_ ? active_->predictor.mutable_predictor().TakeFourierEkf() : std::nullopt;
    if (!f) {
      Eigen::MatrixXd a(dim, static_cast<Eigen::Index>(learning_.size()));
      Eigen::VectorXd times(a.cols());
      for (Eigen::Index j = 0; j < a.cols(); ++j) {
        a.col(j) = learning_[j].first;
        times(j) = learning_[j].second;
      }
      auto learned = FourierEkf::Learn(a, times, options_.fourier);
      if (!learned.ok()) return learned.status().WithContext("predictor (Fourier-EKF baseline)");
      f.emplace(std::move(learned).value());
      char line[160];
      std::snprintf(line, sizeof(line), "Fourier-EKF baseline learned from %d frames (periods %.4f and %.4f s)",
                    static_cast<int>(a.cols()), f->period_fast(), f->period_slow());
      Log(false, line);
    }
    next->predictor.mutable_predictor().UseFourierEkf(std::move(*f));
  }
  // Warm the phase tracker on the latest frames: cancelling ones after an update, else the learning window.
  const auto& warm = recent_.empty() ? warm_ : recent_;
  int warmed = 0;
  for (const auto& [a, t] : warm)
    if (next->predictor.ObserveReference(a, t).ok()) ++warmed;
  active_ = std::move(next);
  model_version_ = m.version;
  points_ = dim / 2;
  predicted_frame_ = -1;  // no error against a prediction of the old model
  char line[200];
  std::snprintf(line, sizeof(line), "model v%u (k = %d, period %.4f s); phase tracker warmed on %d %s frames",
                model_version_, active_->model.subspace.k(), active_->model.manifold.period(), warmed,
                recent_.empty() ? "learning" : "recent");
  Log(false, line);
  if (holding_ && model_version_ > awaited_version_ && trigger_ && trigger_->state() != UpdateTrigger::State::kInFlight)
    holding_ = false;
  return Drain();
}

Result<std::vector<Prediction>> PredictorStage::OnFeatures(const FeatureFrame& f) {
  const int n = static_cast<int>(f.px.cols());
  if (points_ > 0 && n != points_)
    return Status::InvalidArgument("frame " + std::to_string(f.camera.frame) + ": " + std::to_string(n) +
                                   " points, expected " + std::to_string(points_));
  if (points_ <= 0) points_ = n;
  std::vector<Prediction> out;
  if (f.camera.phase == RunPhase::kCancelling) {
    if (!active_ || holding_ || !waiting_.empty()) {
      waiting_.push_back(f);
    } else {
      NRMC_ASSIGN_OR_RETURN(std::optional<Prediction> p, Process(f));
      if (p) out.push_back(std::move(*p));
    }
  } else if (f.camera.phase != RunPhase::kDone && f.all_valid) {
    warm_.emplace_back(Flatten(f.Normalized()), f.camera.t);
    while (static_cast<int>(warm_.size()) > options_.phase.window_frames) warm_.pop_front();
    if (options_.fourier_ekf && f.camera.phase == RunPhase::kLearning && !active_)
      learning_.emplace_back(warm_.back());
  }
  NRMC_ASSIGN_OR_RETURN(std::vector<Prediction> drained, Drain());
  for (Prediction& p : drained) out.push_back(std::move(p));
  return out;
}

Result<std::vector<Prediction>> PredictorStage::Drain() {
  std::vector<Prediction> out;
  while (!waiting_.empty() && active_ && !holding_) {
    const FeatureFrame f = std::move(waiting_.front());
    waiting_.pop_front();
    NRMC_ASSIGN_OR_RETURN(std::optional<Prediction> p, Process(f));
    if (p) out.push_back(std::move(*p));
  }
  return out;
}

Result<std::optional<Prediction>> PredictorStage::Process(const FeatureFrame& f) {
  const int64_t k = static_cast<int64_t>(f.camera.frame);
  if (k == last_frame_ && last_) {  // a resend: the same answer
    Prediction p = *last_;
    p.resend = true;
    return std::optional<Prediction>(std::move(p));
  }
  if (k <= last_frame_) return std::optional<Prediction>();
  const double dt = 1.0 / options_.rate_hz, t = f.camera.t;
  const double h = options_.horizon_s;
  const Pose& T = f.camera.pose;
  ViewPredictor& vp = active_->predictor;
  Prediction p;
  p.frame = f.camera.frame;
  p.t = t;
  p.model_version = model_version_;
  auto obs = f.all_valid ? vp.Observe(f.Normalized(), f.camera.depth, T, t)
                         : Result<Observation>(Status::FailedPrecondition("a feature is lost"));
  p.observed = obs.ok();
  if (!obs.ok()) ++rejected_;
  const AppearancePredictor& tracker = vp.predictor();
  p.phase = obs.ok() ? obs->phase : tracker.PhaseAt(t);
  p.rate_hz = tracker.rate();
  if (vp.predictor().ready()) {
    p.predicted_reference = vp.predictor().PredictAppearance(t + dt);
    const std::vector<int>& ahead = ahead_frames_;
    p.predicted_ahead.resize(p.predicted_reference.size(), static_cast<Eigen::Index>(ahead.size()));
    for (size_t h = 0; h < ahead.size(); ++h)
      p.predicted_ahead.col(static_cast<Eigen::Index>(h)) = vp.predictor().PredictAppearance(t + ahead[h] * dt);
    // The interval the twist acts on ends at t + h; before it, the object's lead.
    const double t1 = t + h, t0 = t1 - dt;
    auto ff = vp.FeatureVelocity(t0, t1, T);
    auto lead = t0 > t + 0.5 * dt ? vp.FeatureVelocity(t, t0, T) : Result<Eigen::VectorXd>(Eigen::VectorXd());
    if (ff.ok() && lead.ok()) {
      p.feedforward = *ff;
      if (lead->size() > 0) p.lead = *lead * (t0 - t);
    }
  }
  if (obs.ok()) {
    recent_.emplace_back(vp.reference_appearance(), t);
    while (static_cast<int>(recent_.size()) > options_.phase.window_frames) recent_.pop_front();
    // The trigger watches the settled loop only (the metric's window too).
    const bool settled = t - static_cast<double>(f.camera.cancel_start) * dt >= options_.settle_s;
    if (options_.update_enabled && settled) CheckPrediction(f);
    if (p.predicted_reference.size() > 0) {
      predicted_next_ = p.predicted_reference;
      predicted_frame_ = k + 1;
    }
  } else {
    predicted_frame_ = -1;
  }
  p.rejected_observations = rejected_;
  p.reacquisitions = static_cast<uint32_t>(tracker.reacquisitions());
  last_frame_ = k;
  last_ = p;
  return std::optional<Prediction>(std::move(p));
}

void PredictorStage::CheckPrediction(const FeatureFrame& f) {
  // The learner does not update a two-rhythm model incrementally
  // (docs/design.md, "Two rhythms"): no trigger, so no request it would
  // refuse (in lockstep the frames would wait for the refusal).
  if (active_->model.torus) {
    if (!trigger_off_) Log(true, "not watching the prediction error: a two-rhythm model is not updated incrementally");
    trigger_off_ = true;
    return;
  }
  if (!trigger_) {
    // The view mapping's bias varies with the phase: a window of one period has a steady RMS.
    UpdateTriggerOptions options = options_.trigger;
    if (options.window_frames == 0)
      options.window_frames = std::clamp(
          static_cast<int>(std::lround(active_->model.manifold.period() * options_.rate_hz)), 1, options.request_frames);
    trigger_.emplace(options);
    Log(true, "watching the prediction error over windows of " + std::to_string(options.window_frames) + " frames");
  }
  const int64_t k = static_cast<int64_t>(f.camera.frame);
  const Eigen::VectorXd& actual = active_->predictor.reference_appearance();
  double error_px = -1;
  if (predicted_frame_ == k && predicted_next_.size() == actual.size()) {
    // RMS over the points of the pixel distance (normalised -> pixels with the calibrated K).
    const Intrinsics& K = f.camera.intrinsics;
    double sum = 0;
    for (Eigen::Index i = 0; i + 1 < actual.size(); i += 2) {
      const double du = (actual(i) - predicted_next_(i)) * K.fx, dv = (actual(i + 1) - predicted_next_(i + 1)) * K.fy;
      sum += du * du + dv * dv;
    }
    error_px = std::sqrt(sum / (actual.size() / 2));
  }
  const UpdateTrigger::Event e = trigger_->Observe(actual, f.camera.t, error_px);
  if (e == UpdateTrigger::Event::kNone) return;
  Log(true, trigger_->last_decision());
  if (e != UpdateTrigger::Event::kRequest) return;
  request_ = UpdateRequest{.base_version = model_version_,
                           .appearances = trigger_->batch(),
                           .times = trigger_->batch_times(),
                           .error_px = trigger_->windowed_error_px(),
                           .reason = "persistent prediction error at t = " + std::to_string(f.camera.t) + " s"};
  if (options_.hold_for_update) {
    holding_ = true;
    awaited_version_ = model_version_;
  }
}

Result<std::vector<Prediction>> PredictorStage::OnUpdateOutcome(bool ok, const std::string& what,
                                                                uint32_t new_version) {
  if (!trigger_) return Status::FailedPrecondition("no update request in flight");
  if (ok && new_version > 0) awaited_version_ = std::max(awaited_version_, new_version - 1);
  if (ok) announced_version_ = new_version;
  trigger_->Completed(ok, what);
  Log(true, trigger_->last_decision());
  if (ok && ahead_ && ahead_->version == new_version && new_version > model_version_) {
    VersionedModel m = std::move(*ahead_);
    ahead_.reset();
    return Adopt(std::move(m));  // lets the frames go (its model is here)
  }
  // A failed update lets the frames go at once; a good one when its model is here.
  if (holding_ && (!ok || model_version_ > awaited_version_)) {
    holding_ = false;
    return Drain();
  }
  return std::vector<Prediction>{};
}

}  // namespace nrmc
