#include "core/closed_loop.h"

#include <cmath>
#include <cstdio>
#include <deque>
#include <limits>
#include <memory>
#include <optional>

#include "core/random.h"

namespace nrmc {
namespace {

// One run's state; the phases are its methods.
class Loop {
 public:
  Loop(const SimulationConfig& config, std::unique_ptr<MotionModel> motion)
      : c_(config), motion_(std::move(motion)), tracker_(TrackerForRate(config.tracker, config.frame_rate_hz)),
        dt_(1.0 / config.frame_rate_hz),
        k_est_(PerturbedIntrinsics(config.camera, config.intrinsics_error, config.seed ^ 0x6b65ull)),
        mean_shape_(MeanShape(*motion_, 0, config.learn_seconds)) {}

  Result<SimulationResult> Run();
  // Runs the learning phase only and hands over what it learned.
  Result<Learning> LearnOnly();

 private:
  // Renders the true projections `px` of frame k seen from pose T, detects and
  // tracks them; returns the measured pixels by id.
  Result<Eigen::Matrix2Xd> Observe(int k, const Pose& T, const Eigen::Matrix2Xd& px);
  Result<Eigen::MatrixXd> Learn(int frames);
  Status Cancel(int first, int frames);
  // Object-caused feature velocity over [t0, t1] seen from T (predicted, or true for the oracle).
  Result<Eigen::VectorXd> ObjectVelocity(double t0, double t1, const Pose& T) const;
  double Horizon() const { return c_.horizon_s > 0 ? c_.horizon_s : (1 + c_.delay_frames) * dt_; }
  int LearnFrames() const { return static_cast<int>(std::lround(c_.learn_seconds * c_.frame_rate_hz)); }

  const SimulationConfig& c_;
  std::unique_ptr<MotionModel> motion_;
  FeatureTracker tracker_;
  double dt_;
  Intrinsics k_est_;
  Eigen::Matrix3Xd mean_shape_;  // the partial 3-D model
  std::optional<AppearanceModel> model_;
  std::unique_ptr<ViewPredictor> predictor_;
  SimulationResult r_;
};

Result<Eigen::Matrix2Xd> Loop::Observe(int k, const Pose& T, const Eigen::Matrix2Xd& px) {
  std::vector<Eigen::Vector2d> centres(px.cols());
  for (Eigen::Index i = 0; i < px.cols(); ++i) centres[i] = px.col(i);
  NRMC_ASSIGN_OR_RETURN(cv::Mat image, RenderBlobs(centres, c_.render, Mix64(c_.seed) ^ Mix64(k)));
  NRMC_ASSIGN_OR_RETURN(std::vector<Detection> detections, DetectBlobs(image, c_.detect));
  if (!tracker_.initialized()) {
    // Ids come from the partial 3-D model: its projection with the believed camera.
    NRMC_ASSIGN_OR_RETURN(Eigen::Matrix2Xd model_px, ProjectPixels(k_est_, T, mean_shape_));
    std::vector<Eigen::Vector2d> templ(model_px.cols());
    for (Eigen::Index i = 0; i < model_px.cols(); ++i) templ[i] = model_px.col(i);
    NRMC_RETURN_IF_ERROR(tracker_.Initialize(templ, detections));
  }
  NRMC_ASSIGN_OR_RETURN(std::vector<TrackedFeature> tracked, tracker_.Update(detections));
  Eigen::Matrix2Xd out(2, static_cast<Eigen::Index>(tracked.size()));
  for (const TrackedFeature& f : tracked) {
    if (!f.valid)
      return Status::FailedPrecondition("feature " + std::to_string(f.id) + " lost for " +
                                        std::to_string(f.frames_lost) + " frames");
    if (!f.measured) ++r_.lost_feature_frames;
    out.col(f.id) = f.px;
  }
  return out;
}

Result<Eigen::MatrixXd> Loop::Learn(int frames) {
  Eigen::MatrixXd appearances(2 * motion_->size(), frames);
  for (int k = 0; k < frames; ++k) {
    auto px_true = ProjectPixels(c_.camera, c_.reference_pose, motion_->Points(k * dt_));
    auto px = px_true.ok() ? Observe(k, c_.reference_pose, *px_true) : px_true;
    if (!px.ok()) return px.status().WithContext("learning frame " + std::to_string(k));
    appearances.col(k) = Flatten(PixelsToNormalized(k_est_, *px));
  }
  auto model = LearnAppearanceModel(appearances, dt_, c_.learn);
  if (!model.ok()) return model.status();
  model_.emplace(std::move(model).value());
  const Subspace& s = model_->subspace;
  r_.k = s.k();
  r_.energy_kept = s.EnergyFraction(s.k());
  for (int i = 1; i <= std::min<int>(5, static_cast<int>(s.eigenvalues.size())); ++i)
    r_.cumulative_energy.push_back(s.EnergyFraction(i));
  r_.period_estimated_s = model_->manifold.period();
  r_.manifold_fit_rms = model_->manifold.fit_rms();
  return appearances;
}

Result<Eigen::VectorXd> Loop::ObjectVelocity(double t0, double t1, const Pose& T) const {
  if (c_.control.mode != ControlMode::kOracle) return predictor_->FeatureVelocity(t0, t1, T);
  return TrueFeatureVelocity(*motion_, T, t0, t1, dt_);
}

Status Loop::Cancel(int first, int frames) {
  Pose T = c_.working_pose;
  const Pose T_start = T;
  // The camera was moved to the working pose: register the features again.
  if (!T.isApprox(c_.reference_pose, 1e-12)) tracker_ = FeatureTracker(TrackerForRate(c_.tracker, c_.frame_rate_hz));
  NRMC_ASSIGN_OR_RETURN(DepthEstimator depth, DepthEstimator::Make(c_.depth, mean_shape_));
  Eigen::Matrix2Xd xy_desired, px_desired_true;
  std::deque<Vector6d> pending(static_cast<size_t>(c_.delay_frames), Vector6d::Zero());
  double sum_r2 = 0, sum_p2 = 0, sum_e2 = 0;
  int metric_frames = 0, predicted_frames = 0;
  RhoWindows windows(first * dt_ + c_.settle_seconds, (first + frames) * dt_, c_.late_window_s, c_.motion.change);
  for (int k = first; k < first + frames; ++k) {
    const double t = k * dt_;
    const std::string where = "cancelling frame " + std::to_string(k);
    const Eigen::Matrix3Xd p_w = motion_->Points(t);
    auto px_true = ProjectPixels(c_.camera, T, p_w);
    auto px_passive = ProjectPixels(c_.camera, T_start, p_w);
    if (!px_true.ok() || !px_passive.ok()) return (px_true.ok() ? px_passive : px_true).status().WithContext(where);
    auto px = Observe(k, T, *px_true);
    if (!px.ok()) return px.status().WithContext(where);
    const Eigen::Matrix2Xd xy = PixelsToNormalized(k_est_, *px);
    if (k == first) {
      xy_desired = xy;
      px_desired_true = *px_true;
    }
    auto z = depth.Depths(T, p_w, static_cast<uint64_t>(k));
    if (!z.ok()) return z.status().WithContext(where);
    // A frame whose mapping fails (e.g. a wild depth reading puts a point
    // behind the reference camera) is skipped: the phase coasts on its rate.
    auto obs = predictor_->Observe(xy, *z, T, t);
    if (!obs.ok()) ++r_.rejected_observations;
    const double phase = obs.ok() ? obs->phase : predictor_->predictor().tracker().PhaseAt(t);
    // Prediction error: the reference-view appearance one frame ahead against the truth.
    auto truth_next = ProjectPixels(c_.camera, c_.reference_pose, motion_->Points(t + dt_));
    double prediction_error = std::numeric_limits<double>::quiet_NaN();
    if (truth_next.ok()) {
      const Eigen::VectorXd predicted = predictor_->predictor().PredictAppearance(t + dt_);
      prediction_error = RmsDistance(NormalizedToPixels(c_.camera, Unflatten(predicted)), *truth_next);
    }
    ControlInput in;
    in.xy = xy;
    in.xy_desired = xy_desired;
    in.depth = *z;
    for (const Vector6d& v : pending) in.committed += v * dt_;
    if (c_.control.mode == ControlMode::kPredictive || c_.control.mode == ControlMode::kOracle) {
      // Feed-forward: the object's motion over the frame interval this twist
      // will act on, ending at t + h; lead: its motion until then.
      const double t1 = t + Horizon(), t0 = t1 - dt_;
      // Without a usable prediction (no frame mapped yet, or the mapping back
      // fails) this frame falls back to feedback alone.
      auto ff = ObjectVelocity(t0, t1, T);
      auto lead = t0 > t + 0.5 * dt_ ? ObjectVelocity(t, t0, T)
                                                             : Result<Eigen::VectorXd>(Eigen::VectorXd());
      if (ff.ok() && lead.ok()) {
        in.feedforward = std::move(ff).value();
        if (lead->size() > 0) in.object_lead = *lead * (t0 - t);
      } else {
        in.feedforward = Eigen::VectorXd::Zero(2 * motion_->size());
        ++r_.feedforward_skipped;
      }
    }
    auto out = ComputeTwist(in, c_.control);
    if (!out.ok()) return out.status().WithContext(where);
    if (out->limited) ++r_.limited_frames;
    pending.push_back(out->twist);
    const Vector6d applied = pending.front();
    pending.pop_front();

    const double residual = RmsDistance(*px_true, px_desired_true), passive = RmsDistance(*px_passive, px_desired_true);
    r_.max_residual_px = std::max(r_.max_residual_px, residual);
    if (t - first * dt_ >= c_.settle_seconds) {
      sum_r2 += residual * residual;
      sum_p2 += passive * passive;
      ++metric_frames;
      windows.Add(t, residual, passive);
      if (std::isfinite(prediction_error)) {
        sum_e2 += prediction_error * prediction_error;
        ++predicted_frames;
      }
    }
    if (c_.record_trace) r_.trace.push_back({t, residual, passive, prediction_error, phase, applied});
    T = IntegrateTwist(T, applied, dt_);
  }
  if (metric_frames == 0) return Status::InvalidArgument("no cancelling frames after settle_seconds");
  r_.residual_rms_px = std::sqrt(sum_r2 / metric_frames);
  r_.passive_rms_px = std::sqrt(sum_p2 / metric_frames);
  r_.prediction_rms_px = predicted_frames ? std::sqrt(sum_e2 / predicted_frames) : 0.0;
  r_.ratio = r_.passive_rms_px > 0 ? r_.residual_rms_px / r_.passive_rms_px : 0.0;
  r_.ratio_db = 20 * std::log10(std::max(r_.ratio, 1e-12));
  r_.reacquisitions = predictor_->predictor().tracker().reacquisitions();
  windows.Fill(&r_);
  return Status::Ok();
}

Result<SimulationResult> Loop::Run() {
  const int learn_frames = LearnFrames();
  const int cancel_frames = static_cast<int>(std::lround(c_.cancel_seconds * c_.frame_rate_hz));
  NRMC_ASSIGN_OR_RETURN(Eigen::MatrixXd appearances, Learn(learn_frames));
  predictor_ = std::make_unique<ViewPredictor>(&*model_, c_.phase, c_.reference_pose);
  // Warm the phase tracker on the last learning frames (acquisition window).
  for (int k = std::max(0, learn_frames - c_.phase.window_frames); k < learn_frames; ++k)
    NRMC_RETURN_IF_ERROR(predictor_->ObserveReference(appearances.col(k), k * dt_).status());
  NRMC_RETURN_IF_ERROR(Cancel(learn_frames, cancel_frames));
  r_.motion = motion_->kind();
  r_.mode = ControlModeName(c_.control.mode);
  r_.frames = learn_frames + cancel_frames;
  r_.learn_frames = learn_frames;
  r_.cancel_frames = cancel_frames;
  r_.points = motion_->size();
  r_.period_true_s = motion_->NominalPeriod();
  return std::move(r_);
}

Result<Learning> Loop::LearnOnly() {
  NRMC_ASSIGN_OR_RETURN(Eigen::MatrixXd appearances, Learn(LearnFrames()));
  return Learning{std::move(*model_), std::move(appearances), k_est_, std::move(motion_), mean_shape_};
}

}  // namespace

Result<SimulationResult> RunSimulation(const SimulationConfig& config) {
  NRMC_RETURN_IF_ERROR(ValidateSimulationConfig(config));
  NRMC_ASSIGN_OR_RETURN(std::unique_ptr<MotionModel> motion, MakeMotion(config.motion, config.object));
  Loop loop(config, std::move(motion));
  return loop.Run();
}

Result<Learning> LearnFromReference(const SimulationConfig& config) {
  NRMC_RETURN_IF_ERROR(ValidateSimulationConfig(config));
  NRMC_ASSIGN_OR_RETURN(std::unique_ptr<MotionModel> motion, MakeMotion(config.motion, config.object));
  Loop loop(config, std::move(motion));
  return loop.LearnOnly();
}

}  // namespace nrmc
