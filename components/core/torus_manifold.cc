#include "core/torus_manifold.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include "core/camera.h"
#include "core/golden.h"

namespace nrmc {
namespace {

using internal::Mod;
using internal::SegmentWeights;

constexpr double kTwoPi = 6.283185307179586;

// The sixteen (control point, weight) pairs of a point of the surface.
struct SurfaceWeights {
  int index[16];
  double w[16];
};
SurfaceWeights Weights(double p1, double p2, int k1, int k2, int order1, int order2) {
  int s1, s2;
  double t1, t2;
  internal::LocatePhase(p1, k1, &s1, &t1);
  internal::LocatePhase(p2, k2, &s2, &t2);
  const SegmentWeights a = internal::SplineWeights(t1, order1), b = internal::SplineWeights(t2, order2);
  const double scale = std::pow(static_cast<double>(k1), order1) * std::pow(static_cast<double>(k2), order2);
  SurfaceWeights w;
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 4; ++i) {
      w.index[4 * j + i] = Mod(s1 - 1 + i, k1) + k1 * Mod(s2 - 1 + j, k2);
      w.w[4 * j + i] = a.w[i] * b.w[j] * scale;
    }
  return w;
}

Eigen::VectorXd Combine(const Eigen::MatrixXd& control, const SurfaceWeights& w) {
  Eigen::VectorXd v = Eigen::VectorXd::Zero(control.rows());
  for (int i = 0; i < 16; ++i) v += w.w[i] * control.col(w.index[i]);
  return v;
}

// Least-squares surface through (phases_j, c_j) with a periodic
// second-difference penalty along each axis, scaled to the data per control point.
Eigen::MatrixXd FitSurface(const Eigen::MatrixXd& coeffs, const Eigen::VectorXd& p1, const Eigen::VectorXd& p2, int k1,
                           int k2, double smoothing) {
  const int n = k1 * k2, k = static_cast<int>(coeffs.rows());
  Eigen::MatrixXd normal = Eigen::MatrixXd::Zero(n, n), rhs = Eigen::MatrixXd::Zero(n, k);
  for (Eigen::Index j = 0; j < coeffs.cols(); ++j) {
    const SurfaceWeights w = Weights(p1(j), p2(j), k1, k2, 0, 0);
    for (int a = 0; a < 16; ++a) {
      rhs.row(w.index[a]) += w.w[a] * coeffs.col(j).transpose();
      for (int b = 0; b < 16; ++b) normal(w.index[a], w.index[b]) += w.w[a] * w.w[b];
    }
  }
  const double rho = smoothing * static_cast<double>(coeffs.cols()) / n;
  const double d[3] = {1, -2, 1};
  for (int i2 = 0; i2 < k2; ++i2)
    for (int i1 = 0; i1 < k1; ++i1) {
      const int along1[3] = {Mod(i1 - 1, k1) + k1 * i2, i1 + k1 * i2, Mod(i1 + 1, k1) + k1 * i2};
      const int along2[3] = {i1 + k1 * Mod(i2 - 1, k2), i1 + k1 * i2, i1 + k1 * Mod(i2 + 1, k2)};
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) {
          normal(along1[a], along1[b]) += rho * d[a] * d[b];
          normal(along2[a], along2[b]) += rho * d[a] * d[b];
        }
    }
  return normal.ldlt().solve(rhs).transpose();
}

double SquaredResidual(const Eigen::MatrixXd& coeffs, const Eigen::VectorXd& p1, const Eigen::VectorXd& p2,
                       const Eigen::MatrixXd& control, int k1, int k2) {
  double sum = 0;
  for (Eigen::Index j = 0; j < coeffs.cols(); ++j)
    sum += (coeffs.col(j) - Combine(control, Weights(p1(j), p2(j), k1, k2, 0, 0))).squaredNorm();
  return sum;
}

Eigen::VectorXd LinearPhases(int m, double dt, double period) {
  Eigen::VectorXd p(m);
  for (int j = 0; j < m; ++j) p(j) = j * dt / period;
  return p;
}

// Residual of the least-squares fit of a sum of Fourier series (a constant and
// `harmonics[i]` harmonics of each frequency, linear phases) to the series:
// few parameters, so unlike a surface it cannot bend to any pair of periods.
double FourierResidual(const Eigen::MatrixXd& coeffs, double dt, const std::vector<std::pair<double, int>>& rhythms) {
  int p = 1;
  for (const auto& r : rhythms) p += 2 * r.second;
  const int m = static_cast<int>(coeffs.cols());
  Eigen::MatrixXd design(m, p);
  for (int j = 0; j < m; ++j) {
    int col = 0;
    design(j, col++) = 1;
    for (const auto& [f, harmonics] : rhythms)
      for (int h = 1; h <= harmonics; ++h) {
        const double a = kTwoPi * h * f * j * dt;
        design(j, col++) = std::cos(a);
        design(j, col++) = std::sin(a);
      }
  }
  const Eigen::MatrixXd normal = design.transpose() * design + 1e-9 * m * Eigen::MatrixXd::Identity(p, p);
  const Eigen::MatrixXd x = normal.ldlt().solve(design.transpose() * coeffs.transpose());
  return (coeffs.transpose() - design * x).squaredNorm();
}

Eigen::Matrix4d Transition(double dt) {
  Eigen::Matrix4d f = Eigen::Matrix4d::Identity();
  f(0, 1) = dt;
  f(2, 3) = dt;
  return f;
}

}  // namespace

Result<TwoPeriods> EstimateTwoPeriods(const Eigen::MatrixXd& coeffs, double dt, const TorusOptions& options) {
  if (!(dt > 0) || !std::isfinite(dt)) return Status::InvalidArgument("two periods: dt must be > 0");
  NRMC_RETURN_IF_ERROR(CheckFinite(coeffs, "two-period coefficients"));
  const int m = static_cast<int>(coeffs.cols());
  const double span = m * dt;
  // A rhythm needs 1.5 cycles in the series to show as a peak.
  const double f_lo = std::max(1.0 / options.max_period_s, 1.5 / span);
  const double f_hi = std::min(1.0 / options.min_period_s, 0.45 / dt);
  if (!(f_hi > 2 * f_lo))
    return Status::FailedPrecondition("two periods: " + std::to_string(m) + " frames (" + std::to_string(span) +
                                      " s) are too few to see two rhythms");
  const Eigen::MatrixXd c = coeffs.colwise() - coeffs.rowwise().mean();
  const double bin = 1.0 / span, step = bin / 8;
  const int count = static_cast<int>((f_hi - f_lo) / step) + 1;
  std::vector<double> power(count, 0.0);
  for (int i = 0; i < count; ++i) {
    const double f = f_lo + i * step;
    const std::complex<double> rot = std::polar(1.0, -kTwoPi * f * dt);
    std::complex<double> z = 1;
    Eigen::VectorXcd acc = Eigen::VectorXcd::Zero(c.rows());
    for (int j = 0; j < m; ++j, z *= rot) acc += c.col(j).cast<std::complex<double>>() * z;
    power[i] = acc.squaredNorm();
  }
  // The strongest local maxima (parabolic interpolation), at most 8, none
  // within a bin of a stronger one.
  std::vector<int> peaks;
  for (int i = 1; i + 1 < count; ++i)
    if (power[i] >= power[i - 1] && power[i] >= power[i + 1] && power[i] > 0) peaks.push_back(i);
  std::sort(peaks.begin(), peaks.end(), [&](int a, int b) { return power[a] > power[b]; });
  std::vector<double> candidates;
  for (int i : peaks) {
    if (candidates.size() >= 8 || power[i] < 1e-3 * power[peaks[0]]) break;
    const double y0 = power[i - 1], y1 = power[i], y2 = power[i + 1], den = y0 - 2 * y1 + y2;
    const double f = f_lo + (i + (std::abs(den) > 0 ? std::clamp(0.5 * (y0 - y2) / den, -0.5, 0.5) : 0.0)) * step;
    bool near = false;
    for (double g : candidates) near = near || std::abs(f - g) < bin;
    if (!near) candidates.push_back(f);
  }
  if (candidates.size() < 2)
    return Status::FailedPrecondition("two periods: one rhythm only (a single periodogram peak)");
  // The pair that explains the series best as two Fourier series (three
  // harmonics of the fast, two of the slow); harmonics of one rhythm explain
  // no more than that rhythm alone.
  double best = std::numeric_limits<double>::infinity();
  TwoPeriods out;
  for (size_t a = 0; a < candidates.size(); ++a)
    for (size_t b = a + 1; b < candidates.size(); ++b) {
      const double fast = std::max(candidates[a], candidates[b]), slow = std::min(candidates[a], candidates[b]);
      const double r = FourierResidual(coeffs, dt, {{fast, 3}, {slow, 2}});
      if (r < best) { best = r; out = {1 / fast, 1 / slow}; }
    }
  // Two rhythms only if the second explains at least 0.5 % of the variance
  // beyond the best single rhythm (three harmonics, as the fast one has).
  double single = std::numeric_limits<double>::infinity();
  for (double f : candidates) single = std::min(single, FourierResidual(coeffs, dt, {{f, 3}}));
  if (!(single - best > 0.005 * c.squaredNorm()))
    return Status::FailedPrecondition("two periods: one rhythm only (a second rhythm explains " +
                                      std::to_string(100 * (single - best) / c.squaredNorm()) +
                                      " % of the variance beyond the strongest alone, < 0.5 %; periods " +
                                      std::to_string(out.fast_s) + " and " + std::to_string(out.slow_s) + " s tried)");
  // Refined by the same residual, each period with the other held.
  double t1 = out.fast_s, t2 = out.slow_s;
  for (int round = 0; round < 2; ++round) {
    t1 = GoldenMin([&](double x) { return FourierResidual(coeffs, dt, {{1 / x, 3}, {1 / t2, 2}}); }, t1 * 0.96,
                   t1 * 1.04, 30);
    t2 = GoldenMin([&](double x) { return FourierResidual(coeffs, dt, {{1 / t1, 3}, {1 / x, 2}}); }, t2 * 0.9,
                   t2 * 1.1, 30);
  }
  out = {t1, t2};
  return out;
}

Result<TorusManifold> TorusManifold::Fit(const Eigen::MatrixXd& coeffs, double dt, const TorusOptions& options) {
  if (coeffs.rows() == 0 || coeffs.cols() == 0) return Status::InvalidArgument("two-rhythm manifold: empty training set");
  if (options.knots_fast < 4 || options.knots_slow < 4)
    return Status::InvalidArgument("two-rhythm manifold: knots_fast and knots_slow must be >= 4");
  if (!(options.smoothing > 0)) return Status::InvalidArgument("two-rhythm manifold: smoothing must be > 0");
  NRMC_RETURN_IF_ERROR(CheckFinite(coeffs, "two-rhythm manifold coefficients"));
  const int m = static_cast<int>(coeffs.cols()), k1 = options.knots_fast, k2 = options.knots_slow;
  if (m < 2 * k1 * k2)
    return Status::FailedPrecondition("two-rhythm manifold: " + std::to_string(m) + " frames are too few for " +
                                      std::to_string(k1) + " x " + std::to_string(k2) +
                                      " knots (need >= 2 per control point)");
  auto periods = EstimateTwoPeriods(coeffs, dt, options);
  if (!periods.ok()) return periods.status().WithContext("two-rhythm manifold");
  const double t1 = periods->fast_s, t2 = periods->slow_s;
  Eigen::VectorXd p1 = LinearPhases(m, dt, t1), p2 = LinearPhases(m, dt, t2);
  TorusManifold torus(FitSurface(coeffs, p1, p2, k1, k2, options.smoothing), k1, t1, t2);
  torus.fit_rms_ = std::sqrt(SquaredResidual(coeffs, p1, p2, torus.control_, k1, k2) / m);
  // Phases and surface alternately: filter forward, RTS smoother backward.
  PhaseTrackerOptions filter;
  filter.huber_delta = 0;
  filter.rate_tolerance = 0.3;
  for (int pass = 0; pass < options.refinements; ++pass) {
    const double sigma2 = std::max(torus.fit_rms_ * torus.fit_rms_, 1e-20);
    std::vector<TwoPhaseState> filtered(m), predicted(m);
    TwoPhaseState s;
    s.x << 0, 1.0 / torus.period_fast_, 0, 1.0 / torus.period_slow_;
    s.p = Eigen::Vector4d(1e-4, std::pow(0.05 / torus.period_fast_, 2), 1e-4, std::pow(0.05 / torus.period_slow_, 2))
              .asDiagonal();
    for (int j = 0; j < m; ++j) {
      TwoPhaseTracker::Step(torus, filter, sigma2, j == 0 ? 0.0 : dt, coeffs.col(j), &s, &predicted[j]);
      filtered[j] = s;
    }
    Eigen::Vector4d xs = filtered[m - 1].x;
    const Eigen::Matrix4d f = Transition(dt);
    Eigen::VectorXd q1(m), q2(m), r1(m), r2(m);
    for (int j = m - 1; j >= 0; --j) {
      if (j < m - 1) {
        const Eigen::Matrix4d gain = filtered[j].p * f.transpose() * predicted[j + 1].p.inverse();
        xs = filtered[j].x + gain * (xs - predicted[j + 1].x);
      }
      q1(j) = xs(0);
      r1(j) = xs(1);
      q2(j) = xs(2);
      r2(j) = xs(3);
    }
    const Eigen::MatrixXd control = FitSurface(coeffs, q1, q2, k1, k2, options.smoothing);
    const double rms = std::sqrt(SquaredResidual(coeffs, q1, q2, control, k1, k2) / m);
    if (!(rms < torus.fit_rms_)) break;  // no better: keep the last surface
    torus.control_ = control;
    torus.fit_rms_ = rms;
    torus.period_fast_ = 1.0 / r1.mean();
    torus.period_slow_ = 1.0 / r2.mean();
    p1 = q1;
    p2 = q2;
  }
  return torus;
}

Result<TorusManifold> TorusManifold::FromControlPoints(Eigen::MatrixXd control, int knots_fast, double period_fast_s,
                                                       double period_slow_s, double fit_rms) {
  if (control.rows() < 1 || knots_fast < 4 || control.cols() % knots_fast != 0 || control.cols() / knots_fast < 4)
    return Status::InvalidArgument("two-rhythm manifold: need K_1 x K_2 >= 4 x 4 control points of dimension >= 1 (got " +
                                   std::to_string(control.cols()) + " for K_1 = " + std::to_string(knots_fast) + ")");
  if (!(period_fast_s > 0) || !std::isfinite(period_fast_s) || !(period_slow_s > 0) || !std::isfinite(period_slow_s))
    return Status::InvalidArgument("two-rhythm manifold: periods must be finite and > 0");
  NRMC_RETURN_IF_ERROR(CheckFinite(control, "two-rhythm manifold control points"));
  if (!(fit_rms >= 0) || !std::isfinite(fit_rms)) return Status::InvalidArgument("two-rhythm manifold: fit_rms must be >= 0");
  TorusManifold t(std::move(control), knots_fast, period_fast_s, period_slow_s);
  t.fit_rms_ = fit_rms;
  return t;
}

Eigen::VectorXd TorusManifold::Eval(double phase_fast, double phase_slow) const {
  return Combine(control_, Weights(phase_fast, phase_slow, knots_fast_, knots_slow(), 0, 0));
}

Eigen::VectorXd TorusManifold::EvalWithJacobian(double phase_fast, double phase_slow, Eigen::MatrixXd* jacobian) const {
  const int k2 = knots_slow();
  jacobian->resize(dim(), 2);
  jacobian->col(0) = Combine(control_, Weights(phase_fast, phase_slow, knots_fast_, k2, 1, 0));
  jacobian->col(1) = Combine(control_, Weights(phase_fast, phase_slow, knots_fast_, k2, 0, 1));
  return Eval(phase_fast, phase_slow);
}

double TwoPhaseTracker::Step(const TorusManifold& torus, const PhaseTrackerOptions& options, double sigma2, double dt,
                             const Eigen::VectorXd& c, TwoPhaseState* state, TwoPhaseState* predicted) {
  const Eigen::Matrix4d f = Transition(dt);
  const double nominal[2] = {1.0 / torus.period_fast(), 1.0 / torus.period_slow()};
  Eigen::Matrix4d q = Eigen::Matrix4d::Zero();
  const double qp = options.phase_noise * options.phase_noise;
  for (int a = 0; a < 2; ++a) {
    const double qr = std::pow(options.rate_noise * nominal[a], 2);
    const int i = 2 * a;
    q(i, i) = qp * dt + qr * dt * dt * dt / 3;
    q(i, i + 1) = q(i + 1, i) = qr * dt * dt / 2;
    q(i + 1, i + 1) = qr * dt;
  }
  const Eigen::Vector4d xp = f * state->x;
  const Eigen::Matrix4d pp = f * state->p * f.transpose() + q;
  if (predicted) *predicted = {xp, pp};
  const Eigen::Matrix4d info_prior = pp.inverse();
  const double gate = std::clamp(options.gate_cycles, 1e-4, 0.5);
  Eigen::Vector4d xi = xp;
  Eigen::Matrix4d post = pp;
  Eigen::MatrixXd jac, h(c.size(), 4);
  for (int it = 0; it < 4; ++it) {
    const Eigen::VectorXd g = torus.EvalWithJacobian(xi(0), xi(2), &jac);
    h.setZero();
    h.col(0) = jac.col(0);
    h.col(2) = jac.col(1);
    const double distance = (c - g).norm();
    // The Huber weight of the one-phase tracker (docs/design.md, "Phase tracking").
    const double normalized = distance / std::sqrt(sigma2);
    const double weight = options.huber_delta > 0 && normalized > options.huber_delta ? options.huber_delta / normalized : 1.0;
    const double w = weight / sigma2;
    post = (info_prior + w * h.transpose() * h).inverse();
    Eigen::Vector4d next = xp + post * h.transpose() * (w * (c - g - h * (xp - xi)));
    next(0) = std::clamp(next(0), xp(0) - gate, xp(0) + gate);
    next(2) = std::clamp(next(2), xp(2) - gate, xp(2) + gate);
    const double change = (next - xi).cwiseAbs().maxCoeff();
    xi = next;
    if (change < 1e-12) break;
  }
  for (int a = 0; a < 2; ++a)
    xi(2 * a + 1) = std::clamp(xi(2 * a + 1), nominal[a] * (1 - options.rate_tolerance),
                               nominal[a] * (1 + options.rate_tolerance));
  state->x = xi;
  state->p = 0.5 * (post + post.transpose());
  return (c - torus.Eval(xi(0), xi(2))).norm();
}

TwoPhaseTracker::TwoPhaseTracker(const TorusManifold* torus, PhaseTrackerOptions options)
    : torus_(torus), options_(options) {
  const double floor = std::max(options_.min_measurement_sigma, torus_->fit_rms());
  sigma2_ = floor * floor;
}

Eigen::Vector2d TwoPhaseTracker::PhasesAt(double t) const {
  const double dt = t - last_t_;
  return {WrapPhase(state_.x(0) + state_.x(1) * dt), WrapPhase(state_.x(2) + state_.x(3) * dt)};
}

void TwoPhaseTracker::Acquire(double t) {
  // Grid over the torus, the window explained with the nominal rates, then
  // Gauss-Newton on both phases.
  const double r1 = 1.0 / torus_->period_fast(), r2 = 1.0 / torus_->period_slow();
  auto cost = [&](double a, double b) {
    double sum = 0;
    for (const Sample& s : window_) sum += (s.c - torus_->Eval(a - r1 * (t - s.t), b - r2 * (t - s.t))).squaredNorm();
    return sum;
  };
  const int n1 = 4 * torus_->knots_fast(), n2 = 4 * torus_->knots_slow();
  double best = std::numeric_limits<double>::infinity(), a = 0, b = 0;
  for (int i = 0; i < n1; ++i)
    for (int j = 0; j < n2; ++j) {
      const double v = cost(static_cast<double>(i) / n1, static_cast<double>(j) / n2);
      if (v < best) { best = v; a = static_cast<double>(i) / n1; b = static_cast<double>(j) / n2; }
    }
  Eigen::MatrixXd jac;
  for (int it = 0; it < 10; ++it) {
    Eigen::Matrix2d jtj = Eigen::Matrix2d::Identity() * 1e-12;
    Eigen::Vector2d jtr = Eigen::Vector2d::Zero();
    for (const Sample& s : window_) {
      const double age = t - s.t;
      const Eigen::VectorXd g = torus_->EvalWithJacobian(a - r1 * age, b - r2 * age, &jac);
      jtj += jac.transpose() * jac;
      jtr += jac.transpose() * (s.c - g);
    }
    Eigen::Vector2d step = jtj.ldlt().solve(jtr);
    const double limit = 0.5 / torus_->knots_fast();
    if (step.cwiseAbs().maxCoeff() > limit) step *= limit / step.cwiseAbs().maxCoeff();
    const double before = cost(a, b);
    double scale = 1;
    while (scale > 1e-3 && cost(a + scale * step(0), b + scale * step(1)) > before) scale *= 0.5;
    if (scale <= 1e-3) break;
    a += scale * step(0);
    b += scale * step(1);
    if (step.cwiseAbs().maxCoeff() * scale < 1e-12) break;
  }
  state_.x << WrapPhase(a), r1, WrapPhase(b), r2;
  state_.p = Eigen::Vector4d(1e-4, std::pow(0.05 * r1, 2), 1e-4, std::pow(0.05 * r2, 2)).asDiagonal();
  last_t_ = t;
  far_frames_ = 0;
}

Projection TwoPhaseTracker::Update(const Eigen::VectorXd& c, double t) {
  window_.push_back({c, t});
  while (static_cast<int>(window_.size()) > std::max(options_.window_frames, 1)) window_.pop_front();
  if (!acquired_) {
    Acquire(t);
    acquired_ = static_cast<int>(window_.size()) >= options_.window_frames;
    return {WrapPhase(state_.x(0)), (c - torus_->Eval(state_.x(0), state_.x(2))).norm()};
  }
  const double distance = Step(*torus_, options_, sigma2_, std::max(t - last_t_, 0.0), c, &state_);
  state_.x(0) = WrapPhase(state_.x(0));
  state_.x(2) = WrapPhase(state_.x(2));
  last_t_ = t;
  // The coefficient noise actually seen, and a loss (as the one-phase tracker).
  if (internal::AfterPhaseUpdate(options_, torus_->fit_rms(), distance, &sigma2_, &far_frames_)) {
    Acquire(t);
    ++reacquisitions_;
  }
  return {WrapPhase(state_.x(0)), distance};
}

}  // namespace nrmc
