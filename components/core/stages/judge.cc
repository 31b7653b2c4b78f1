#include "core/stages/judge.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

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
  if (r.motion_changes) {
    std::snprintf(buf, sizeof(buf), "  motion change: rho %.4f before, %.4f after the change; %.4f in the late window\n",
                  r.rho_before_change, r.rho_after_change, r.rho_late);
    text += buf;
  }
  return text;
}

}  // namespace nrmc
