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
    if (c_.compensate_delay)
      for (const Vector6d& v : pending) in.committed += v * dt_;
    if (c_.control.mode == ControlMode::kPredictive || c_.control.mode == ControlMode::kOracle) {
      // Feed-forward: the object's motion over the frame interval this twist
      // will act on, ending at t + h; lead: its motion until then.
      const double t1 = t + Horizon(), t0 = t1 - dt_;
      // Without a usable prediction (no frame mapped yet, or the mapping back
      // fails) this frame falls back to feedback alone.
      auto ff = ObjectVelocity(t0, t1, T);
      auto lead = c_.compensate_delay && t0 > t + 0.5 * dt_ ? ObjectVelocity(t, t0, T)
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

double RmsDistance(const Eigen::Matrix2Xd& a, const Eigen::Matrix2Xd& b) {
  return std::sqrt((a - b).colwise().squaredNorm().mean());
}

Eigen::VectorXd TrueFeatureVelocity(const MotionModel& motion, const Pose& T, double t0, double t1, double dt) {
  const int steps = std::max(1, static_cast<int>(std::lround((t1 - t0) / dt)));
  Eigen::VectorXd v = Eigen::VectorXd::Zero(2 * motion.size());
  for (int i = 0; i < steps; ++i) {
    const double tm = t0 + (i + 0.5) * (t1 - t0) / steps;
    // d/dt (X/Z, Y/Z) of the points moving with their velocity, camera static.
    const Eigen::Matrix3Xd p = ToCamera(T, motion.Points(tm));
    const Eigen::Matrix3Xd vel = T.linear() * motion.Velocities(tm);
    Eigen::Matrix2Xd xy_dot(2, p.cols());
    for (Eigen::Index j = 0; j < p.cols(); ++j) {
      const double z = p(2, j);
      xy_dot(0, j) = (vel(0, j) - p(0, j) / z * vel(2, j)) / z;
      xy_dot(1, j) = (vel(1, j) - p(1, j) / z * vel(2, j)) / z;
    }
    v += Flatten(xy_dot);
  }
  return Eigen::VectorXd(v / steps);
}

Status ValidateSimulationConfig(const SimulationConfig& c) {
  NRMC_RETURN_IF_ERROR(c.camera.Validate());
  auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  if (!positive(c.frame_rate_hz) || c.frame_rate_hz > 10000)
    return Status::InvalidArgument("frame_rate_hz = " + std::to_string(c.frame_rate_hz) + " is out of range (0, 10000]");
  if (!positive(c.learn_seconds)) return Status::InvalidArgument("learn_seconds must be > 0");
  if (!positive(c.cancel_seconds)) return Status::InvalidArgument("cancel_seconds must be > 0");
  const double learn_frames = std::round(c.learn_seconds * c.frame_rate_hz);
  if (learn_frames < 2.0 * c.learn.manifold.knots)
    return Status::InvalidArgument("learn_seconds = " + std::to_string(c.learn_seconds) + " at " +
                                   std::to_string(c.frame_rate_hz) + " Hz gives " + std::to_string(int(learn_frames)) +
                                   " frames, too few for a " + std::to_string(c.learn.manifold.knots) +
                                   "-knot manifold (need >= 2 per knot)");
  if (!(c.settle_seconds >= 0 && c.settle_seconds < c.cancel_seconds))
    return Status::InvalidArgument("settle_seconds must be in [0, cancel_seconds)");
  if (c.delay_frames < 0 || c.delay_frames > 10000) return Status::InvalidArgument("delay_frames must be in [0, 10000]");
  if (!(c.horizon_s >= 0) || !std::isfinite(c.horizon_s)) return Status::InvalidArgument("horizon_s must be >= 0");
  if (!(c.intrinsics_error >= 0 && c.intrinsics_error < 0.5))
    return Status::InvalidArgument("intrinsics_error must be in [0, 0.5)");
  if (c.render.width != c.camera.width || c.render.height != c.camera.height)
    return Status::InvalidArgument("render size must equal the camera's image size");
  NRMC_RETURN_IF_ERROR(CheckFinite(c.reference_pose.matrix(), "reference_pose"));
  NRMC_RETURN_IF_ERROR(CheckFinite(c.working_pose.matrix(), "working_pose"));
  return ValidateControlOptions(c.control);
}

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

RhoWindows::RhoWindows(double metric_start_t, double end_t, double late_window_s, const MotionChange& change)
    : start_(metric_start_t),
      end_(end_t),
      late_from_(std::max(metric_start_t, end_t - late_window_s)),
      change_at_(change.at_s),
      after_from_(change.at_s + change.transition_s) {}

double RhoWindows::Sums::Rho() const { return p2 > 0 ? std::sqrt(r2 / p2) : 0.0; }

void RhoWindows::Add(double t, double residual_px, double passive_px) {
  if (t < start_) return;
  // A frame time within 1e-9 s of a boundary belongs to the later window (k * dt rounding).
  if (t >= late_from_ - 1e-9) late_.Add(residual_px, passive_px);
  if (change_at_ < 0) return;
  if (t < change_at_ - 1e-9) before_.Add(residual_px, passive_px);
  if (t >= after_from_ - 1e-9) after_.Add(residual_px, passive_px);
}

void RhoWindows::Fill(SimulationResult* r) const {
  r->rho_late = late_.Rho();
  r->motion_changes = change_at_ >= 0;
  r->rho_before_change = before_.Rho();
  r->rho_after_change = after_.Rho();
}

JsonObject SummaryJson(const SimulationResult& r) {
  JsonObject j;
  j.Add("motion", r.motion).Add("mode", r.mode).Add("frames", r.frames).Add("learn_frames", r.learn_frames);
  j.Add("cancel_frames", r.cancel_frames).Add("points", r.points).Add("k", r.k);
  j.Add("energy_kept", r.energy_kept).Add("cumulative_energy", r.cumulative_energy);
  j.Add("period_true_s", r.period_true_s).Add("period_estimated_s", r.period_estimated_s);
  j.Add("manifold_fit_rms", r.manifold_fit_rms);
  j.Add("residual_rms_px", r.residual_rms_px).Add("passive_rms_px", r.passive_rms_px);
  j.Add("ratio", r.ratio).Add("ratio_db", r.ratio_db).Add("prediction_rms_px", r.prediction_rms_px);
  j.Add("max_residual_px", r.max_residual_px).Add("limited_frames", r.limited_frames);
  j.Add("lost_feature_frames", r.lost_feature_frames).Add("reacquisitions", r.reacquisitions);
  j.Add("rejected_observations", r.rejected_observations).Add("feedforward_skipped", r.feedforward_skipped);
  j.Add("rho_late", r.rho_late);
  if (r.motion_changes) j.Add("rho_before_change", r.rho_before_change).Add("rho_after_change", r.rho_after_change);
  return j;
}

std::string SummaryText(const SimulationResult& r) {
  char buf[1024];
  std::snprintf(buf, sizeof(buf),
                "motion %s, mode %s: %d frames (%d learning, %d cancelling), %d points\n"
                "  subspace: k = %d holding %.4f of the energy; period %.4f s (true %.4f s)\n"
                "  residual RMS %.3f px vs passive %.3f px: rho = %.4f (%.1f dB)\n"
                "  one-frame prediction error %.4f px RMS; max residual %.2f px\n",
                r.motion.c_str(), r.mode.c_str(), r.frames, r.learn_frames, r.cancel_frames, r.points, r.k,
                r.energy_kept, r.period_estimated_s, r.period_true_s, r.residual_rms_px, r.passive_rms_px, r.ratio,
                r.ratio_db, r.prediction_rms_px, r.max_residual_px);
  std::string text = buf;
  if (r.motion_changes) {
    std::snprintf(buf, sizeof(buf), "  motion change: rho %.4f before, %.4f after the change; %.4f in the late window\n",
                  r.rho_before_change, r.rho_after_change, r.rho_late);
    text += buf;
  }
  return text;
}

}  // namespace nrmc
