// The heart-motion literature's predictor, as a baseline in the same loop: a
// time-varying dual Fourier series on each feature coordinate's trajectory,
//   y_d(t) = b_d0 + sum_{h <= H_1} (a_dh cos h theta_1 + b_dh sin h theta_1)
//                 + sum_{l <= H_2} (c_dl cos l theta_2 + d_dl sin l theta_2),
// with an extended Kalman filter estimating the two phases theta_i, their
// rates omega_i (the heartbeat and respiration frequencies, varying) and the
// coefficients (slowly varying) from each frame (Richa, Bo, Poignet, "Beating
// heart motion prediction for robust visual tracking", ICRA 2010; after
// Bebek and Cavusoglu's Fourier-series model). Prediction extrapolates the
// phases with their rates (docs/design.md, "Two rhythms", the baseline).
//
// Initialised from the learning frames: the two periods by the same
// estimator the two-rhythm manifold uses (EstimateTwoPeriods), the
// coefficients by least squares on linear phases, then the filter run over
// them. State size 4 + D (1 + 2 H_1 + 2 H_2): meant for the few-point runs
// the literature tracks. Not thread-safe.
#pragma once

#include <Eigen/Core>

#include "core/status.h"
#include "core/torus_manifold.h"

namespace nrmc {

struct FourierEkfOptions {
  int fast_harmonics = 3;          // H_1
  int slow_harmonics = 2;          // H_2
  double rate_noise = 0.1;         // rate random walk, relative to the rate, per sqrt(s)
  double phase_noise = 1e-3;       // phase random walk, cycles per sqrt(s)
  double coefficient_noise = 1e-4; // coefficient random walk, relative to the signal RMS, per sqrt(s)
  double min_measurement_sigma = 1e-5;  // floor of the per-coordinate noise (normalised units)
  TorusOptions periods;            // period search range (and its knots, unused here)
};

class FourierEkf {
 public:
  // From learning frames (D x M, reference view, seen at `times`, increasing;
  // the periods are estimated as if evenly spaced by their mean interval).
  // Errors: too few frames, one rhythm only, bad options.
  static Result<FourierEkf> Learn(const Eigen::MatrixXd& appearances, const Eigen::VectorXd& times,
                                  const FourierEkfOptions& options);

  // Feeds a frame seen at time t; a frame not after the last is ignored.
  // Errors: size, non-finite.
  Status Observe(const Eigen::VectorXd& y, double t);
  Eigen::VectorXd Predict(double t) const;          // y(t)
  Eigen::VectorXd PredictVelocity(double t) const;  // dy/dt at t
  double phase_fast(double t) const;                // theta_1(t) / 2 pi, wrapped
  double rate_fast() const { return x_(1); }         // cycles per second
  double period_fast() const { return 1.0 / x_(1); }
  double period_slow() const { return 1.0 / x_(3); }
  double last_time() const { return last_t_; }
  int dim() const { return dim_; }

 private:
  FourierEkf() = default;
  int terms() const { return 1 + 2 * options_.fast_harmonics + 2 * options_.slow_harmonics; }
  // Basis phi(theta_1, theta_2) (phases in cycles) and its derivatives.
  void Basis(double p1, double p2, Eigen::VectorXd* phi, Eigen::VectorXd* d1, Eigen::VectorXd* d2) const;
  Eigen::Map<const Eigen::MatrixXd> Coefficients() const;  // D x terms, from the state

  FourierEkfOptions options_;
  int dim_ = 0;
  Eigen::VectorXd x_;  // (phi_1, rate_1, phi_2, rate_2, vec(B)) with phases in cycles
  Eigen::MatrixXd p_;
  double nominal_[2] = {0, 0};
  double sigma2_ = 0, signal_rms_ = 0;
  double last_t_ = 0;
};

}  // namespace nrmc
