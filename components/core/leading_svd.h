// The leading singular pairs of a D x n matrix X by the smaller Gram matrix,
// polished by a Rayleigh-Ritz step (docs/design.md, "Subspace and manifold",
// "PCA algorithm"). Shared by FitPca and IncrementalPca::Update.
//
//   n <= D: G = X^T X (n x n), P = the top-k eigenvectors of G (right vectors);
//   n >  D: G = X X^T (D x D), P = orth(X^T E_k), E_k its top-k eigenvectors;
//   then Y = X P (D x k) = Q R (thin Householder QR), R = U_R S V_R^T (Jacobi):
//   U = Q U_R, sigma = S.
// G is formed by BLAS dsyrk and decomposed by LAPACK dsyevr (OpenBLAS): only
// the k wanted eigenpairs are computed. G alone would give the singular
// values to eps * sigma_1^2 / sigma_i^2 relative and the vectors to
// eps * sigma_1^2 / gap; the polish (one pass over X) makes both as accurate
// as a direct SVD of X (errors ~ eps * sigma_1 / sigma_i), because Y's
// singular pairs are those of X up to the (squared) angle of P.
#pragma once

#include <cstdint>
#include <functional>

#include <Eigen/Core>

namespace nrmc {

struct LeadingSvd {
  Eigen::MatrixXd u;               // D x k, orthonormal columns
  Eigen::VectorXd sigma;           // k singular values, descending (polished)
  Eigen::VectorXd gram_eigenvalues;  // with choose_k: every eigenvalue of G, descending, >= 0
  int power_iterations = 0;          // RandomizedLeadingSvd: the iterations it ran (it may stop early)
};

// The leading k singular pairs of x. k = max_k clamped to [0, min(D, n)], or,
// when choose_k is given, choose_k(every eigenvalue of G, descending, >= 0,
// accurate to eps * sigma_1^2 absolute; also returned in gram_eigenvalues)
// clamped likewise. Single-threaded (BLAS runs on one thread).
LeadingSvd ComputeLeadingSvd(const Eigen::MatrixXd& x, int max_k,
                             const std::function<int(const Eigen::VectorXd&)>& choose_k = nullptr);

// Randomized subspace iteration (Halko, Martinsson & Tropp 2011, Alg. 4.4,
// as scikit-learn's randomized_svd): a seeded Gaussian sketch of k +
// oversampling columns, then at most power_iterations passes of X X^T, each
// normalised by LU (scikit-learn's range finder) and followed by the
// Rayleigh-Ritz pairs of the iterate; it stops early once the leading k left
// vectors have settled (moved less than 1e-12 in angle between two iterates).
// 1 + 2 i passes over X for i iterations; for k much smaller than min(D, n)
// it is cheaper than the Gram matrix (D^2 n or n^2 D). With `mean` (D entries;
// empty: none) it decomposes X - mean 1^T without forming it (the centring is a
// rank-1 correction of each product).
LeadingSvd RandomizedLeadingSvd(const Eigen::MatrixXd& x, const Eigen::VectorXd& mean, int k, int oversampling,
                                int power_iterations, uint64_t seed);

// X^T X (transpose = true) or X X^T, the full symmetric matrix (BLAS dsyrk).
Eigen::MatrixXd GramMatrix(const Eigen::MatrixXd& x, bool transpose);

}  // namespace nrmc
