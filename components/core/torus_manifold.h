// The two-rhythm manifold: a motion made of two periodic rhythms (a heartbeat
// and respiration) traces a torus in the subspace, not a closed curve. It is
// g(phi_1, phi_2), a tensor product of uniform periodic cubic B-splines in the
// phase phi_1 of the fast rhythm (period T_1, knots K_1) and the phase phi_2
// of the slow one (T_2, K_2), so the slow rhythm may modulate the fast one
// (amplitude, position) and not only add to it (docs/design.md, "Two
// rhythms").
//
// Learning: the two periods from the coefficients' periodogram (the pair of
// peaks that two short Fourier series fit best), refined by that fit; then phases and surface alternately: a surface fitted to the
// phases, the phases re-estimated by the two-phase Kalman filter and an RTS
// smoother over the training frames, the surface refitted — so a heart rate
// that varies within the training set is followed rather than smeared.
//
// Tracking: TwoPhaseTracker, an iterated extended Kalman filter on
// (phi_1, rate_1, phi_2, rate_2) whose measurement is the coefficient vector
// itself, c = g(phi_1, phi_2) + noise, with the Huber weight and the
// coefficient-noise estimate of the one-phase PhaseTracker.
//
// TorusManifold is immutable after Fit (thread-compatible); TwoPhaseTracker is
// not thread-safe.
#pragma once

#include <deque>

#include <Eigen/Core>

#include "core/manifold.h"
#include "core/status.h"

namespace nrmc {

struct TorusOptions {
  int knots_fast = 20;        // K_1, along the fast rhythm
  int knots_slow = 8;         // K_2, along the slow one
  double smoothing = 1e-2;    // weight of the second-difference penalty along each axis (relative)
  int refinements = 3;        // phase re-estimation passes over the training frames
  double min_period_s = 0.05, max_period_s = 20.0;
};

struct TwoPeriods {
  double fast_s = 0, slow_s = 0;
};
// The periods of the two rhythms in a coefficient series (k x M, sampled
// every dt): among the periodogram's strongest peaks (at most 8, each
// interpolated, within [1 / max_period_s, 1 / min_period_s]), the pair whose
// surface (linear phases) leaves the least residual; harmonics of one rhythm
// explain no more than the rhythm alone, so they lose; both periods refined
// by that residual. Errors: too short a series; one rhythm only (the second
// explains < 0.5 % of the variance beyond the best single Fourier series
// of three harmonics).
Result<TwoPeriods> EstimateTwoPeriods(const Eigen::MatrixXd& coeffs, double dt, const TorusOptions& options);

class TorusManifold {
 public:
  // Fits the surface to coefficients (k x M, frame j at t = j dt, frame 0 at
  // phases (0, 0)). Errors: bad sizes or values, too few frames for the
  // knots (two per control point), a single rhythm.
  static Result<TorusManifold> Fit(const Eigen::MatrixXd& coeffs, double dt, const TorusOptions& options);
  // From control points (k x K_1 K_2, column i_1 + K_1 i_2), for the model's
  // DDS message and file. Errors: sizes, non-finite values, periods <= 0.
  static Result<TorusManifold> FromControlPoints(Eigen::MatrixXd control, int knots_fast, double period_fast_s,
                                                 double period_slow_s, double fit_rms = 0);

  int dim() const { return static_cast<int>(control_.rows()); }
  int knots_fast() const { return knots_fast_; }
  int knots_slow() const { return static_cast<int>(control_.cols()) / knots_fast_; }
  double period_fast() const { return period_fast_; }
  double period_slow() const { return period_slow_; }
  const Eigen::MatrixXd& control_points() const { return control_; }
  double fit_rms() const { return fit_rms_; }

  Eigen::VectorXd Eval(double phase_fast, double phase_slow) const;
  // g and its partial derivatives (per cycle) as the columns of `jacobian` (k x 2).
  Eigen::VectorXd EvalWithJacobian(double phase_fast, double phase_slow, Eigen::MatrixXd* jacobian) const;

 private:
  TorusManifold(Eigen::MatrixXd control, int knots_fast, double fast, double slow)
      : control_(std::move(control)), knots_fast_(knots_fast), period_fast_(fast), period_slow_(slow) {}
  Eigen::MatrixXd control_;  // k x (K_1 K_2)
  int knots_fast_ = 0;
  double period_fast_ = 0, period_slow_ = 0;
  double fit_rms_ = 0;
};

// The filter on x = (phi_1, rate_1, phi_2, rate_2) (unwrapped phases, cycles
// per second), shared by the tracker and the training smoother.
struct TwoPhaseState {
  Eigen::Vector4d x = Eigen::Vector4d::Zero();
  Eigen::Matrix4d p = Eigen::Matrix4d::Identity();
};

class TwoPhaseTracker {
 public:
  TwoPhaseTracker(const TorusManifold* torus, PhaseTrackerOptions options);

  // Feeds the coefficients seen at time t (increasing). Acquires from the
  // window on the first calls and after a loss. The projection's phase is the
  // fast rhythm's.
  Projection Update(const Eigen::VectorXd& c, double t);
  bool acquired() const { return acquired_; }
  // Phases (fast, slow) at time t, extrapolated with the rates, wrapped.
  Eigen::Vector2d PhasesAt(double t) const;
  Eigen::Vector2d rates() const { return {state_.x(1), state_.x(3)}; }
  double last_time() const { return last_t_; }
  int reacquisitions() const { return reacquisitions_; }

  // One filter step (predict over dt, iterated update with c) with the
  // options' noise; returns the distance |c - g| after it. Also the smoother's.
  static double Step(const TorusManifold& torus, const PhaseTrackerOptions& options, double sigma2, double dt,
                     const Eigen::VectorXd& c, TwoPhaseState* state, TwoPhaseState* predicted = nullptr);

 private:
  struct Sample {
    Eigen::VectorXd c;
    double t;
  };
  void Acquire(double t);
  const TorusManifold* torus_;
  PhaseTrackerOptions options_;
  std::deque<Sample> window_;
  bool acquired_ = false;
  TwoPhaseState state_;
  double last_t_ = 0;
  double sigma2_ = 0;
  int far_frames_ = 0, reacquisitions_ = 0;
};

}  // namespace nrmc
