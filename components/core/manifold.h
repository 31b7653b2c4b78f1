// The appearance manifold: a periodic cubic spline g(phi) through the subspace
// coordinates of the training frames, parameterised by phase phi in [0, 1) of
// the estimated period T (docs/design.md, "Subspace and manifold"), plus its projection, a phase tracker
// and prediction.
//
// Phase, not frame index: an oscillation passes the same appearance going out
// and coming back; only phase (and its tracked rate) tells the strokes apart.
// The spline is a least-squares fit of uniform periodic cubic B-splines to
// all training periods at once, which averages them (denoising).
// Manifold is immutable after Fit (thread-compatible); PhaseTracker is not
// thread-safe.
#pragma once

#include <deque>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Dense>

#include "core/status.h"
#include "core/subspace.h"

namespace nrmc {

struct ManifoldOptions {
  int knots = 40;               // periodic spline control points
  double smoothing = 1e-4;      // weight of the second-difference penalty (relative)
  double min_period_s = 0.05;   // search range of the period estimate
  double max_period_s = 20.0;
  bool refine_period = true;    // refine the autocorrelation estimate by fold residual
};

// Period estimate from the coefficient series (k x M, sampled every dt):
// first strong peak of the autocorrelation (unbiased, summed over components),
// parabolic interpolation. Errors: series too short for min_period, no peak.
Result<double> EstimatePeriod(const Eigen::MatrixXd& coeffs, double dt, double min_period_s,
                              double max_period_s);

struct Projection {
  double phase = 0;     // phi* in [0, 1)
  double distance = 0;  // ||c - g(phi*)||
};

class Manifold {
 public:
  // Fits the manifold to coefficients (k x M) of frames sampled every dt seconds,
  // frame 0 at phase 0. Estimates (and refines) the period unless period_s > 0.
  // Errors: bad sizes, non-finite values, too few frames per knot, period failure.
  static Result<Manifold> Fit(const Eigen::MatrixXd& coeffs, double dt, const ManifoldOptions& options,
                              double period_s = 0);

  double period() const { return period_; }
  int dim() const { return static_cast<int>(control_.rows()); }
  int knots() const { return static_cast<int>(control_.cols()); }
  const Eigen::MatrixXd& control_points() const { return control_; }
  // RMS distance of the training coefficients to the fitted curve.
  double fit_rms() const { return fit_rms_; }

  Eigen::VectorXd Eval(double phase) const;
  // dg/dphi (per cycle).
  Eigen::VectorXd Derivative(double phase) const;
  Eigen::VectorXd SecondDerivative(double phase) const;

  // Nearest point searched within +-half_width cycles of `center` (gated local search).
  Projection ProjectNear(const Eigen::VectorXd& c, double center, double half_width) const;
  // Nearest point on the whole curve (global search; nearest-point alone).
  Projection ProjectGlobal(const Eigen::VectorXd& c) const;
  // (Re)acquisition from a short history: the phase phi of the newest sample
  // that best explains window column j as g(phi - rate * ages_s(j)), where
  // ages_s(j) is how long before the newest sample column j was seen. Uses
  // the direction of travel, so it tells the outward from the return stroke.
  // The distance returned is the RMS over the window.
  Projection AcquireFromWindow(const Eigen::MatrixXd& window, const Eigen::VectorXd& ages_s,
                               double rate) const;
  // How much worse (in the acquisition's squared distance summed over the
  // window) the best phase farther than half_width cycles from `phase`
  // explains the window: small when the window cannot tell them apart.
  double AcquisitionMargin(const Eigen::MatrixXd& window, const Eigen::VectorXd& ages_s, double rate, double phase,
                           double half_width) const;

  // Builds a manifold directly from control points (for tests and persistence).
  static Result<Manifold> FromControlPoints(Eigen::MatrixXd control, double period_s, double fit_rms = 0);

 private:
  Manifold(Eigen::MatrixXd control, double period) : control_(std::move(control)), period_(period) {}
  double Refine(const Eigen::VectorXd& c, double phase, double lo, double hi) const;
  Eigen::MatrixXd control_;  // k x K
  double period_ = 0;
  double fit_rms_ = 0;
};

namespace internal {
// The uniform periodic cubic B-spline both manifolds are built of: the four
// weights on a segment at local t in [0, 1) (order 0..2 of d/dt), and the
// segment (its first control point is segment - 1, modulo knots) and local
// parameter of a phase.
struct SegmentWeights {
  double w[4];
};
SegmentWeights SplineWeights(double t, int order);
void LocatePhase(double phase, int knots, int* segment, double* t);
inline int Mod(int i, int n) { return ((i % n) + n) % n; }
}  // namespace internal

struct PhaseTrackerOptions;
namespace internal {
// What both phase trackers do after a frame: the coefficient noise actually
// seen (an EMA of the squared distance, clipped at the Huber threshold,
// floored at max(min_measurement_sigma, fit_rms)^2) into *sigma2, and the
// count of frames farther than reacquire_distance; true when it reaches
// reacquire_frames (reacquire now).
bool AfterPhaseUpdate(const PhaseTrackerOptions& options, double fit_rms, double distance, double* sigma2,
                      int* far_frames);
}  // namespace internal

// Wraps to [0, 1).
double WrapPhase(double phase);
// Wraps a phase difference to [-0.5, 0.5).
double WrapPhaseDelta(double delta);

struct PhaseTrackerOptions {
  double gate_cycles = 0.1;          // half-width of the search around the predicted phase
  double rate_noise = 0.02;          // rate random walk, relative to 1/T, per sqrt(s)
  double phase_noise = 1e-3;         // phase random walk, cycles per sqrt(s)
  double min_measurement_sigma = 1e-5;  // floor of the coefficient noise (subspace units)
  double sigma_smoothing = 0.05;     // EMA factor of the observed coefficient noise
  double reacquire_distance = 0;     // > 0: a distance above this for `reacquire_frames` reacquires
  int reacquire_frames = 5;
  int window_frames = 10;            // history used for acquisition
  double rate_tolerance = 0.3;       // rate kept within (1 +- tol) / T
  double huber_delta = 3.0;          // the data term is Huber beyond this many sigma_c (0: quadratic)
  // Acquisition is decisive when every phase beyond the gate explains the
  // window worse by this many sigma_c^2; until then the window grows (up to
  // one period).
  double acquisition_margin = 25.0;
};

// Kalman filter on (unwrapped phase, rate = cycles/s). Each frame's
// measurement is the MAP phase inside the gate: it minimises
//   |c - g(phi)|^2 / sigma_c^2 + (phi - phi_pred)^2 / P_phiphi,
// so where the manifold folds onto itself (the two strokes of a back-and-forth
// motion meet) the prediction breaks the tie, and where the curve stands
// still (g' ~ 0, the phase unobservable) the effective measurement variance
// sigma_c^2 / |g'|^2 is large and the filter coasts on its rate.
class PhaseTracker {
 public:
  PhaseTracker(const Manifold* manifold, PhaseTrackerOptions options);

  // Feeds the coefficients observed at time t (seconds, increasing). Acquires
  // from the window on the first calls and after a loss.
  Projection Update(const Eigen::VectorXd& c, double t);
  bool acquired() const { return acquired_; }
  double phase() const { return WrapPhase(phase_); }  // filtered, at the last update time
  double rate() const { return rate_; }    // cycles per second
  double last_time() const { return last_t_; }
  // Phase at time t (extrapolated with the rate).
  double PhaseAt(double t) const { return WrapPhase(phase_ + rate_ * (t - last_t_)); }
  int reacquisitions() const { return reacquisitions_; }
  // Frames the acquisition waited for beyond window_frames (not decisive yet).
  int acquisition_extensions() const { return acquisition_extensions_; }

 private:
  struct Sample {
    Eigen::VectorXd c;
    double t;
  };
  void Acquire(double t);
  const Manifold* manifold_;
  PhaseTrackerOptions options_;
  std::deque<Sample> window_;
  bool acquired_ = false, decisive_ = false;
  double phase_ = 0, rate_ = 0, last_t_ = 0;
  Eigen::Matrix2d cov_ = Eigen::Matrix2d::Identity();
  double sigma2_ = 0;  // coefficient noise variance (smoothed)
  int far_frames_ = 0, reacquisitions_ = 0, acquisition_extensions_ = 0;
};

}  // namespace nrmc
