#include "core/subspace.h"

#include <cmath>
#include <algorithm>
#include <string>
#include <vector>

#include <Eigen/SVD>

#include "core/camera.h"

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

Status ValidatePcaOptions(const PcaOptions& options) {
  if (!(options.theta > 0 && options.theta <= 1))
    return Status::InvalidArgument("PCA: theta = " + std::to_string(options.theta) + " is outside (0, 1]");
  if (options.max_k < 0) return Status::InvalidArgument("PCA: max_k must be >= 0");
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
  const Eigen::MatrixXd centred = data.colwise() - s.mean;
  Eigen::BDCSVD<Eigen::MatrixXd> svd(centred, Eigen::ComputeThinU);
  const Eigen::VectorXd sigma = svd.singularValues();
  s.eigenvalues = sigma.array().square() / static_cast<double>(data.cols() - 1);
  const double total = s.eigenvalues.sum();
  if (!(total > 1e-300)) return Status::FailedPrecondition("PCA: the training set has no variance");

  const int k = SelectPcaRank(s.eigenvalues, total, static_cast<double>(data.cols()), static_cast<int>(data.rows()),
                              options);
  s.basis = svd.matrixU().leftCols(k);
  FixBasisSigns(&s.basis);
  return s;
}

}  // namespace nrmc
