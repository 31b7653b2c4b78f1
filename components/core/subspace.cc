#include "core/subspace.h"

#include <sys/mman.h>

#include <cmath>
#include <cstdint>
#include <algorithm>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/leading_svd.h"

namespace nrmc {

double Subspace::EnergyFraction(int n) const {
  const double total = eigenvalues.sum();
  if (total <= 0) return 0;
  n = std::min<int>(n, static_cast<int>(eigenvalues.size()));
  return eigenvalues.head(std::max(n, 0)).sum() / total;
}

Eigen::VectorXd Subspace::Coordinates(const Eigen::VectorXd& a) const { return basis.transpose() * (a - mean); }

Eigen::VectorXd Subspace::Reconstruct(const Eigen::VectorXd& c) const { return mean + basis * c; }

double Subspace::OutOfSubspaceResidual(const Eigen::VectorXd& a) const {
  const Eigen::VectorXd d = a - mean;
  return (d - basis * (basis.transpose() * d)).norm();
}

void FixBasisSigns(Eigen::MatrixXd* basis) {
  for (Eigen::Index j = 0; j < basis->cols(); ++j) {
    Eigen::Index i_max = 0;
    basis->col(j).cwiseAbs().maxCoeff(&i_max);
    if ((*basis)(i_max, j) < 0) basis->col(j) *= -1.0;
  }
}

namespace {

// data - mean 1^T in memory that asked for transparent huge pages before its
// first write (as numpy does for large arrays): the 4 kB page faults of a
// fresh 160 MB matrix cost as much as a randomized fit in this VM.
// With squared_norm: also ||centred||_F^2, column by column while each column is
// in cache (one pass over the copy less for the truncated fit).
Eigen::MatrixXd Centred(const Eigen::MatrixXd& data, const Eigen::VectorXd& mean, double* squared_norm = nullptr) {
  Eigen::MatrixXd c(data.rows(), data.cols());
  constexpr uintptr_t kHuge = 2 << 20;
  const auto begin = reinterpret_cast<uintptr_t>(c.data());
  const uintptr_t first = (begin + kHuge - 1) & ~(kHuge - 1);
  const uintptr_t end = begin + sizeof(double) * static_cast<uintptr_t>(c.size());
  if (end > first + kHuge) madvise(reinterpret_cast<void*>(first), (end - first) & ~(kHuge - 1), MADV_HUGEPAGE);
  if (squared_norm == nullptr) {
    c = data.colwise() - mean;
    return c;
  }
  double sum = 0;
  for (Eigen::Index j = 0; j < data.cols(); ++j) {
    c.col(j) = data.col(j) - mean;
    sum += c.col(j).squaredNorm();
  }
  *squared_norm = sum;
  return c;
}

}  // namespace

Status ValidatePcaOptions(const PcaOptions& options) {
  if (!(options.theta > 0 && options.theta <= 1))
    return Status::InvalidArgument("PCA: theta = " + std::to_string(options.theta) + " is outside (0, 1]");
  if (options.max_k < 0) return Status::InvalidArgument("PCA: max_k must be >= 0");
  if (options.max_rank < 0) return Status::InvalidArgument("PCA: max_rank must be >= 0");
  if (!(options.max_residual_rms >= 0) || !std::isfinite(options.max_residual_rms))
    return Status::InvalidArgument("PCA: max_residual_rms must be finite and >= 0");
  return Status::Ok();
}

// The arithmetic (and its order) is FitPca's as it always was: the lockstep
// equivalence tests compare exact numbers.
int SelectPcaRank(const Eigen::VectorXd& eigenvalues, double total_variance, double samples, int dim,
                  const PcaOptions& options) {
  const double total = total_variance;
  // Residual per point of the discarded components, in data units.
  const double to_point_ms = (samples - 1) / samples / (dim / 2.0);
  const double max_discarded = options.max_residual_rms * options.max_residual_rms / to_point_ms;
  const int n = static_cast<int>(eigenvalues.size());
  int k = 0;
  double kept = 0;
  while (k < n && kept / total < options.theta * (1 - 1e-12)) kept += eigenvalues(k++);
  if (options.max_residual_rms > 0) {
    double noise_level = 0;
    if (options.noise_floor_factor > 0 && k < n) {
      std::vector<double> rest(eigenvalues.data() + k, eigenvalues.data() + n);
      // A truncated decomposition (IncrementalPca) does not list all the
      // min(D, M) eigenvalues FitPca has: the missing ones share the variance
      // not listed, evenly (the isotropic noise the guard estimates). Without
      // them an exactly low-rank or truncated spectrum would take its own weak
      // modes for the noise. FitPca lists all: nothing is added.
      const double listable = std::min(static_cast<double>(dim), std::floor(samples));
      if (listable > n) {
        const auto unlisted = static_cast<size_t>(listable - n);
        rest.insert(rest.end(), unlisted, std::max(total - eigenvalues.sum(), 0.0) / static_cast<double>(unlisted));
      }
      std::nth_element(rest.begin(), rest.begin() + rest.size() / 2, rest.end());
      noise_level = options.noise_floor_factor * rest[rest.size() / 2];
    }
    while (k < n && total - kept > max_discarded && eigenvalues(k) > noise_level) kept += eigenvalues(k++);
  }
  if (options.max_k > 0) k = std::min(k, options.max_k);
  return k;
}

Result<Subspace> FitPca(const Eigen::MatrixXd& data, const PcaOptions& options) {
  if (data.cols() == 0 || data.rows() == 0) return Status::InvalidArgument("PCA: empty training set");
  if (data.cols() < 2)
    return Status::InvalidArgument("PCA: at least 2 training frames are needed (got " +
                                   std::to_string(data.cols()) + ")");
  NRMC_RETURN_IF_ERROR(ValidatePcaOptions(options));
  NRMC_RETURN_IF_ERROR(CheckFinite(data, "PCA training data"));

  Subspace s;
  s.theta = options.theta;
  s.mean = data.rowwise().mean();
  const double denom = static_cast<double>(data.cols() - 1);
  const double samples = static_cast<double>(data.cols());
  const int dim = static_cast<int>(data.rows());
  const int full = static_cast<int>(std::min(data.rows(), data.cols()));
  const auto no_variance = [] { return Status::FailedPrecondition("PCA: the training set has no variance"); };
  // The leading singular pairs of the centred data by the smaller Gram matrix,
  // polished, or a randomized sketch (core/leading_svd.h; docs/design.md, "PCA algorithm").
  // Randomized subspace iteration (scikit-learn's oversampling 10 and power
  // iterations q: 7 below a tenth of min(D, M), else 4) when its 2 (2q + 2) l
  // flops per entry of X are fewer than the Gram matrix's min(D, M).
  const int power_iterations = 10 * options.max_rank < full ? 7 : 4;
  const bool truncated = options.max_rank > 0 && options.max_rank < full;
  const bool sketch = truncated && 2 * (2 * power_iterations + 2) * (options.max_rank + 10) < full;
  double squared_norm = 0;
  const Eigen::MatrixXd centred = Centred(data, s.mean, truncated ? &squared_norm : nullptr);
  if (truncated) {
    // Only the leading max_rank pairs; the total variance is the trace, so the
    // energy criterion stays relative to all of it. (The sketch could centre
    // implicitly, without the copy, but the cancellation cost 10x in the angle.)
    const double total = squared_norm / denom;
    if (!(total > 1e-300)) return no_variance();
    const LeadingSvd svd =
        sketch ? RandomizedLeadingSvd(centred, Eigen::VectorXd(), options.max_rank, 10, power_iterations, 20240611)
               : ComputeLeadingSvd(centred, options.max_rank);
    s.eigenvalues = svd.sigma.array().square() / denom;
    const int k = SelectPcaRank(s.eigenvalues, total, samples, dim, options);
    s.basis = svd.u.leftCols(k);
  } else {
    double total = 0;
    const LeadingSvd svd = ComputeLeadingSvd(centred, full, [&](const Eigen::VectorXd& gram) {
      s.eigenvalues = gram / denom;
      total = s.eigenvalues.sum();
      return total > 1e-300 ? SelectPcaRank(s.eigenvalues, total, samples, dim, options) : 0;
    });
    if (!(total > 1e-300)) return no_variance();
    // The k selected ones polished; the rest from the Gram matrix, kept descending.
    const Eigen::Index k = svd.sigma.size();
    s.eigenvalues.head(k) = svd.sigma.array().square() / denom;
    for (Eigen::Index i = std::max<Eigen::Index>(k, 1); i < s.eigenvalues.size(); ++i)
      s.eigenvalues(i) = std::min(s.eigenvalues(i), s.eigenvalues(i - 1));
    s.basis = svd.u;
  }
  FixBasisSigns(&s.basis);
  return s;
}

}  // namespace nrmc
