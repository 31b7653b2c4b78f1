// Linear subspace of appearance vectors: batch PCA with the energy criterion.
//
// Mean mu, the singular values and leading left vectors of the centred data
// A = [a_1 - mu ... a_M - mu] (by the smaller Gram matrix, polished, or a
// randomized sketch with max_rank: docs/design.md, "PCA algorithm"),
// eigenvalues lambda_i = sigma_i^2 / (M - 1); keep the smallest k with
// sum_{i<=k} lambda_i / sum_i lambda_i >= theta (docs/design.md, "Subspace and manifold") and, when
// max_residual_rms > 0, whose discarded part leaves at most that RMS error per
// point: sqrt(sum_{i>k} lambda_i (M-1)/M / (D/2)) <= max_residual_rms. Theta alone
// measures energy, not pixels: for a 100 px sway theta = 0.99 keeps one component
// and throws away ~9 px of appearance. The floor never buys components that
// are noise: with noise_floor_factor > 0, a component whose eigenvalue is below
// noise_floor_factor x the median eigenvalue of those theta did not need (an
// estimate of the isotropic noise level) is not added for the floor; max_k caps k.
// That rule is SelectPcaRank, shared with IncrementalPca::ToSubspace. Basis signs are
// fixed (the entry of largest magnitude of each basis vector is positive) so
// coordinates are reproducible. Immutable after fitting; thread-compatible.
#pragma once

#include <Eigen/Core>

#include "core/status.h"

namespace nrmc {

struct Subspace {
  Eigen::VectorXd mean;          // D
  Eigen::MatrixXd basis;         // D x k, orthonormal columns
  Eigen::VectorXd eigenvalues;   // all min(D, M) eigenvalues (max_rank: the leading ones), descending
  double theta = 0.99;

  int dim() const { return static_cast<int>(mean.size()); }
  int k() const { return static_cast<int>(basis.cols()); }
  // Fraction of the total variance held by the first `n` components.
  double EnergyFraction(int n) const;
  // Coordinates c = E_k^T (a - mu). The caller guarantees a.size() == dim().
  Eigen::VectorXd Coordinates(const Eigen::VectorXd& a) const;
  // Reconstruction a = mu + E_k c (eq. 1 with the mean put back).
  Eigen::VectorXd Reconstruct(const Eigen::VectorXd& c) const;
  // ||(a - mu) - E_k E_k^T (a - mu)||: the part of a the subspace cannot hold.
  double OutOfSubspaceResidual(const Eigen::VectorXd& a) const;
};

struct PcaOptions {
  double theta = 0.99;           // energy to keep, in (0, 1]
  double max_residual_rms = 0;   // per-point RMS the discarded part may leave (data units; 0: off)
  double noise_floor_factor = 0; // > 0: stop the residual floor at the noise level (see above)
  int max_k = 0;                 // cap on k (0: none)
  // > 0: compute only the leading max_rank components and eigenvalues (the rank
  // rule's total variance is still the whole trace); 0: all min(D, M).
  int max_rank = 0;
};

// Fits the subspace to the columns of `data` (D x M). Errors: empty training
// set, fewer than 2 frames, non-finite values, theta outside (0, 1], no variance.
Result<Subspace> FitPca(const Eigen::MatrixXd& data, const PcaOptions& options = {});

// Checks theta in (0, 1], max_k >= 0, max_rank >= 0 and max_residual_rms finite >= 0 (the
// errors FitPca reports).
Status ValidatePcaOptions(const PcaOptions& options);

// The rank rule above, shared by FitPca and IncrementalPca::ToSubspace so that
// both select k identically: `eigenvalues` descending (the leading ones: the
// rest of the variance is discarded whatever k), `total_variance` > 0 the sum
// over all of them including any not listed, `samples` the (effective) sample
// count M > 1 and `dim` = D. When fewer than min(D, M) eigenvalues are listed,
// the noise guard's median counts the missing ones as sharing the unlisted
// variance evenly. Returns k in [0, eigenvalues.size()]; `options` must be valid.
int SelectPcaRank(const Eigen::VectorXd& eigenvalues, double total_variance, double samples, int dim,
                  const PcaOptions& options);

// Flips each column's sign so its largest-magnitude entry is positive.
void FixBasisSigns(Eigen::MatrixXd* basis);

}  // namespace nrmc
