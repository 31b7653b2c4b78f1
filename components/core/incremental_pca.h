// Incremental PCA: the sequential Karhunen-Loeve update with a running mean
// (Ross, Lim, Lin & Yang 2008, "Incremental Learning for Robust Visual
// Tracking", IJCV 77, Sec. 3.1-3.2 / Alg. 1).
//
// State: mean mu (D), orthonormal basis U (D x r), singular values S (r,
// descending) and the effective sample count n. U diag(S)^2 U^T is the scatter
// sum_j (a_j - mu)(a_j - mu)^T of everything seen (weighted, see below). A batch B
// (D x m, mean mu_B) is merged as
//   n'   = f n + m,  mu' = (f n mu + m mu_B) / n',
//   B^   = [B - mu_B 1^T,  sqrt(f n m / (f n + m)) (mu_B - mu)],
//   B~   = orth(B^ - U U^T B^)  (columns with singular value <= tol * scale dropped),
//   R    = [[f diag(S), U^T B^], [0, B~^T (B^ - U U^T B^)]] = U_R S_R V_R^T,
//   U'   = [U B~] U_R,  S' = S_R  (dropped below tol * S_R(0), truncated to max_rank),
// then U' is re-orthonormalised (thin QR) when ||U'^T U' - I||_F > 1e-10 and its
// column signs are fixed with FixBasisSigns (largest-magnitude entry positive).
// The first Update is the thin SVD of the mean-centred batch.
//
// With f = 1 and no truncation the result equals batch PCA (FitPca) of all
// columns seen, up to rounding: same mean, same S, eigenvalues S^2 / (n - 1).
//
// Forgetting convention (f < 1), as in Ross et al.: per update the past count
// and the past mean weight are multiplied by f, while the past singular values
// are multiplied by f, i.e. the past *scatter* by f^2. Hence
//   * count n converges to m / (1 - f) (the "effective memory" in samples,
//     for a constant batch size m; e.g. f = 0.9, m = 10: 100 samples),
//   * the scatter's memory is shorter: m / (1 - f^2) samples (f = 0.9, m = 10:
//     ~52.6), so Eigenvalues() = S^2 / (n - 1) under-estimates the variance of
//     a stationary distribution by about (1 - f) / (1 - f^2) = 1 / (1 + f).
//   They are exact sample-covariance eigenvalues only for f = 1.
//   Forgetting is applied per Update call, so the memory in samples depends on
//   the batch sizes used.
//
// Rank: r <= min(D, floor of samples seen) and r <= max_rank when max_rank > 0.
// With max_rank, the discarded tail is lost for good: Eigenvalues() and
// ToSubspace()'s energy criterion then only know the kept r components (the
// "total variance" is the kept variance), and the update itself is the usual
// truncated (approximate) sequential KL.
//
// Thread-compatible: const methods may run concurrently; Update needs exclusive access.
#pragma once

#include <Eigen/Core>

#include "core/status.h"
#include "core/subspace.h"

namespace nrmc {

struct IncrementalPcaOptions {
  double forgetting = 1.0;        // f in (0, 1]: weight of the past per update batch (Ross et al. 2008)
  int max_rank = 0;               // keep at most this many components (0: min(D, M))
  double rank_tolerance = 1e-12;  // singular values below tol * sigma_max are dropped
};

class IncrementalPca {
 public:
  // `dim` must be >= 1 and the options valid (f in (0, 1], max_rank >= 0,
  // rank_tolerance >= 0); otherwise every Update reports the problem.
  explicit IncrementalPca(int dim, IncrementalPcaOptions options = {});

  // Adds a batch of columns (dim x m, m >= 1). Errors (nothing changes): wrong
  // row count, no columns, non-finite values, invalid options.
  Status Update(const Eigen::MatrixXd& batch);

  int dim() const { return dim_; }
  // Effective number of samples n (f * n + m per update; the plain count for f = 1).
  double count() const { return count_; }
  const Eigen::VectorXd& mean() const { return mean_; }             // D (zeros before any update)
  const Eigen::MatrixXd& basis() const { return basis_; }           // D x r, orthonormal, signs fixed
  const Eigen::VectorXd& singular_values() const { return sigma_; }  // r, descending
  int rank() const { return static_cast<int>(sigma_.size()); }
  const IncrementalPcaOptions& options() const { return options_; }

  // sigma_i^2 / (n - 1) for the r kept components, descending, like FitPca's
  // (FitPca also lists the numerically zero ones; here components below the
  // rank tolerance are dropped). Empty while n <= 1.
  Eigen::VectorXd Eigenvalues() const;

  // A Subspace as FitPca(theta) would return it: the smallest k with
  // sum_{i<=k} lambda_i / sum_i lambda_i >= theta, where the total is over the
  // kept r components (with max_rank the discarded tail is unknown, so the
  // energy is relative to the kept variance). eigenvalues = Eigenvalues().
  // Errors: theta outside (0, 1], fewer than 2 samples, no variance.
  Result<Subspace> ToSubspace(double theta) const;

 private:
  Status ValidateOptions() const;

  int dim_;
  IncrementalPcaOptions options_;
  double count_ = 0;
  Eigen::VectorXd mean_;
  Eigen::MatrixXd basis_;
  Eigen::VectorXd sigma_;
};

}  // namespace nrmc
