#include "core/manifold.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <Eigen/Cholesky>

#include "core/camera.h"
#include "core/golden.h"

namespace nrmc {
namespace {

using internal::Mod;
using internal::SegmentWeights;
SegmentWeights Weights(double t, int order) { return internal::SplineWeights(t, order); }
void Locate(double phase, int knots, int* segment, double* t) { internal::LocatePhase(phase, knots, segment, t); }

// Minimises f over the grid lo + s * step (s < count), starting from the
// candidate (best_x, best_f), then refines by golden section within one step
// of the best grid point.
template <typename F>
double GridThenGolden(F f, double lo, double step, int count, int iterations, double best_x, double best_f) {
  for (int s = 0; s < count; ++s) {
    const double x = lo + s * step;
    const double v = f(x);
    if (v < best_f) { best_f = v; best_x = x; }
  }
  return GoldenMin(f, best_x - step, best_x + step, iterations);
}

// Least-squares periodic spline through (phase_j, c_j); returns control points.
Eigen::MatrixXd FitControlPoints(const Eigen::MatrixXd& coeffs, const Eigen::VectorXd& phases, int knots,
                                 double smoothing) {
  const int k = static_cast<int>(coeffs.rows());
  Eigen::MatrixXd normal = Eigen::MatrixXd::Zero(knots, knots);
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(knots, k);
  for (Eigen::Index j = 0; j < coeffs.cols(); ++j) {
    int seg; double t;
    Locate(phases(j), knots, &seg, &t);
    const SegmentWeights w = Weights(t, 0);
    for (int a = 0; a < 4; ++a) {
      const int ia = Mod(seg - 1 + a, knots);
      rhs.row(ia) += w.w[a] * coeffs.col(j).transpose();
      for (int b = 0; b < 4; ++b) normal(ia, Mod(seg - 1 + b, knots)) += w.w[a] * w.w[b];
    }
  }
  // Periodic second-difference penalty, scaled to the data per knot.
  const double rho = smoothing * static_cast<double>(coeffs.cols()) / knots;
  for (int i = 0; i < knots; ++i) {
    const int idx[3] = {Mod(i - 1, knots), i, Mod(i + 1, knots)};
    const double d[3] = {1, -2, 1};
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) normal(idx[a], idx[b]) += rho * d[a] * d[b];
  }
  return normal.ldlt().solve(rhs).transpose();
}

Eigen::VectorXd FoldPhases(int m, double dt, double period) {
  Eigen::VectorXd phases(m);
  for (int j = 0; j < m; ++j) phases(j) = WrapPhase(j * dt / period);
  return phases;
}

}  // namespace

namespace internal {
SegmentWeights SplineWeights(double t, int order) {
  const double s = 1 - t;
  switch (order) {
    case 0: return {{s * s * s / 6, (4 - 6 * t * t + 3 * t * t * t) / 6,
                     (1 + 3 * t + 3 * t * t - 3 * t * t * t) / 6, t * t * t / 6}};
    case 1: return {{-s * s / 2, -2 * t + 1.5 * t * t, 0.5 + t - 1.5 * t * t, t * t / 2}};
    default: return {{s, -2 + 3 * t, 1 - 3 * t, t}};
  }
}

void LocatePhase(double phase, int knots, int* segment, double* t) {
  const double u = WrapPhase(phase) * knots;
  const double fl = std::floor(u);
  *segment = static_cast<int>(fl) % knots;
  *t = u - fl;
}
}  // namespace internal

double WrapPhase(double phase) {
  double w = phase - std::floor(phase);
  return w >= 1.0 ? 0.0 : w;
}

double WrapPhaseDelta(double delta) { return delta - std::floor(delta + 0.5); }

Result<double> EstimatePeriod(const Eigen::MatrixXd& coeffs, double dt, double min_period_s,
                              double max_period_s) {
  if (!(dt > 0) || !std::isfinite(dt)) return Status::InvalidArgument("period estimate: dt must be > 0");
  NRMC_RETURN_IF_ERROR(CheckFinite(coeffs, "period estimate coefficients"));
  const int m = static_cast<int>(coeffs.cols());
  const Eigen::MatrixXd c = coeffs.colwise() - coeffs.rowwise().mean();
  // Lags up to two thirds of the series so every lag has a third of it overlapping.
  const int max_lag = std::min<int>(static_cast<int>(max_period_s / dt), (2 * m) / 3);
  const int min_lag = std::max(1, static_cast<int>(std::ceil(min_period_s / dt)));
  if (max_lag < min_lag + 2)
    return Status::FailedPrecondition("period estimate: " + std::to_string(m) + " frames (" +
                                      std::to_string(m * dt) + " s) are too few to see a period of at least " +
                                      std::to_string(min_period_s) + " s repeat");
  Eigen::VectorXd r(max_lag + 2);
  const double r0 = c.squaredNorm() / m;
  if (!(r0 > 0)) return Status::FailedPrecondition("period estimate: the series has no variance");
  for (int lag = 0; lag <= max_lag + 1 && lag < m; ++lag) {
    const int n = m - lag;
    r(lag) = (c.leftCols(n).array() * c.rightCols(n).array()).sum() / n / r0;
  }
  int first_negative = -1;
  for (int lag = 1; lag <= max_lag; ++lag)
    if (r(lag) < 0) { first_negative = lag; break; }
  if (first_negative < 0)
    return Status::FailedPrecondition("period estimate: autocorrelation never drops below zero (no periodicity "
                                      "within " + std::to_string(max_lag * dt) + " s)");
  const int start = std::max(first_negative, min_lag);
  // Under noise a lobe's raw maximum is the highest of its noise wiggles: a
  // moving average over +-first_negative / 4 (about T / 16) takes them out
  // of the comparison of lobes and of their centres; every lobe of a
  // periodic signal is smoothed alike (docs/design.md, "Period estimation").
  const int half = std::max(1, first_negative / 4);
  const int top = std::min(max_lag + 1, m - 1);
  Eigen::VectorXd smooth = Eigen::VectorXd::Zero(max_lag + 1);
  for (int lag = 1; lag <= max_lag; ++lag) {
    const int lo = std::max(1, lag - half), hi = std::min(top, lag + half);
    smooth(lag) = r.segment(lo, hi - lo + 1).mean();
  }
  double best = -1;
  for (int lag = start; lag <= max_lag; ++lag) best = std::max(best, smooth(lag));
  // 0.1: throbbing at 0 dB SNR (noise power = signal power) peaks at 0.16 (docs/design.md, "Period estimation").
  if (best < 0.1)
    return Status::FailedPrecondition("period estimate: no autocorrelation peak (best " + std::to_string(best) + ")");
  // The first local maximum close to the best avoids picking a multiple of T.
  int peak = -1;
  for (int lag = start; lag <= max_lag; ++lag) {
    const double prev = smooth(lag - 1), next = lag < max_lag ? smooth(lag + 1) : -1;
    if (smooth(lag) >= 0.9 * best && smooth(lag) >= prev && smooth(lag) >= next) { peak = lag; break; }
  }
  if (peak < 0) return Status::Internal("period estimate: peak search failed");
  // The period is the centroid of the peak's lobe above half its height: a
  // lobe of a periodic signal is symmetric about T, and the centroid weighs
  // every lag of it, where a parabola through three would follow the noise.
  const double floor = 0.5 * smooth(peak);
  int a = peak, b = peak;
  while (a - 1 >= start && smooth(a - 1) > floor) --a;
  while (b + 1 <= max_lag && smooth(b + 1) > floor) ++b;
  double weight = 0, moment = 0;
  for (int lag = a; lag <= b; ++lag) {
    weight += smooth(lag) - floor;
    moment += (smooth(lag) - floor) * lag;
  }
  return (weight > 0 ? moment / weight : peak) * dt;
}

Result<Manifold> Manifold::Fit(const Eigen::MatrixXd& coeffs, double dt, const ManifoldOptions& options,
                               double period_s) {
  if (coeffs.rows() == 0 || coeffs.cols() == 0) return Status::InvalidArgument("manifold: empty training set");
  if (options.knots < 4) return Status::InvalidArgument("manifold: knots must be >= 4");
  if (!(options.smoothing >= 0)) return Status::InvalidArgument("manifold: smoothing must be >= 0");
  NRMC_RETURN_IF_ERROR(CheckFinite(coeffs, "manifold coefficients"));
  const int m = static_cast<int>(coeffs.cols());
  if (m < 2 * options.knots)
    return Status::FailedPrecondition("manifold: " + std::to_string(m) + " frames are too few for " +
                                      std::to_string(options.knots) + " knots (need >= 2 per knot)");
  double period = period_s;
  if (!(period > 0)) {
    NRMC_ASSIGN_OR_RETURN(period, EstimatePeriod(coeffs, dt, options.min_period_s, options.max_period_s));
    if (options.refine_period) {
      auto residual = [&](double p) {
        const Eigen::VectorXd phases = FoldPhases(m, dt, p);
        const Eigen::MatrixXd control = FitControlPoints(coeffs, phases, options.knots, options.smoothing);
        const Manifold trial(control, p);
        double sum = 0;
        for (int j = 0; j < m; ++j) sum += (coeffs.col(j) - trial.Eval(phases(j))).squaredNorm();
        return sum;
      };
      const double half = std::max(2 * dt, 0.02 * period);
      period = GoldenMin(residual, period - half, period + half, 40);
    }
  }
  const Eigen::VectorXd phases = FoldPhases(m, dt, period);
  Manifold manifold(FitControlPoints(coeffs, phases, options.knots, options.smoothing), period);
  double sum = 0;
  for (int j = 0; j < m; ++j) sum += (coeffs.col(j) - manifold.Eval(phases(j))).squaredNorm();
  manifold.fit_rms_ = std::sqrt(sum / m);
  return manifold;
}

Result<Manifold> Manifold::FromControlPoints(Eigen::MatrixXd control, double period_s, double fit_rms) {
  if (control.cols() < 4 || control.rows() < 1)
    return Status::InvalidArgument("manifold: need >= 4 control points of dimension >= 1");
  if (!(period_s > 0) || !std::isfinite(period_s)) return Status::InvalidArgument("manifold: period must be > 0");
  NRMC_RETURN_IF_ERROR(CheckFinite(control, "manifold control points"));
  if (!(fit_rms >= 0) || !std::isfinite(fit_rms)) return Status::InvalidArgument("manifold: fit_rms must be >= 0");
  Manifold m(std::move(control), period_s);
  m.fit_rms_ = fit_rms;
  return m;
}

namespace {
Eigen::VectorXd EvalOrder(const Eigen::MatrixXd& control, double phase, int order) {
  const int knots = static_cast<int>(control.cols());
  int seg; double t;
  Locate(phase, knots, &seg, &t);
  const SegmentWeights w = Weights(t, order);
  Eigen::VectorXd v = Eigen::VectorXd::Zero(control.rows());
  for (int a = 0; a < 4; ++a) v += w.w[a] * control.col(Mod(seg - 1 + a, knots));
  return v * std::pow(static_cast<double>(knots), order);
}
}  // namespace

Eigen::VectorXd Manifold::Eval(double phase) const { return EvalOrder(control_, phase, 0); }
Eigen::VectorXd Manifold::Derivative(double phase) const { return EvalOrder(control_, phase, 1); }
Eigen::VectorXd Manifold::SecondDerivative(double phase) const { return EvalOrder(control_, phase, 2); }

double Manifold::Refine(const Eigen::VectorXd& c, double phase, double lo, double hi) const {
  // Safeguarded Newton on f = |c - g|^2 / 2 inside [lo, hi].
  auto f = [&](double p) { return 0.5 * (c - Eval(p)).squaredNorm(); };
  double fx = f(phase);
  for (int it = 0; it < 12; ++it) {
    const Eigen::VectorXd r = c - Eval(phase);
    const Eigen::VectorXd d1 = Derivative(phase);
    const double grad = -r.dot(d1);
    const double hess = d1.squaredNorm() - r.dot(SecondDerivative(phase));
    double step = hess > 0 ? -grad / hess : (grad > 0 ? -1.0 : 1.0) * (hi - lo) * 0.25;
    bool improved = false;
    for (int half = 0; half < 20 && !improved; ++half, step *= 0.5) {
      const double next = std::clamp(phase + step, lo, hi);
      const double fn = f(next);
      if (fn <= fx) {
        improved = std::abs(next - phase) > 0 || fn < fx;
        phase = next;
        fx = fn;
        break;
      }
    }
    if (!improved || std::abs(step) < 1e-13) break;
  }
  return phase;
}

Projection Manifold::ProjectNear(const Eigen::VectorXd& c, double center, double half_width) const {
  half_width = std::clamp(half_width, 1e-6, 0.5);
  const int samples = std::max(8, static_cast<int>(std::ceil(2 * half_width * knots() * 4)));
  const double spacing = 2 * half_width / samples;
  double best_phase = center, best = std::numeric_limits<double>::infinity();
  for (int s = 0; s <= samples; ++s) {
    const double p = center - half_width + s * spacing;
    const double d = (c - Eval(p)).squaredNorm();
    if (d < best) { best = d; best_phase = p; }
  }
  const double lo = std::max(center - half_width, best_phase - spacing);
  const double hi = std::min(center + half_width, best_phase + spacing);
  const double phase = Refine(c, best_phase, lo, hi);
  return {WrapPhase(phase), (c - Eval(phase)).norm()};
}

Projection Manifold::ProjectGlobal(const Eigen::VectorXd& c) const { return ProjectNear(c, 0.5, 0.5); }

namespace {
// The acquisition cost: how far the window is from g(phase - rate * age).
double WindowCost(const Manifold& m, const Eigen::MatrixXd& window, const Eigen::VectorXd& ages_s, double rate,
                  double phase) {
  double sum = 0;
  for (Eigen::Index j = 0; j < window.cols(); ++j) sum += (window.col(j) - m.Eval(phase - rate * ages_s(j))).squaredNorm();
  return sum;
}
}  // namespace

Projection Manifold::AcquireFromWindow(const Eigen::MatrixXd& window, const Eigen::VectorXd& ages_s,
                                       double rate) const {
  auto cost = [&](double p) { return WindowCost(*this, window, ages_s, rate, p); };
  const int samples = knots() * 8;
  const double phase = GridThenGolden(cost, 0.0, 1.0 / samples, samples, 40, 0.0,
                                      std::numeric_limits<double>::infinity());
  return {WrapPhase(phase), std::sqrt(cost(phase) / std::max<Eigen::Index>(window.cols(), 1))};
}

double Manifold::AcquisitionMargin(const Eigen::MatrixXd& window, const Eigen::VectorXd& ages_s, double rate,
                                   double phase, double half_width) const {
  const double at = WindowCost(*this, window, ages_s, rate, phase);
  const int samples = knots() * 8;
  double other = std::numeric_limits<double>::infinity();
  for (int s = 0; s < samples; ++s) {
    const double p = static_cast<double>(s) / samples;
    if (std::abs(WrapPhaseDelta(p - phase)) > half_width) other = std::min(other, WindowCost(*this, window, ages_s, rate, p));
  }
  return other - at;
}

PhaseTracker::PhaseTracker(const Manifold* manifold, PhaseTrackerOptions options)
    : manifold_(manifold), options_(options) {
  const double floor = std::max(options_.min_measurement_sigma, manifold_->fit_rms());
  sigma2_ = floor * floor;
}

void PhaseTracker::Acquire(double t) {
  Eigen::MatrixXd w(manifold_->dim(), static_cast<Eigen::Index>(window_.size()));
  Eigen::VectorXd ages(w.cols());
  for (Eigen::Index j = 0; j < w.cols(); ++j) {
    w.col(j) = window_[j].c;
    ages(j) = t - window_[j].t;
  }
  rate_ = 1.0 / manifold_->period();
  phase_ = manifold_->AcquireFromWindow(w, ages, rate_).phase;
  // Decisive when every phase farther than the gate explains the window
  // worse by acquisition_margin sigma_c^2 (docs/design.md, "Phase tracking").
  decisive_ = static_cast<int>(window_.size()) >= options_.window_frames &&
              manifold_->AcquisitionMargin(w, ages, rate_, phase_, options_.gate_cycles) >=
                  options_.acquisition_margin * sigma2_;
  last_t_ = t;
  far_frames_ = 0;
  // The rate's prior: 2 % of 1 / T, the learned period's accuracy at 0 dB SNR
  // (docs/design.md, "Phase tracking"); 5 % let the first noisy frames throw it.
  const double phase_sd = 0.01, rate_sd = 0.02 * rate_;
  cov_ << phase_sd * phase_sd, 0, 0, rate_sd * rate_sd;
}

Projection PhaseTracker::Update(const Eigen::VectorXd& c, double t) {
  window_.push_back({c, t});
  if (!acquired_) {
    // Acquiring, the window grows beyond window_frames, up to half a period,
    // until the phase is decisive (docs/design.md, "Phase tracking"): in
    // noise, 10 frames do not tell the strokes apart.
    const double half_period = 0.5 * manifold_->period();
    while (static_cast<int>(window_.size()) > std::max(options_.window_frames, 1) &&
           window_.back().t - window_.front().t > half_period)
      window_.pop_front();
    Acquire(t);
    acquired_ = static_cast<int>(window_.size()) >= options_.window_frames &&
                (decisive_ || window_.back().t - window_.front().t >= half_period - 1e-9);
    if (!acquired_ && !decisive_ && static_cast<int>(window_.size()) >= options_.window_frames) ++acquisition_extensions_;
    while (acquired_ && static_cast<int>(window_.size()) > std::max(options_.window_frames, 1)) window_.pop_front();
    return {phase(), (c - manifold_->Eval(phase_)).norm()};
  }
  while (static_cast<int>(window_.size()) > std::max(options_.window_frames, 1)) window_.pop_front();
  // Predict.
  const double dt = std::max(t - last_t_, 0.0);
  const double nominal = 1.0 / manifold_->period();
  const double predicted = phase_ + rate_ * dt;
  Eigen::Matrix2d f;
  f << 1, dt, 0, 1;
  const double qr = std::pow(options_.rate_noise * nominal, 2), qp = options_.phase_noise * options_.phase_noise;
  Eigen::Matrix2d q;
  q << qp * dt + qr * dt * dt * dt / 3, qr * dt * dt / 2, qr * dt * dt / 2, qr * dt;
  cov_ = f * cov_ * f.transpose() + q;
  // MAP phase in the gate: data term plus the prediction as prior.
  const double prior = cov_(0, 0);
  // Huber data term (docs/design.md, "Phase tracking"): quadratic within
  // huber_delta sigma of the curve, linear beyond, so one wild frame pulls the
  // phase as much as a frame at huber_delta sigma, not as its square.
  const double delta = options_.huber_delta;
  auto data = [&](double d2) {
    const double r2 = d2 / sigma2_;
    return delta <= 0 || r2 <= delta * delta ? r2 : 2 * delta * std::sqrt(r2) - delta * delta;
  };
  auto cost = [&](double p) {
    return data((c - manifold_->Eval(p)).squaredNorm()) + (p - predicted) * (p - predicted) / prior;
  };
  const double gate = std::clamp(options_.gate_cycles, 1e-4, 0.5);
  const int samples = std::max(16, static_cast<int>(std::ceil(2 * gate * manifold_->knots() * 4)));
  const double map =
      GridThenGolden(cost, predicted - gate, 2 * gate / samples, samples + 1, 50, predicted, cost(predicted));
  const double distance = (c - manifold_->Eval(map)).norm();
  // Kalman update with the measurement variance that the local slope implies.
  const double slope2 = manifold_->Derivative(map).squaredNorm();
  // A frame beyond huber_delta sigma counts as that much less certain (the IRLS weight delta / r).
  const double normalized = distance / std::sqrt(sigma2_);
  const double weight = delta > 0 && normalized > delta ? delta / normalized : 1.0;
  const double r = sigma2_ / std::max(slope2, 1e-300) / weight;
  const Eigen::Vector2d gain = cov_.col(0) / (cov_(0, 0) + r);
  const double innovation = (map - predicted) * (cov_(0, 0) + r) / cov_(0, 0);  // z - phi_pred
  phase_ = predicted + gain(0) * innovation;
  rate_ = std::clamp(rate_ + gain(1) * innovation, nominal * (1 - options_.rate_tolerance),
                     nominal * (1 + options_.rate_tolerance));
  cov_ = (Eigen::Matrix2d::Identity() - gain * Eigen::RowVector2d(1, 0)) * cov_;
  phase_ = WrapPhase(phase_);
  last_t_ = t;
  // Track the coefficient noise actually seen, so the prior keeps its weight.
  if (internal::AfterPhaseUpdate(options_, manifold_->fit_rms(), distance, &sigma2_, &far_frames_)) {
    Acquire(t);
    ++reacquisitions_;
  }
  return {WrapPhase(map), distance};
}

bool internal::AfterPhaseUpdate(const PhaseTrackerOptions& options, double fit_rms, double distance, double* sigma2,
                                int* far_frames) {
  const double a = std::clamp(options.sigma_smoothing, 0.0, 1.0), delta = options.huber_delta;
  const double floor = std::max(options.min_measurement_sigma, fit_rms);
  const double seen2 = delta > 0 ? std::min(distance * distance, delta * delta * *sigma2) : distance * distance;
  *sigma2 = std::max((1 - a) * *sigma2 + a * seen2, floor * floor);
  if (options.reacquire_distance > 0 && distance > options.reacquire_distance) {
    if (++*far_frames >= options.reacquire_frames) {
      *far_frames = 0;
      return true;
    }
  } else {
    *far_frames = 0;
  }
  return false;
}

}  // namespace nrmc
