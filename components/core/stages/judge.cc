#include "core/stages/judge.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <limits>

#include "core/stages/predictor_stage.h"

namespace nrmc {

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

Judge::Judge(const MotionModel* motion, const Intrinsics& true_camera, const Pose& reference_pose, double rate_hz,
             double settle_s, double late_window_s, const MotionChange& change)
    : motion_(motion),
      true_k_(true_camera),
      reference_pose_(reference_pose),
      dt_(1.0 / rate_hz),
      settle_s_(settle_s),
      late_window_s_(late_window_s),
      change_(change),
      ahead_frames_(AheadFrames(rate_hz)),
      ahead_e2_(ahead_frames_.size(), 0.0),
      ahead_count_(ahead_frames_.size(), 0) {}

void Judge::AddFrame(int64_t k, int64_t first_cancel, int64_t cancel_frames, double residual_px, double passive_px) {
  if (first_cancel < 0 || k < first_cancel) return;
  max_residual_ = std::max(max_residual_, residual_px);
  // k * dt - first * dt, not (k - first) * dt: the rounding camera-sim always had.
  const double t = k * dt_;
  if (t - first_cancel * dt_ < settle_s_) return;
  sum_r2_ += residual_px * residual_px;
  sum_p2_ += passive_px * passive_px;
  ++metric_frames_;
  // The window is known once cancelling has begun (it can begin late: waiting for the model).
  if (!windows_)
    windows_.emplace(first_cancel * dt_ + settle_s_, (first_cancel + cancel_frames) * dt_, late_window_s_, change_);
  windows_->Add(t, residual_px, passive_px);
}

double Judge::PredictionError(int64_t frame, const Eigen::VectorXd& predicted_reference) const {
  return PredictionError(frame, predicted_reference, 1);
}

double Judge::PredictionError(int64_t frame, const Eigen::VectorXd& predicted, int ahead) const {
  if (predicted.size() == 0 || predicted.size() != 2 * motion_->size()) return std::numeric_limits<double>::quiet_NaN();
  auto truth = ProjectPixels(true_k_, reference_pose_, motion_->Points((frame + ahead) * dt_));
  if (!truth.ok()) return std::numeric_limits<double>::quiet_NaN();
  return RmsDistance(NormalizedToPixels(true_k_, Unflatten(predicted)), *truth);
}

void Judge::AddPrediction(int64_t frame, int64_t first_cancel, const Eigen::VectorXd& predicted_reference,
                          const Eigen::MatrixXd& predicted_ahead) {
  if (first_cancel < 0 || frame < first_cancel || (frame - first_cancel) * dt_ < settle_s_) return;
  const double e = PredictionError(frame, predicted_reference);
  if (!std::isfinite(e)) return;
  sum_e2_ += e * e;
  ++predicted_frames_;
  if (predicted_ahead.cols() != static_cast<Eigen::Index>(ahead_frames_.size())) return;
  for (size_t h = 0; h < ahead_frames_.size(); ++h) {
    const double eh = PredictionError(frame, predicted_ahead.col(static_cast<Eigen::Index>(h)), ahead_frames_[h]);
    if (!std::isfinite(eh)) continue;
    ahead_e2_[h] += eh * eh;
    ++ahead_count_[h];
  }
}

void Judge::SetModel(const AppearanceModel& model, uint32_t version, double t) {
  if (version <= model_version_) return;  // a repeat (latched, late joiner) or an older model
  if (model_version_ > 0) ++model_updates_;
  model_version_ = version;
  model_t_ = t;
  const Subspace& s = model.subspace;
  model_part_.k = s.k();
  model_part_.energy_kept = s.EnergyFraction(s.k());
  model_part_.cumulative_energy.clear();
  for (int i = 1; i <= std::min<int>(5, static_cast<int>(s.eigenvalues.size())); ++i)
    model_part_.cumulative_energy.push_back(s.EnergyFraction(i));
  model_part_.period_estimated_s = model.manifold.period();
  model_part_.manifold_fit_rms = model.manifold.fit_rms();
}

Result<SimulationResult> Judge::Summary(const std::string& mode, int64_t frames, int64_t learn_frames,
                                        int64_t cancel_frames, const LoopCounters& counters) const {
  if (metric_frames_ == 0) return Status::InvalidArgument("no cancelling frames after settle_seconds");
  SimulationResult r = model_part_;
  r.motion = motion_->kind();
  r.mode = mode;
  r.learn_frames = static_cast<int>(learn_frames);
  r.cancel_frames = static_cast<int>(cancel_frames);
  r.frames = static_cast<int>(frames);
  r.points = motion_->size();
  r.period_true_s = motion_->NominalPeriod();
  r.residual_rms_px = std::sqrt(sum_r2_ / metric_frames_);
  r.passive_rms_px = std::sqrt(sum_p2_ / metric_frames_);
  r.prediction_rms_px = predicted_frames_ ? std::sqrt(sum_e2_ / predicted_frames_) : 0.0;
  for (size_t h = 0; h < ahead_frames_.size(); ++h)
    r.prediction_ahead_rms_px.push_back(ahead_count_[h] ? std::sqrt(ahead_e2_[h] / ahead_count_[h]) : 0.0);
  r.ratio = r.passive_rms_px > 0 ? r.residual_rms_px / r.passive_rms_px : 0.0;
  r.ratio_db = 20 * std::log10(std::max(r.ratio, 1e-12));
  r.max_residual_px = max_residual_;
  r.limited_frames = counters.limited_frames;
  r.lost_feature_frames = counters.lost_feature_frames;
  r.feedforward_skipped = counters.feedforward_skipped;
  r.rejected_observations = counters.rejected_observations;
  r.reacquisitions = counters.reacquisitions;
  r.model_updates = model_updates_;
  if (windows_) windows_->Fill(&r);
  return r;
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
  j.Add("prediction_ahead_rms_px", r.prediction_ahead_rms_px);  // 50, 150, 200 ms
  j.Add("max_residual_px", r.max_residual_px).Add("limited_frames", r.limited_frames);
  j.Add("lost_feature_frames", r.lost_feature_frames).Add("reacquisitions", r.reacquisitions);
  j.Add("rejected_observations", r.rejected_observations).Add("feedforward_skipped", r.feedforward_skipped);
  j.Add("rho_late", r.rho_late).Add("model_updates", r.model_updates);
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
  for (size_t h = 0; h < r.prediction_ahead_rms_px.size() && h < std::size(kAheadHorizonsS); ++h) {
    std::snprintf(buf, sizeof(buf), "%s%.0f ms %.4f px", h == 0 ? "  prediction error ahead: " : ", ",
                  kAheadHorizonsS[h] * 1e3, r.prediction_ahead_rms_px[h]);
    text += buf;
    if (h + 1 == r.prediction_ahead_rms_px.size()) text += " RMS\n";
  }
  if (r.motion_changes) {
    std::snprintf(buf, sizeof(buf), "  motion change: rho %.4f before, %.4f after the change; %.4f in the late window\n",
                  r.rho_before_change, r.rho_after_change, r.rho_late);
    text += buf;
  }
  return text;
}

}  // namespace nrmc
