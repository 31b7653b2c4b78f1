// Model update from new frames: when the object's motion changed and the
// predictor's errors stay large, the learner folds recent reference-view
// frames into its incremental PCA and re-fits the appearance manifold,
// instead of relearning from scratch (docs/design.md, "Model update").
//
// Steps (UpdateAppearanceModel):
//  1. Subspace: the frames are merged into a copy of the learner's
//     IncrementalPca (with the update's forgetting); the new subspace is cut
//     from it with the learning rank rule (energy theta + residual floor).
//  2. Prior: the old manifold re-expressed in the new basis,
//     C' = E_new^T (mu_old + E_old C - mu_new), column by column. A B-spline
//     is affine in its control points, so the curve of C' is the orthogonal
//     projection of the old curve mu_old + E_old g(phi) onto the new affine
//     subspace: exact when span(E_new) holds the old curve (and mu_new - mu_old).
//  3. Re-fit: coefficients c_j = E_new^T (a_j - mu_new); period re-estimated
//     (autocorrelation of the series resampled onto the dt grid, then refined
//     by the fold residual, as Manifold::Fit does) when the frames span at
//     least min_periods old periods, else kept; phases
//     phi_j = phi0 + (t_j - t_0) / T_new with phi0 aligning the frames to the
//     prior curve (grid + golden section), so the phase origin is kept; control
//     points by least squares over the frames + Manifold::Fit's periodic
//     second-difference smoothing + prior_weight ||C - C'||^2.
//  4. Commit: *pca is replaced by the updated copy only when everything
//     succeeded; on any error it is left untouched.
//
// Pure functions; the caller serialises access to the IncrementalPca.
#pragma once

#include <Eigen/Core>

#include "core/appearance_model.h"
#include "core/incremental_pca.h"
#include "core/manifold.h"
#include "core/status.h"
#include "core/subspace.h"

namespace nrmc {

struct ModelUpdateOptions {
  // Forgetting etc. for the subspace update; the committed IncrementalPca
  // carries these options afterwards. f = 0.5: one update halves the weight
  // of everything learned before, so a changed motion dominates at once.
  IncrementalPcaOptions pca{0.5, 0, 1e-12};
  PcaOptions rank = LearnOptions().pca;  // the rank rule (theta on the total variance, residual floor)
  ManifoldOptions manifold;              // knots must equal the current model's knots
  // Weight of the re-expressed old curve in the re-fit, in samples per knot:
  // a phase covered by n new samples per knot is pulled towards the old curve
  // by about prior_weight / (n + prior_weight) of their difference, so this is
  // small (1e-3: ~1e-4 of a changed shape at 10 samples per knot) and the new
  // samples decide where they exist, while in phases they do not cover it
  // still dominates the smoothing (whose weight per knot is
  // smoothing x samples per knot, and acts on second differences only).
  double prior_weight = 1e-3;
  // The period is re-estimated only when the frames span at least this many
  // (old) periods; otherwise the old period is kept.
  double min_periods = 2.0;
};

struct ModelUpdateReport {
  int old_k = 0, new_k = 0;
  double old_period_s = 0, new_period_s = 0;
  bool period_reestimated = false;
  double phase_offset = 0;  // phi0: the phase of the first new frame, in [0, 1)
  double fit_rms = 0;       // RMS distance of the new coefficients to the new curve
  // Largest principal angle between the old and the new kept subspaces, over
  // the min(old_k, new_k) angles.
  double max_principal_angle_rad = 0;
  int frames = 0;
};

// Updates `current` with new frames. appearances: D x m reference-view
// appearances (normalised coordinates); times: m seconds, strictly
// increasing (not necessarily uniform: frames can be lost); dt: the nominal
// frame interval. `pca` holds the learner's IncrementalPca (built from the
// training frames) and is advanced only on success; so is `report` written.
// The new model keeps the old phase origin and knots. Errors (nothing changes):
// null pca or one without samples, D differing from the model or the pca,
// size mismatch, fewer than 10 frames, times not finite and increasing,
// non-finite values, knots differing from the current model's, bad options,
// a failed period estimate.
Result<AppearanceModel> UpdateAppearanceModel(const AppearanceModel& current, IncrementalPca* pca,
                                              const Eigen::MatrixXd& appearances, const Eigen::VectorXd& times,
                                              double dt, const ModelUpdateOptions& options,
                                              ModelUpdateReport* report = nullptr);

// Step 2 alone: control points (k_from x K, in `from`'s coordinates) re-expressed
// in `to`'s coordinates, C' = E_to^T (mu_from + E_from C - mu_to). The caller
// guarantees from.dim() == to.dim() and control.rows() == from.k().
Eigen::MatrixXd ReexpressControlPoints(const Subspace& from, const Subspace& to, const Eigen::MatrixXd& control);

// Principal angles (radians, ascending) between span(a) and span(b), both
// orthonormal D x k: acos of the singular values of a^T b; min(k_a, k_b) of them.
Eigen::VectorXd PrincipalAngles(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b);

}  // namespace nrmc
