// Incremental PCA: the sequential Karhunen-Loeve update with a running mean
// (Ross, Lim, Lin & Yang 2008, "Incremental Learning for Robust Visual
// Tracking", IJCV 77, Sec. 3.1-3.2 / Alg. 1), with exponential forgetting.
//
// State: weighted count n, mean mu (D), orthonormal basis U (D x r), singular
// values S (r, descending) and the total scatter t. Every sample a_j carries
// the weight w_j = f^(number of updates after the one that brought it), and
//   n = sum_j w_j,  mu = sum_j w_j a_j / n,
//   U diag(S)^2 U^T = W = sum_j w_j (a_j - mu)(a_j - mu)^T  (the weighted scatter),
//   t = trace(W)  (also the part max_rank discarded).
// A batch B (D x m, mean mu_B) is merged as
//   n'   = f n + m,  mu' = (f n mu + m mu_B) / n',
//   B^   = [B - mu_B 1^T,  sqrt(f n m / (f n + m)) (mu_B - mu)],
//   X    = [sqrt(f) U diag(S),  B^]  (D x (r + m + 1)),  X X^T = W',
//   U' S' = the leading left singular pairs of X (ComputeLeadingSvd: the
//           smaller Gram matrix, polished; docs/design.md, "PCA algorithm"),
//           dropped below tol * S'(0), truncated to max_rank,
//   t'   = f t + ||B^||_F^2,
// (scikit-learn's IncrementalPCA stacks the same matrix), then U' is
// re-orthonormalised (thin QR) when ||U'^T U' - I||_F > 1e-10 and its
// column signs are fixed with FixBasisSigns (largest-magnitude entry positive).
// The first Update takes X = B - mu_B 1^T (t = ||B - mu_B 1^T||_F^2).
// This is exact algebra: W' = f W + (B - mu_B 1^T)(B - mu_B 1^T)^T + f n m / n' d d^T
// with d = mu_B - mu, so without max_rank truncation the state is the
// eigen-decomposition of the weighted scatter, up to rounding; with f = 1 that
// is batch PCA (FitPca) of all columns seen: same mean, same S, eigenvalues
// S^2 / (n - 1).
//
// Forgetting convention (f < 1): per update the past count, the past mean's
// weight and the past *scatter* are all multiplied by f (S by sqrt(f)). Ross et
// al. multiply S by f, so their scatter decays by f^2 and forgets twice as
// fast as the mean and the count (memory m / (1 - f^2) samples against
// m / (1 - f)) and Eigenvalues() under-estimate a stationary variance by
// ~1 / (1 + f). Our issue asks for the memory m / (1 - f) for the subspace, the
// same as the mean's: with sqrt(f)
//   * count n converges to m / (1 - f) (constant batch size m; e.g. f = 0.9,
//     m = 10: 100 samples), and so do the memories of the mean and the scatter;
//   * the weight of a distribution left j updates ago is f^j in all three;
//   * Eigenvalues() = S^2 / (n - 1) estimates a stationary variance without the
//     1 / (1 + f) bias (the exact weighted Bessel correction would divide by
//     n - sum_j w_j^2 / n instead of n - 1: an O(1 / n) difference).
// Forgetting is applied per Update call, so the memory in samples depends on
// the batch sizes used.
//
// Rank: r <= min(D, samples seen) and r <= max_rank when max_rank > 0. With
// max_rank the discarded components are gone from U and S for good and the
// update is the usual truncated sequential KL: exact when what it discards is
// zero (exactly low-rank data), approximate otherwise. t keeps their
// variance: ToSubspace's energy criterion is relative to the total variance
// t / (n - 1), as FitPca's is, not to the kept part only.
//
// Thread-compatible: const methods may run concurrently; Update needs exclusive access.
#pragma once

#include <Eigen/Core>

#include "core/status.h"
#include "core/subspace.h"

namespace nrmc {

struct IncrementalPcaOptions {
  double forgetting = 1.0;        // f in (0, 1]: weight of the past (count, mean, scatter) per Update
  int max_rank = 0;               // keep at most this many components (0: min(D, M))
  double rank_tolerance = 1e-12;  // singular values below tol * sigma_max are dropped
};

// Everything an IncrementalPca knows, for persistence (the model store) and
// for resuming updates after a restart.
struct IncrementalPcaState {
  double count = 0;           // effective sample count n
  Eigen::VectorXd mean;       // D
  Eigen::MatrixXd basis;      // D x r, orthonormal
  Eigen::VectorXd sigma;      // r, descending
  double total_scatter = 0;   // weighted total scatter (kept + discarded), see total_scatter()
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

  // A copy of the state; FromState(dim, options, state()) continues identically.
  IncrementalPcaState state() const;
  // Rebuilds an IncrementalPca from a state. Errors: invalid options, sizes
  // that disagree with dim, non-finite values, a non-orthonormal basis
  // (||U^T U - I||_F > 1e-8), sigma not descending or negative, count < 0.
  static Result<IncrementalPca> FromState(int dim, IncrementalPcaOptions options, IncrementalPcaState state);
  // The weighted total scatter of everything seen, including what max_rank
  // discarded (sum of sigma^2 when nothing was discarded).
  double total_scatter() const { return total_scatter_; }
  // total_scatter / (n - 1), the denominator of the energy criterion; never
  // below the kept variance (a state whose total_scatter was not recorded
  // counts as having discarded nothing). 0 while n <= 1.
  double TotalVariance() const;

  // sigma_i^2 / (n - 1) for the r kept components, descending, like FitPca's
  // (FitPca also lists the numerically zero ones; here components below the
  // rank tolerance are dropped). Empty while n <= 1.
  Eigen::VectorXd Eigenvalues() const;

  // A Subspace selected by FitPca's rank rule (SelectPcaRank: theta, residual
  // floor with its noise guard, max_k) with the total variance TotalVariance()
  // and M = n; k <= rank(). eigenvalues = Eigenvalues() (the kept ones only, so
  // the result's EnergyFraction is relative to the kept variance; divide by
  // TotalVariance() for FitPca's). The components not kept (max_rank, rank
  // tolerance) count in the noise guard as sharing the discarded variance
  // evenly. Errors: invalid options, fewer than 2 samples, no variance.
  Result<Subspace> ToSubspace(const PcaOptions& options) const;
  // ToSubspace(PcaOptions{theta}): the energy criterion alone.
  Result<Subspace> ToSubspace(double theta) const;

 private:
  Status ValidateOptions() const;

  int dim_;
  IncrementalPcaOptions options_;
  double count_ = 0;
  Eigen::VectorXd mean_;
  Eigen::MatrixXd basis_;
  Eigen::VectorXd sigma_;
  double total_scatter_ = 0;
};

}  // namespace nrmc
