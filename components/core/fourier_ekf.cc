#include "core/fourier_ekf.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/Cholesky>

#include "core/camera.h"
#include "core/manifold.h"

namespace nrmc {
namespace {
constexpr double kTwoPi = 6.283185307179586;
}  // namespace

void FourierEkf::Basis(double p1, double p2, Eigen::VectorXd* phi, Eigen::VectorXd* d1, Eigen::VectorXd* d2) const {
  const int n = terms();
  phi->resize(n);
  if (d1) d1->setZero(n);
  if (d2) d2->setZero(n);
  (*phi)(0) = 1;
  int col = 1;
  for (int axis = 0; axis < 2; ++axis) {
    const int harmonics = axis == 0 ? options_.fast_harmonics : options_.slow_harmonics;
    const double p = axis == 0 ? p1 : p2;
    Eigen::VectorXd* d = axis == 0 ? d1 : d2;
    for (int h = 1; h <= harmonics; ++h, col += 2) {
      const double a = kTwoPi * h * p, c = std::cos(a), s = std::sin(a);
      (*phi)(col) = c;
      (*phi)(col + 1) = s;
      if (d) {
        (*d)(col) = -kTwoPi * h * s;
        (*d)(col + 1) = kTwoPi * h * c;
      }
    }
  }
}

Eigen::Map<const Eigen::MatrixXd> FourierEkf::Coefficients() const {
  return Eigen::Map<const Eigen::MatrixXd>(x_.data() + 4, dim_, terms());
}

Result<FourierEkf> FourierEkf::Learn(const Eigen::MatrixXd& appearances, const Eigen::VectorXd& times,
                                     const FourierEkfOptions& options) {
  if (options.fast_harmonics < 1 || options.slow_harmonics < 1 || options.fast_harmonics > 20 ||
      options.slow_harmonics > 20)
    return Status::InvalidArgument("Fourier-EKF: harmonics must be in [1, 20]");
  if (!(options.rate_noise >= 0 && options.phase_noise >= 0 && options.coefficient_noise >= 0 &&
        options.min_measurement_sigma > 0))
    return Status::InvalidArgument("Fourier-EKF: noise levels must be >= 0 (the sigma floor > 0)");
  const int m = static_cast<int>(appearances.cols());
  if (times.size() != m || m < 3) return Status::InvalidArgument("Fourier-EKF: need >= 3 frames with their times");
  NRMC_RETURN_IF_ERROR(CheckFinite(appearances, "Fourier-EKF learning frames"));
  for (int j = 1; j < m; ++j)
    if (!(times(j) > times(j - 1))) return Status::InvalidArgument("Fourier-EKF: learning times must increase");
  const double dt = (times(m - 1) - times(0)) / (m - 1);
  auto periods = EstimateTwoPeriods(appearances, dt, options.periods);
  if (!periods.ok()) return periods.status().WithContext("Fourier-EKF");
  FourierEkf f;
  f.options_ = options;
  f.dim_ = static_cast<int>(appearances.rows());
  f.nominal_[0] = 1.0 / periods->fast_s;
  f.nominal_[1] = 1.0 / periods->slow_s;
  const int n_terms = f.terms();
  // Coefficients by least squares on linear phases from times(0).
  Eigen::MatrixXd design(m, n_terms);
  Eigen::VectorXd phi;
  for (int j = 0; j < m; ++j) {
    const double age = times(j) - times(0);
    f.Basis(age * f.nominal_[0], age * f.nominal_[1], &phi, nullptr, nullptr);
    design.row(j) = phi.transpose();
  }
  const Eigen::MatrixXd normal = design.transpose() * design + 1e-9 * m * Eigen::MatrixXd::Identity(n_terms, n_terms);
  const Eigen::MatrixXd b = normal.ldlt().solve(design.transpose() * appearances.transpose()).transpose();  // D x terms
  const Eigen::MatrixXd residual = appearances - b * design.transpose();
  const Eigen::MatrixXd centred = appearances.colwise() - appearances.rowwise().mean();
  f.signal_rms_ = std::sqrt(centred.squaredNorm() / centred.size());
  f.sigma2_ = std::max(residual.squaredNorm() / residual.size(), options.min_measurement_sigma * options.min_measurement_sigma);
  const int n = 4 + f.dim_ * n_terms;
  f.x_.resize(n);
  f.x_.head<4>() << 0, f.nominal_[0], 0, f.nominal_[1];
  f.x_.tail(n - 4) = Eigen::Map<const Eigen::VectorXd>(b.data(), b.size());
  f.p_ = Eigen::MatrixXd::Zero(n, n);
  f.p_.diagonal().head<4>() << 1e-4, std::pow(0.05 * f.nominal_[0], 2), 1e-4, std::pow(0.05 * f.nominal_[1], 2);
  f.p_.diagonal().tail(n - 4).setConstant(std::pow(0.05 * f.signal_rms_, 2) + f.sigma2_);
  f.last_t_ = times(0);
  for (int j = 1; j < m; ++j) NRMC_RETURN_IF_ERROR(f.Observe(appearances.col(j), times(j)));
  return f;
}

Status FourierEkf::Observe(const Eigen::VectorXd& y, double t) {
  if (y.size() != dim_)
    return Status::InvalidArgument("Fourier-EKF: " + std::to_string(y.size()) + " values, expected " + std::to_string(dim_));
  NRMC_RETURN_IF_ERROR(CheckFinite(y, "Fourier-EKF frame"));
  if (!std::isfinite(t)) return Status::InvalidArgument("Fourier-EKF: non-finite time");
  if (!(t > last_t_)) return Status::Ok();
  const double dt = t - last_t_;
  const int n = static_cast<int>(x_.size()), n_terms = terms();
  // Predict: phases advance with their rates; rates and coefficients random walks.
  x_(0) += x_(1) * dt;
  x_(2) += x_(3) * dt;
  // P <- F P F' with F = I + dt (e_0 e_1' + e_2 e_3').
  for (int a : {0, 2}) p_.row(a) += dt * p_.row(a + 1);
  for (int a : {0, 2}) p_.col(a) += dt * p_.col(a + 1);
  const double qp = options_.phase_noise * options_.phase_noise;
  for (int a = 0; a < 2; ++a) {
    const double qr = std::pow(options_.rate_noise * nominal_[a], 2);
    const int i = 2 * a;
    p_(i, i) += qp * dt + qr * dt * dt * dt / 3;
    p_(i, i + 1) += qr * dt * dt / 2;
    p_(i + 1, i) += qr * dt * dt / 2;
    p_(i + 1, i + 1) += qr * dt;
  }
  p_.diagonal().tail(n - 4).array() += std::pow(options_.coefficient_noise * signal_rms_, 2) * dt;
  // Update with the frame.
  Eigen::VectorXd phi, d1, d2;
  Basis(x_(0), x_(2), &phi, &d1, &d2);
  const Eigen::Map<const Eigen::MatrixXd> b = Coefficients();
  Eigen::MatrixXd h = Eigen::MatrixXd::Zero(dim_, n);
  h.col(0) = b * d1;
  h.col(2) = b * d2;
  for (int j = 0; j < n_terms; ++j)
    for (int d = 0; d < dim_; ++d) h(d, 4 + d + dim_ * j) = phi(j);
  const Eigen::VectorXd innovation = y - b * phi;
  const Eigen::MatrixXd ph = p_ * h.transpose();
  Eigen::MatrixXd s = h * ph;
  s.diagonal().array() += sigma2_;
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(s);
  const Eigen::MatrixXd gain = ldlt.solve(ph.transpose()).transpose();  // n x D
  x_ += gain * innovation;
  p_ -= gain * ph.transpose();
  p_ = 0.5 * (p_ + p_.transpose());
  for (int a = 0; a < 2; ++a) x_(2 * a + 1) = std::clamp(x_(2 * a + 1), 0.7 * nominal_[a], 1.3 * nominal_[a]);
  x_(0) -= std::floor(x_(0));
  x_(2) -= std::floor(x_(2));
  last_t_ = t;
  return Status::Ok();
}

Eigen::VectorXd FourierEkf::Predict(double t) const {
  Eigen::VectorXd phi;
  const double ahead = t - last_t_;
  Basis(x_(0) + x_(1) * ahead, x_(2) + x_(3) * ahead, &phi, nullptr, nullptr);
  return Coefficients() * phi;
}

Eigen::VectorXd FourierEkf::PredictVelocity(double t) const {
  Eigen::VectorXd phi, d1, d2;
  const double ahead = t - last_t_;
  Basis(x_(0) + x_(1) * ahead, x_(2) + x_(3) * ahead, &phi, &d1, &d2);
  return Coefficients() * (d1 * x_(1) + d2 * x_(3));
}

double FourierEkf::phase_fast(double t) const { return WrapPhase(x_(0) + x_(1) * (t - last_t_)); }

}  // namespace nrmc
