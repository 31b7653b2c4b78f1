#include "core/incremental_pca.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/QR>

#include "core/camera.h"
#include "core/leading_svd.h"

namespace nrmc {
namespace {

// Number of leading (descending) singular values above tol * sigma_max and > 0.
int NumericalRank(const Eigen::VectorXd& sigma, double tol, double scale) {
  int r = 0;
  const double threshold = tol * scale;
  while (r < sigma.size() && sigma(r) > threshold && sigma(r) > 0) ++r;
  return r;
}

// Thin QR re-orthonormalisation keeping each column's direction (sign of R_ii).
void Reorthonormalise(Eigen::MatrixXd* u) {
  const Eigen::Index k = u->cols();
  if (k == 0) return;
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(*u);
  Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(u->rows(), k);
  const Eigen::MatrixXd& packed = qr.matrixQR();
  for (Eigen::Index j = 0; j < k; ++j)
    if (packed(j, j) < 0) q.col(j) *= -1.0;
  *u = std::move(q);
}

}  // namespace

IncrementalPca::IncrementalPca(int dim, IncrementalPcaOptions options)
    : dim_(dim),
      options_(options),
      mean_(Eigen::VectorXd::Zero(std::max(dim, 0))),
      basis_(Eigen::MatrixXd::Zero(std::max(dim, 0), 0)),
      sigma_(Eigen::VectorXd::Zero(0)) {}

Status IncrementalPca::ValidateOptions() const {
  if (dim_ < 1) return Status::InvalidArgument("incremental PCA: dim = " + std::to_string(dim_) + " must be >= 1");
  if (!(options_.forgetting > 0 && options_.forgetting <= 1))
    return Status::InvalidArgument("incremental PCA: forgetting = " + std::to_string(options_.forgetting) +
                                   " is outside (0, 1]");
  if (options_.max_rank < 0) return Status::InvalidArgument("incremental PCA: max_rank must be >= 0");
  if (!(options_.rank_tolerance >= 0) || !std::isfinite(options_.rank_tolerance))
    return Status::InvalidArgument("incremental PCA: rank_tolerance must be finite and >= 0");
  return Status::Ok();
}

Status IncrementalPca::Update(const Eigen::MatrixXd& batch) {
  NRMC_RETURN_IF_ERROR(ValidateOptions());
  if (batch.rows() != dim_)
    return Status::InvalidArgument("incremental PCA: batch has " + std::to_string(batch.rows()) +
                                   " rows, expected " + std::to_string(dim_));
  if (batch.cols() < 1) return Status::InvalidArgument("incremental PCA: empty batch (no columns)");
  NRMC_RETURN_IF_ERROR(CheckFinite(batch, "incremental PCA batch"));

  const double f = options_.forgetting;
  const double tol = options_.rank_tolerance;
  const double m = static_cast<double>(batch.cols());
  const Eigen::VectorXd mean_b = batch.rowwise().mean();
  const int max_rank = options_.max_rank > 0 ? options_.max_rank : dim_;

  Eigen::MatrixXd new_basis;
  Eigen::VectorXd new_sigma;
  double new_count;
  Eigen::VectorXd new_mean;
  double new_total;

  // X = the first batch centred, or [sqrt(f) U diag(S), B^] with
  // B^ = [B - mu_B 1^T, sqrt(f n m / (f n + m)) (mu_B - mu_A)]: X X^T = W', the
  // new scatter, so its leading left singular pairs are the new state
  // (docs/design.md, "PCA algorithm").
  const Eigen::Index r = count_ == 0 ? 0 : basis_.cols();
  const Eigen::Index extra = count_ == 0 ? 0 : 1;
  Eigen::MatrixXd x(dim_, r + batch.cols() + extra);
  x.middleCols(r, batch.cols()) = batch.colwise() - mean_b;
  if (count_ == 0) {
    new_count = m;
    new_mean = mean_b;
    new_total = x.squaredNorm();
  } else {
    const double fn = f * count_;
    new_count = fn + m;
    new_mean = (fn * mean_ + m * mean_b) / new_count;
    x.col(r + batch.cols()) = std::sqrt(fn * m / (fn + m)) * (mean_b - mean_);
    // trace(W') = f trace(W) + ||B^||_F^2, whatever the truncation below keeps.
    new_total = f * total_scatter_ + x.rightCols(batch.cols() + 1).squaredNorm();
    // The past scatter decays by f like the count and the mean's weight (see
    // the header: memory m / (1 - f)), so S decays by sqrt(f).
    x.leftCols(r) = basis_ * (std::sqrt(f) * sigma_).asDiagonal();
  }
  const LeadingSvd svd = ComputeLeadingSvd(x, max_rank);
  const Eigen::VectorXd& s = svd.sigma;
  const int keep = std::min(NumericalRank(s, tol, s.size() > 0 ? s(0) : 0.0), max_rank);
  new_sigma = s.head(keep);
  new_basis = svd.u.leftCols(keep);

  // Fight drift: re-orthonormalise when the columns have lost orthonormality.
  const Eigen::Index k = new_basis.cols();
  if (k > 0 && (new_basis.transpose() * new_basis - Eigen::MatrixXd::Identity(k, k)).norm() > 1e-10)
    Reorthonormalise(&new_basis);
  FixBasisSigns(&new_basis);

  count_ = new_count;
  mean_ = std::move(new_mean);
  basis_ = std::move(new_basis);
  sigma_ = std::move(new_sigma);
  total_scatter_ = new_total;
  return Status::Ok();
}

IncrementalPcaState IncrementalPca::state() const { return {count_, mean_, basis_, sigma_, total_scatter_}; }

Result<IncrementalPca> IncrementalPca::FromState(int dim, IncrementalPcaOptions options, IncrementalPcaState st) {
  IncrementalPca pca(dim, options);
  NRMC_RETURN_IF_ERROR(pca.ValidateOptions());
  const auto bad = [](const std::string& what) {
    return Status::InvalidArgument("incremental PCA state: " + what);
  };
  if (!(st.count >= 0) || !std::isfinite(st.count)) return bad("count = " + std::to_string(st.count));
  if (st.mean.size() != dim) return bad("mean has " + std::to_string(st.mean.size()) + " entries, expected " +
                                        std::to_string(dim));
  if (st.basis.rows() != dim || st.basis.cols() != st.sigma.size() || st.basis.cols() > dim)
    return bad("basis is " + std::to_string(st.basis.rows()) + " x " + std::to_string(st.basis.cols()) +
               " for dim " + std::to_string(dim) + " and " + std::to_string(st.sigma.size()) + " singular values");
  NRMC_RETURN_IF_ERROR(CheckFinite(st.mean, "incremental PCA state mean"));
  NRMC_RETURN_IF_ERROR(CheckFinite(st.basis, "incremental PCA state basis"));
  NRMC_RETURN_IF_ERROR(CheckFinite(st.sigma, "incremental PCA state sigma"));
  const Eigen::Index r = st.basis.cols();
  if (r > 0 && (st.basis.transpose() * st.basis - Eigen::MatrixXd::Identity(r, r)).norm() > 1e-8)
    return bad("basis is not orthonormal");
  for (Eigen::Index i = 0; i < r; ++i)
    if (st.sigma(i) < 0 || (i > 0 && st.sigma(i) > st.sigma(i - 1))) return bad("sigma is not descending and >= 0");
  if (!(st.total_scatter >= 0) || !std::isfinite(st.total_scatter)) return bad("total_scatter is not finite >= 0");
  pca.count_ = st.count;
  pca.mean_ = std::move(st.mean);
  pca.basis_ = std::move(st.basis);
  pca.sigma_ = std::move(st.sigma);
  pca.total_scatter_ = st.total_scatter;
  return pca;
}

Eigen::VectorXd IncrementalPca::Eigenvalues() const {
  if (count_ <= 1) return Eigen::VectorXd::Zero(0);
  return sigma_.array().square() / (count_ - 1);
}

double IncrementalPca::TotalVariance() const {
  if (count_ <= 1) return 0;
  return std::max(total_scatter_, sigma_.squaredNorm()) / (count_ - 1);
}

Result<Subspace> IncrementalPca::ToSubspace(const PcaOptions& options) const {
  NRMC_RETURN_IF_ERROR(ValidatePcaOptions(options));
  if (count_ <= 1)
    return Status::FailedPrecondition("incremental PCA: at least 2 samples are needed (count = " +
                                      std::to_string(count_) + ")");
  Subspace s;
  s.theta = options.theta;
  s.mean = mean_;
  s.eigenvalues = Eigenvalues();
  const double total = TotalVariance();
  if (!(total > 1e-300)) return Status::FailedPrecondition("incremental PCA: the samples have no variance");
  const int k = SelectPcaRank(s.eigenvalues, total, count_, dim_, options);
  s.basis = basis_.leftCols(k);  // signs already fixed
  return s;
}

Result<Subspace> IncrementalPca::ToSubspace(double theta) const { return ToSubspace(PcaOptions{theta}); }

}  // namespace nrmc
