// The learned appearance model (subspace + manifold) and the predictor that
// uses it: project an observed reference-view appearance onto the manifold,
// track its phase, and predict the appearance and its velocity ahead.
//
// This is what the manifold learner computes and the predictor process runs.
// AppearanceModel is immutable (thread-compatible); AppearancePredictor is
// not thread-safe and must outlive nothing but its model pointer.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <utility>

#include <Eigen/Core>

#include "core/camera.h"
#include "core/fourier_ekf.h"
#include "core/manifold.h"
#include "core/status.h"
#include "core/subspace.h"
#include "core/torus_manifold.h"

namespace nrmc {

// With two rhythms (LearnOptions.rhythms = 2) the model also carries the
// torus g(phi_1, phi_2) and the predictor tracks both phases on it; the
// one-phase manifold is then the fit at the fast rhythm's period (what a
// one-phase predictor would use). docs/design.md, "Two rhythms".
struct AppearanceModel {
  Subspace subspace;
  Manifold manifold;
  std::optional<TorusManifold> torus;
};

// Model checks (docs/design.md, "Model checks"): the bounds every model the
// learner can produce satisfies. One set of checks for the model store (load
// and save), the DDS conversion of a received model and the learner's commit,
// so what one of them refuses none of them takes. Errors read
// "<what>: <field> ..." (what: a file's path, "model v3", ...).
inline constexpr int kMaxModelDim = 2000000;  // D = 2N
// ManifoldConfig.knots' range (idl/config.proto): the learner never fits more.
inline constexpr int kMaxModelKnots = 10000;
inline constexpr int64_t kMaxModelEntries = int64_t{1} << 26;  // per matrix: 512 MiB of doubles

// What travels with a model (message and file) besides the model itself.
struct ModelHeader {
  uint64_t learned_frames = 0;  // training frames M (+ the frames of every update)
  double dt = 0;                // their spacing, s
  Pose reference_pose = Pose::Identity();
};

// A model's sizes and scalars, as a message or a file declares them.
struct ModelFields {
  int64_t dim = 0, k = 0, knots = 0, eigenvalues = 0;
  double theta = 0, period_s = 0, fit_rms = 0;
  // The torus (two rhythms); knots_slow 0: none.
  int64_t torus_knots_fast = 0, torus_knots_slow = 0;
  double torus_period_fast_s = 0, torus_period_slow_s = 0, torus_fit_rms = 0;
};
ModelFields FieldsOf(const AppearanceModel& model);

// Everything but the arrays' contents, before anything is copied or
// allocated (products in 64 bits): D even in [6, kMaxModelDim] (at least 3
// points); k in [1, D]; knots in [4, kMaxModelKnots] and at most
// learned_frames / 2 (the fit needs 2 frames per knot); k to
// min(D, learned_frames) eigenvalues; D x k and k x knots at most
// kMaxModelEntries; theta in (0, 1]; dt finite and > 0; period finite in
// [2 dt, learned_frames x dt] (sampled at least twice a period, estimated
// within the frames); fit_rms finite >= 0; the reference pose a rotation
// (||R^T R - I||_F <= 1e-6, det > 0) with a finite translation. With a torus:
// K_1, K_2 in [4, kMaxModelKnots], K_1 K_2 <= learned_frames / 2 and
// k K_1 K_2 <= kMaxModelEntries, both periods as period_s, its fit_rms >= 0.
Status CheckModelHeader(const ModelFields& fields, const ModelHeader& header, const std::string& what);
// CheckModelHeader, then the arrays: finite, an orthonormal basis
// (||B^T B - I||_F <= 1e-8), eigenvalues >= 0 and descending.
Status ValidateModel(const AppearanceModel& model, const ModelHeader& header, const std::string& what);

struct LearnOptions {
  // Theta = 0.99 plus a residual floor of 2.5e-5 (normalised; 0.02 px at f = 800):
  // prediction must be sub-pixel, and energy alone does not guarantee it. The
  // floor stops at 10x the estimated noise level, so noisy data do not buy noise.
  PcaOptions pca{0.99, 2.5e-5, 10.0, 0};
  ManifoldOptions manifold;
  int rhythms = 1;     // 2: also the two-rhythm torus (manifold_learner.manifold.rhythms)
  TorusOptions torus;  // its knots and smoothing (periods searched within manifold's range)
};

// Learns the model from training appearances (2N x M, reference view,
// normalised coordinates) sampled every dt seconds.
Result<AppearanceModel> LearnAppearanceModel(const Eigen::MatrixXd& appearances, double dt,
                                             const LearnOptions& options);

struct Observation {
  double phase = 0;            // tracked phase after this frame
  double measured_phase = 0;   // projection of this frame alone
  double manifold_distance = 0;    // ||c - g(phi*)||
  double subspace_residual = 0;    // ||(a - mu) - E_k c||
};

class AppearancePredictor {
 public:
  AppearancePredictor(const AppearanceModel* model, PhaseTrackerOptions options);

  // Feeds a reference-view appearance seen at time t. Errors: wrong size,
  // non-finite values.
  Result<Observation> Observe(const Eigen::VectorXd& appearance, double t);
  // The heart-motion literature's baseline instead of the manifold
  // (predictor.predictor FOURIER_EKF): it predicts, the model only gives the
  // subspace residual. TakeFourierEkf hands it on to the next model's predictor.
  void UseFourierEkf(FourierEkf f) { fourier_.emplace(std::move(f)); }
  std::optional<FourierEkf> TakeFourierEkf() { return std::exchange(fourier_, std::nullopt); }
  bool ready() const { return fourier_ ? true : two_ ? two_->acquired() : tracker_.acquired(); }
  // Predicted appearance at time t (normally t = last observation + h):
  // a = mu + E_k g(phi(t)) (two rhythms: g(phi_1(t), phi_2(t))).
  Eigen::VectorXd PredictAppearance(double t) const;
  // Appearance velocity due to the object at time t: E_k g'(phi) omega
  // (two rhythms: E_k (dg/dphi_1 omega_1 + dg/dphi_2 omega_2)).
  Eigen::VectorXd PredictVelocity(double t) const;
  // The (fast rhythm's) phase at t, its rate (cycles/s) and the reacquisitions.
  double PhaseAt(double t) const {
    return fourier_ ? fourier_->phase_fast(t) : two_ ? two_->PhasesAt(t)(0) : tracker_.PhaseAt(t);
  }
  double phase() const {
    return fourier_ ? fourier_->phase_fast(fourier_->last_time())
                    : two_ ? two_->PhasesAt(two_->last_time())(0) : tracker_.phase();
  }
  double rate() const { return fourier_ ? fourier_->rate_fast() : two_ ? two_->rates()(0) : tracker_.rate(); }
  // The time of the last observation.
  double last_time() const {
    return fourier_ ? fourier_->last_time() : two_ ? two_->last_time() : tracker_.last_time();
  }
  int reacquisitions() const { return fourier_ || !two_ ? tracker_.reacquisitions() : two_->reacquisitions(); }
  bool two_rhythms() const { return two_.has_value(); }
  const AppearanceModel& model() const { return *model_; }

 private:
  const AppearanceModel* model_;
  PhaseTracker tracker_;
  std::optional<TwoPhaseTracker> two_;  // the model has a torus
  std::optional<FourierEkf> fourier_;   // the baseline predicts
};

}  // namespace nrmc
