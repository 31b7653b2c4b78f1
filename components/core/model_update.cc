#include "core/model_update.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <Eigen/Cholesky>
#include <Eigen/SVD>

#include "core/camera.h"
#include "core/golden.h"

namespace nrmc {
namespace {

// Fewer frames cannot say anything about a period's worth of appearances.
constexpr int kMinFrames = 10;
// An update's frames: at most this many frame periods apart on average (lost frames).
constexpr double kMaxPeriodsPerFrame = 16;

Status Invalid(const std::string& what) { return Status::InvalidArgument("model update: " + what); }


// The periodic cubic B-spline's basis, taken from Manifold itself so there is
// one definition of it: the curve whose control points are the identity has
// the weights of the K control points at phase phi as its value.
class SplineBasis {
 public:
  static Result<SplineBasis> Make(int knots) {
    NRMC_ASSIGN_OR_RETURN(Manifold unit, Manifold::FromControlPoints(Eigen::MatrixXd::Identity(knots, knots), 1.0));
    return SplineBasis(std::move(unit));
  }
  int knots() const { return unit_.knots(); }
  // m x K design matrix: row j holds the weights at phases(j).
  Eigen::MatrixXd Rows(const Eigen::VectorXd& phases) const {
    Eigen::MatrixXd w(phases.size(), knots());
    for (Eigen::Index j = 0; j < phases.size(); ++j) w.row(j) = unit_.Eval(phases(j)).transpose();
    return w;
  }

 private:
  explicit SplineBasis(Manifold unit) : unit_(std::move(unit)) {}
  Manifold unit_;
};

// Least-squares control points (k x K) for samples coeffs (k x m) at the
// design rows w (m x K): Manifold::Fit's normal equations (periodic second
// difference penalty scaled to smoothing x samples per knot) plus, when
// prior_weight > 0, prior_weight ||C - prior||^2.
Eigen::MatrixXd FitControl(const Eigen::MatrixXd& coeffs, const Eigen::MatrixXd& w, double smoothing,
                           const Eigen::MatrixXd& prior, double prior_weight) {
  const int knots = static_cast<int>(w.cols());
  Eigen::MatrixXd normal = w.transpose() * w;
  Eigen::MatrixXd rhs = w.transpose() * coeffs.transpose();
  const double rho = smoothing * static_cast<double>(coeffs.cols()) / knots;
  for (int i = 0; i < knots; ++i) {
    const int idx[3] = {(i + knots - 1) % knots, i, (i + 1) % knots};
    const double d[3] = {1, -2, 1};
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) normal(idx[a], idx[b]) += rho * d[a] * d[b];
  }
  if (prior_weight > 0) {
    normal.diagonal().array() += prior_weight;
    rhs += prior_weight * prior.transpose();
  }
  return normal.ldlt().solve(rhs).transpose();
}

// Phases (t_j - t_0) / period + offset, wrapped.
Eigen::VectorXd Phases(const Eigen::VectorXd& times, double period, double offset) {
  Eigen::VectorXd phases(times.size());
  for (Eigen::Index j = 0; j < times.size(); ++j) phases(j) = WrapPhase(offset + (times(j) - times(0)) / period);
  return phases;
}

// The series linearly interpolated onto t_0 + i dt (i = 0 .. up to t_last):
// EstimatePeriod needs uniform samples and frames can be lost.
Eigen::MatrixXd Resample(const Eigen::MatrixXd& coeffs, const Eigen::VectorXd& times, double dt) {
  const Eigen::Index m = times.size();
  const Eigen::Index n = static_cast<Eigen::Index>(std::floor((times(m - 1) - times(0)) / dt * (1 + 1e-12))) + 1;
  Eigen::MatrixXd out(coeffs.rows(), n);
  Eigen::Index j = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double t = std::min(times(0) + static_cast<double>(i) * dt, times(m - 1));
    while (j + 2 < m && times(j + 1) < t) ++j;
    const double span = times(j + 1) - times(j);
    const double u = std::clamp((t - times(j)) / span, 0.0, 1.0);
    out.col(i) = (1 - u) * coeffs.col(j) + u * coeffs.col(j + 1);
  }
  return out;
}

Status ValidateUpdate(const AppearanceModel& current, const IncrementalPca* pca, const Eigen::MatrixXd& appearances,
                      const Eigen::VectorXd& times, double dt, const ModelUpdateOptions& options) {
  if (pca == nullptr) return Invalid("no incremental PCA given");
  if (!(pca->count() > 0)) return Status::FailedPrecondition("model update: the incremental PCA has seen no frames");
  if (current.torus)
    return Status::FailedPrecondition("model update: a two-rhythm model (manifold.rhythms = 2) is not updated "
                                      "incrementally (docs/design.md, \"Two rhythms\"); it keeps predicting");
  const int d = current.subspace.dim();
  if (current.manifold.dim() != current.subspace.k())
    return Invalid("the current model is inconsistent: manifold of dimension " +
                   std::to_string(current.manifold.dim()) + " for a subspace of k = " +
                   std::to_string(current.subspace.k()));
  if (pca->dim() != d)
    return Invalid("the incremental PCA has dimension " + std::to_string(pca->dim()) + ", the model " +
                   std::to_string(d));
  if (appearances.rows() != d)
    return Invalid("appearances have " + std::to_string(appearances.rows()) + " rows, the model expects " +
                   std::to_string(d));
  if (times.size() != appearances.cols())
    return Invalid(std::to_string(times.size()) + " times for " + std::to_string(appearances.cols()) + " frames");
  if (appearances.cols() < kMinFrames)
    return Invalid(std::to_string(appearances.cols()) + " frames are too few (need >= " +
                   std::to_string(kMinFrames) + ")");
  if (!(dt > 0) || !std::isfinite(dt)) return Invalid("dt = " + std::to_string(dt) + " must be finite and > 0");
  for (Eigen::Index j = 0; j < times.size(); ++j) {
    if (!std::isfinite(times(j))) return Invalid("time " + std::to_string(j) + " is not finite");
    if (j > 0 && !(times(j) > times(j - 1)))
      return Invalid("times must increase: t[" + std::to_string(j) + "] = " + std::to_string(times(j)) +
                     " after " + std::to_string(times(j - 1)));
  }
  // The period estimate resamples the frames onto t_0 + i dt: times spread far
  // beyond the frames (a hostile request: 10^8 frame periods between two
  // frames) once had the learner allocate gigabytes and loop for minutes.
  // Lost frames are fine: up to kMaxPeriodsPerFrame periods per frame on average.
  const double span_periods = (times(times.size() - 1) - times(0)) / dt;
  if (!(span_periods <= kMaxPeriodsPerFrame * static_cast<double>(times.size() - 1)))
    return Invalid("times span " + std::to_string(times(times.size() - 1) - times(0)) + " s, " +
                   std::to_string(span_periods) + " frame periods for " + std::to_string(times.size()) +
                   " frames (at most " + std::to_string(static_cast<int>(kMaxPeriodsPerFrame)) +
                   " per frame: these are not one stretch of the run's frames)");
  NRMC_RETURN_IF_ERROR(CheckFinite(appearances, "model update appearances"));
  if (options.manifold.knots != current.manifold.knots())
    return Invalid("manifold.knots = " + std::to_string(options.manifold.knots) + " differs from the model's " +
                   std::to_string(current.manifold.knots()));
  if (!(options.manifold.smoothing >= 0) || !std::isfinite(options.manifold.smoothing))
    return Invalid("manifold.smoothing = " + std::to_string(options.manifold.smoothing) + " must be finite, >= 0");
  if (!(options.prior_weight >= 0) || !std::isfinite(options.prior_weight))
    return Invalid("prior_weight = " + std::to_string(options.prior_weight) + " must be finite, >= 0");
  if (!(options.min_periods >= 0) || !std::isfinite(options.min_periods))
    return Invalid("min_periods = " + std::to_string(options.min_periods) + " must be finite, >= 0");
  return Status::Ok();
}

}  // namespace

Eigen::MatrixXd ReexpressControlPoints(const Subspace& from, const Subspace& to, const Eigen::MatrixXd& control) {
  // E_to^T (mu_from + E_from C - mu_to), with the mean term added once per column.
  const Eigen::VectorXd shift = to.basis.transpose() * (from.mean - to.mean);
  return ((to.basis.transpose() * from.basis) * control).colwise() + shift;
}

Eigen::VectorXd PrincipalAngles(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  // Cosines from x^T y, sines from the part of y outside span(x) (x the wider
  // basis): atan2 keeps small angles accurate where acos alone would not.
  const bool a_wider = a.cols() >= b.cols();
  const Eigen::MatrixXd& x = a_wider ? a : b;
  const Eigen::MatrixXd& y = a_wider ? b : a;
  if (y.cols() == 0) return Eigen::VectorXd(0);
  const Eigen::VectorXd cosines = Eigen::JacobiSVD<Eigen::MatrixXd>(x.transpose() * y).singularValues();
  Eigen::VectorXd sines = Eigen::JacobiSVD<Eigen::MatrixXd>(y - x * (x.transpose() * y)).singularValues();
  std::sort(sines.data(), sines.data() + sines.size());
  Eigen::VectorXd angles(y.cols());
  for (Eigen::Index i = 0; i < angles.size(); ++i)
    angles(i) = std::atan2(i < sines.size() ? sines(i) : 0.0, std::clamp(cosines(i), 0.0, 1.0));
  std::sort(angles.data(), angles.data() + angles.size());
  return angles;
}

Result<AppearanceModel> UpdateAppearanceModel(const AppearanceModel& current, IncrementalPca* pca,
                                              const Eigen::MatrixXd& appearances, const Eigen::VectorXd& times,
                                              double dt, const ModelUpdateOptions& options,
                                              ModelUpdateReport* report) {
  NRMC_RETURN_IF_ERROR(ValidateUpdate(current, pca, appearances, times, dt, options));
  const int m = static_cast<int>(appearances.cols());

  // (1) The subspace, from an updated copy carrying the update's options.
  auto copy = IncrementalPca::FromState(pca->dim(), options.pca, pca->state());
  if (!copy.ok()) return copy.status().WithContext("model update");
  NRMC_RETURN_IF_ERROR(copy->Update(appearances).WithContext("model update"));
  auto subspace = copy->ToSubspace(options.rank);
  if (!subspace.ok()) return subspace.status().WithContext("model update");

  // (2) The old curve in the new coordinates: the prior, and the phase reference.
  const Eigen::MatrixXd prior = ReexpressControlPoints(current.subspace, *subspace, current.manifold.control_points());

  // (3) The new samples in the new coordinates.
  const Eigen::MatrixXd coeffs = subspace->basis.transpose() * (appearances.colwise() - subspace->mean);
  NRMC_ASSIGN_OR_RETURN(SplineBasis basis, SplineBasis::Make(options.manifold.knots));
  const double smoothing = options.manifold.smoothing;
  const double old_period = current.manifold.period();
  const double span_s = times(m - 1) - times(0);
  const bool reestimate = span_s >= options.min_periods * old_period;
  double period = old_period;
  if (reestimate) {
    auto estimate = EstimatePeriod(Resample(coeffs, times, dt), dt, options.manifold.min_period_s,
                                   options.manifold.max_period_s);
    if (!estimate.ok()) return estimate.status().WithContext("model update");
    period = *estimate;
    if (options.manifold.refine_period) {
      // The fold residual of the new samples alone (phase origin at the first
      // frame, like Manifold::Fit): the prior must not pull the period back.
      auto residual = [&](double p) {
        const Eigen::MatrixXd w = basis.Rows(Phases(times, p, 0.0));
        const Eigen::MatrixXd control = FitControl(coeffs, w, smoothing, prior, 0.0);
        return (coeffs - control * w.transpose()).squaredNorm();
      };
      const double half = std::max(2 * dt, 0.02 * period);
      period = GoldenMin(residual, period - half, period + half, 40);
    }
  }

  // Phase origin: the offset at which the new samples, advancing at the new
  // rate, best follow the old curve (the direction of travel included). This
  // is Manifold::AcquireFromWindow's cost with the first frame as reference.
  NRMC_ASSIGN_OR_RETURN(Manifold reference, Manifold::FromControlPoints(prior, period));
  Eigen::VectorXd ages(m);
  for (int j = 0; j < m; ++j) ages(j) = times(m - 1) - times(j);
  const double newest_phase = reference.AcquireFromWindow(coeffs, ages, 1.0 / period).phase;
  const double phase_offset = WrapPhase(newest_phase - span_s / period);

  const Eigen::VectorXd phases = Phases(times, period, phase_offset);
  const Eigen::MatrixXd w = basis.Rows(phases);
  const Eigen::MatrixXd control = FitControl(coeffs, w, smoothing, prior, options.prior_weight);
  const double fit_rms = std::sqrt((coeffs - control * w.transpose()).squaredNorm() / m);
  NRMC_RETURN_IF_ERROR(CheckFinite(control, "model update control points"));
  auto manifold = Manifold::FromControlPoints(control, period, fit_rms);
  if (!manifold.ok()) return manifold.status().WithContext("model update");

  if (report != nullptr) {
    report->old_k = current.subspace.k();
    report->new_k = subspace->k();
    report->old_period_s = old_period;
    report->new_period_s = period;
    report->period_reestimated = reestimate;
    report->phase_offset = phase_offset;
    report->fit_rms = fit_rms;
    const Eigen::VectorXd angles = PrincipalAngles(current.subspace.basis, subspace->basis);
    report->max_principal_angle_rad = angles.size() > 0 ? angles.maxCoeff() : 0.0;
    report->frames = m;
  }
  // (4) Commit: the learner's PCA moves on only with a model to show for it.
  *pca = std::move(copy).value();
  return AppearanceModel{std::move(subspace).value(), std::move(manifold).value(), std::nullopt};
}

}  // namespace nrmc
