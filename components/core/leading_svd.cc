#include "core/leading_svd.h"

#include "core/random.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <mutex>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SVD>

// OpenBLAS (Debian libopenblas-dev): CBLAS and LAPACK's Fortran interface. The
// prototypes are declared here so that no alternatives-managed header decides
// which cblas.h is seen; gfortran passes character lengths as trailing size_t.
extern "C" {
void cblas_dgemm(int order, int trans_a, int trans_b, int m, int n, int k, double alpha, const double* a, int lda,
                 const double* b, int ldb, double beta, double* c, int ldc);
void cblas_dsyrk(int order, int uplo, int trans, int n, int k, double alpha, const double* a, int lda, double beta,
                 double* c, int ldc);
void openblas_set_num_threads(int num_threads);
void dsyevr_(const char* jobz, const char* range, const char* uplo, const int* n, double* a, const int* lda,
             const double* vl, const double* vu, const int* il, const int* iu, const double* abstol, int* m,
             double* w, double* z, const int* ldz, int* isuppz, double* work, const int* lwork, int* iwork,
             const int* liwork, int* info, size_t jobz_len, size_t range_len, size_t uplo_len);
void dgetrf_(const int* m, const int* n, double* a, const int* lda, int* ipiv, int* info);
void dlaswp_(const int* n, double* a, const int* lda, const int* k1, const int* k2, const int* ipiv, const int* incx);
}

namespace nrmc {
namespace {

constexpr int kColMajor = 102, kLower = 122, kNoTrans = 111, kTrans = 112;

// nrmc's processes share two cores with each other: BLAS stays on the calling thread.
void SingleThreadedBlas() {
  static std::once_flag once;
  std::call_once(once, [] { openblas_set_num_threads(1); });
}

// Eigenvalues (ascending) and, with vectors, the eigenvectors of the top
// `top` eigenvalues of the symmetric g (lower triangle read; destroyed).
// top = 0 with vectors = false: every eigenvalue.
void SymmetricEigen(Eigen::MatrixXd* g, int top, bool vectors, Eigen::VectorXd* values, Eigen::MatrixXd* z) {
  const int n = static_cast<int>(g->rows());
  const char jobz = vectors ? 'V' : 'N';
  const char range = top > 0 ? 'I' : 'A';
  const int il = std::max(n - top + 1, 1), iu = n, lda = std::max(n, 1);
  const double vl = 0, vu = 0, abstol = 0;  // abstol 0: LAPACK's default (eps * ||T||)
  int m = 0, info = 0;
  values->resize(n);
  const int cols = vectors ? std::max(top, 1) : 1;
  z->resize(n, cols);
  const int ldz = std::max(n, 1);
  std::vector<int> isuppz(2 * static_cast<size_t>(std::max(n, 1)));
  double work_query = 0;
  int iwork_query = 0, lwork = -1, liwork = -1;
  dsyevr_(&jobz, &range, "L", &n, g->data(), &lda, &vl, &vu, &il, &iu, &abstol, &m, values->data(), z->data(), &ldz,
          isuppz.data(), &work_query, &lwork, &iwork_query, &liwork, &info, 1, 1, 1);
  lwork = static_cast<int>(work_query);
  liwork = iwork_query;
  std::vector<double> work(static_cast<size_t>(std::max(lwork, 1)));
  std::vector<int> iwork(static_cast<size_t>(std::max(liwork, 1)));
  dsyevr_(&jobz, &range, "L", &n, g->data(), &lda, &vl, &vu, &il, &iu, &abstol, &m, values->data(), z->data(), &ldz,
          isuppz.data(), work.data(), &lwork, iwork.data(), &liwork, &info, 1, 1, 1);
  if (info != 0) m = 0;  // no convergence (not seen for finite input): nothing is returned
  values->conservativeResize(m);
  if (vectors) z->conservativeResize(n, m);
}

// op(a) op(b) with op = transpose when asked (BLAS dgemm).
Eigen::MatrixXd Multiply(const Eigen::MatrixXd& a, bool trans_a, const Eigen::MatrixXd& b, bool trans_b) {
  const int m = static_cast<int>(trans_a ? a.cols() : a.rows());
  const int k = static_cast<int>(trans_a ? a.rows() : a.cols());
  const int n = static_cast<int>(trans_b ? b.rows() : b.cols());
  Eigen::MatrixXd c(m, n);
  if (m == 0 || n == 0) return c;
  if (k == 0) return Eigen::MatrixXd::Zero(m, n);
  cblas_dgemm(kColMajor, trans_a ? kTrans : kNoTrans, trans_b ? kTrans : kNoTrans, m, n, k, 1.0, a.data(),
              static_cast<int>(std::max<Eigen::Index>(a.rows(), 1)), b.data(),
              static_cast<int>(std::max<Eigen::Index>(b.rows(), 1)), 0.0, c.data(), m);
  return c;
}

Eigen::MatrixXd Orthonormalise(const Eigen::MatrixXd& a) {
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(a);
  return qr.householderQ() * Eigen::MatrixXd::Identity(a.rows(), a.cols());
}

// A basis of range(a) for the power iterations: P L of a = P L U (LAPACK
// dgetrf, partial pivoting), as scikit-learn's randomized_range_finder does.
// Not orthonormal, but pivoting keeps it well conditioned enough to carry the
// subspace to the next product, at a fraction of a Householder QR's cost
// (the explicit Q of a 10 000 x 20 block was the D = 2000 truncated fit's
// largest overhead against scikit-learn; BENCHMARKS.md). a is m x n, m >= n.
Eigen::MatrixXd LuBasis(Eigen::MatrixXd a) {
  const int m = static_cast<int>(a.rows()), n = static_cast<int>(a.cols());
  if (m == 0 || n == 0) return a;
  std::vector<int> ipiv(static_cast<size_t>(n));
  int info = 0;
  dgetrf_(&m, &n, a.data(), &m, ipiv.data(), &info);  // info > 0: U singular; L is still complete
  a.triangularView<Eigen::StrictlyUpper>().setZero();
  a.diagonal().setOnes();
  // Rows of L back to a's order: the interchanges in reverse.
  const int k1 = 1, k2 = n, back = -1;
  dlaswp_(&n, a.data(), &m, &k1, &k2, ipiv.data(), &back);
  return a;
}

// Power iterations stop when the leading vectors moved less than this between
// two iterates (the sine of the largest principal angle); the error of the last
// iterate is then this times the convergence ratio per iteration.
constexpr double kSubspaceSettled = 1e-12;

// The Rayleigh-Ritz pairs of an iterate without another pass over X: B = W R
// (QR) gives X W = Q R^{-1} = Y (Q = X B); Y = U_Y S V_Y^T, and
// X ~ X W W^T = U_Y S (W V_Y)^T: the leading k left vectors and values of X.
LeadingSvd RitzPairs(const Eigen::MatrixXd& b, const Eigen::MatrixXd& q, int l, int k) {
  Eigen::HouseholderQR<Eigen::MatrixXd> right(b);
  const Eigen::MatrixXd r = right.matrixQR().topRows(l).triangularView<Eigen::Upper>();
  const Eigen::MatrixXd y = r.triangularView<Eigen::Upper>().solve<Eigen::OnTheRight>(q);
  Eigen::HouseholderQR<Eigen::MatrixXd> left(y);
  const Eigen::MatrixXd ry = left.matrixQR().topRows(l).triangularView<Eigen::Upper>();
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(ry, Eigen::ComputeFullU);
  Eigen::MatrixXd uy = Eigen::MatrixXd::Zero(q.rows(), l);
  uy.topRows(l) = svd.matrixU();
  LeadingSvd out;
  out.u = (left.householderQ() * uy).leftCols(k);
  out.sigma = svd.singularValues().head(k);
  return out;
}

// The leading left vectors of the iterate Q = X B (all l, values descending) by
// Cholesky QR instead of Householder: R^T R = B^T B (dsyrk), Y = Q R^{-1}, and the
// eigenpairs of Y^T Y. A few BLAS-3 products of l columns, a fraction of
// RitzPairs' QR of the n x l B; accurate to about cond(B)^2 eps, enough to see
// the vectors settle (a noisier estimate only delays the stop). Empty u when
// B^T B is not positive definite.
struct Estimate {
  Eigen::MatrixXd u;       // D x l
  Eigen::VectorXd values;  // l squared singular values, descending
};
Estimate SettlingEstimate(const Eigen::MatrixXd& b, const Eigen::MatrixXd& q) {
  Estimate out;
  const Eigen::LLT<Eigen::MatrixXd> chol(GramMatrix(b, true));
  if (chol.info() != Eigen::Success) return out;
  const Eigen::MatrixXd y = chol.matrixU().solve<Eigen::OnTheRight>(q);
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> e(GramMatrix(y, true));
  if (e.info() != Eigen::Success || !(e.eigenvalues().minCoeff() > 0)) return out;
  out.values = e.eigenvalues().reverse();
  out.u = y * e.eigenvectors().rowwise().reverse() * out.values.cwiseSqrt().cwiseInverse().asDiagonal();
  return out;
}

// sin of the largest principal angle between the spans of two orthonormal bases
// of equal width: the 2-norm of b's part outside span(a).
double LargestSine(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  const Eigen::MatrixXd outside = b - a * (a.transpose() * b);
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> e(outside.transpose() * outside, Eigen::EigenvaluesOnly);
  return std::sqrt(std::max(e.eigenvalues().maxCoeff(), 0.0));
}

// Whether the leading k pairs have settled between two estimates. The leading
// values fall into groups (consecutive values within 5 % of each other); each
// group that ends inside the leading k must have moved less than
// kSubspaceSettled in angle. A group that runs past k (values near-equal across
// the cut) has no vectors to settle on (any basis of it is as leading as
// another) and is not waited for: its values creep up by a percent or two per
// iteration (the power method inside a cluster) and are as they are then; after
// scikit-learn's 7 they would not be settled either (measured on its benchmark's
// 1e-6 cluster: 0.00942, 0.00961, 0.00974, 0.00982 of the limit 0.01 after
// iterations 1-4). None but the noise is in such a group in a PCA's leading k.
bool Settled(const Estimate& prev, const Estimate& now, int k) {
  if (prev.u.size() == 0 || now.u.size() == 0) return false;
  const Eigen::Index l = now.values.size();
  for (Eigen::Index start = 0; start < k;) {
    Eigen::Index end = start + 1;
    while (end < l && now.values(end) > 0.95 * now.values(end - 1)) ++end;
    if (end > k) break;  // the group runs past the cut
    if (LargestSine(prev.u.middleCols(start, end - start), now.u.middleCols(start, end - start)) >= kSubspaceSettled)
      return false;
    start = end;
  }
  return true;
}


}  // namespace

Eigen::MatrixXd GramMatrix(const Eigen::MatrixXd& x, bool transpose) {
  SingleThreadedBlas();
  const int n = static_cast<int>(transpose ? x.cols() : x.rows());
  const int k = static_cast<int>(transpose ? x.rows() : x.cols());
  Eigen::MatrixXd g(n, n);
  if (n == 0) return g;
  if (k == 0) return Eigen::MatrixXd::Zero(n, n);
  cblas_dsyrk(kColMajor, kLower, transpose ? kTrans : kNoTrans, n, k, 1.0, x.data(),
              static_cast<int>(std::max<Eigen::Index>(x.rows(), 1)), 0.0, g.data(), n);
  g.triangularView<Eigen::StrictlyUpper>() = g.transpose();
  return g;
}

LeadingSvd ComputeLeadingSvd(const Eigen::MatrixXd& x, int max_k,
                             const std::function<int(const Eigen::VectorXd&)>& choose_k) {
  const Eigen::Index d = x.rows(), n = x.cols();
  const int full = static_cast<int>(std::min(d, n));
  LeadingSvd out;
  out.u.resize(d, 0);
  out.sigma.resize(0);
  if (full == 0) return out;
  const bool right = n <= d;  // the smaller Gram matrix
  Eigen::MatrixXd g = GramMatrix(x, right);
  int k = std::clamp(max_k, 0, full);
  if (choose_k) {
    Eigen::MatrixXd copy = g;
    Eigen::VectorXd ascending;
    Eigen::MatrixXd unused;
    SymmetricEigen(&copy, 0, false, &ascending, &unused);
    out.gram_eigenvalues = ascending.reverse().cwiseMax(0.0);
    k = std::clamp(choose_k(out.gram_eigenvalues), 0, full);
  }
  if (k == 0) return out;
  Eigen::VectorXd top_values;
  Eigen::MatrixXd top;  // ascending: the largest eigenvalue's vector last
  SymmetricEigen(&g, k, true, &top_values, &top);
  k = static_cast<int>(top.cols());
  if (k == 0) return out;
  Eigen::MatrixXd p = top.rowwise().reverse();  // descending
  if (!right) {
    // E_k are left vectors: the right ones are orth(X^T E_k).
    Eigen::HouseholderQR<Eigen::MatrixXd> qr(x.transpose() * p);
    p = qr.householderQ() * Eigen::MatrixXd::Identity(n, k);
  }
  // Rayleigh-Ritz polish: the SVD of Y = X P.
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(x * p);
  const Eigen::MatrixXd r = qr.matrixQR().topRows(k).triangularView<Eigen::Upper>();
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(r, Eigen::ComputeFullU);
  Eigen::MatrixXd ur = Eigen::MatrixXd::Zero(d, k);
  ur.topRows(k) = svd.matrixU();
  out.u = qr.householderQ() * ur;
  out.sigma = svd.singularValues();
  return out;
}

LeadingSvd RandomizedLeadingSvd(const Eigen::MatrixXd& x, const Eigen::VectorXd& mean, int k, int oversampling,
                                int power_iterations, uint64_t seed) {
  SingleThreadedBlas();
  const Eigen::Index d = x.rows(), n = x.cols();
  const int full = static_cast<int>(std::min(d, n));
  LeadingSvd out;
  k = std::clamp(k, 0, full);
  out.u.resize(d, 0);
  out.sigma.resize(0);
  if (k == 0) return out;
  const int l = std::min(k + std::max(oversampling, 0), full);
  Eigen::MatrixXd omega(n, l);
  for (Eigen::Index i = 0; i < omega.size(); ++i) omega.data()[i] = GaussianAt(seed, static_cast<uint64_t>(i));
  // (X - mu 1^T) A and (X - mu 1^T)^T B without the centred copy of X.
  const bool centre = mean.size() == d;
  const auto times = [&](const Eigen::MatrixXd& a) {
    // As (A^T X^T)^T: the wide product again, 15-20 % faster than X A (NN, m = D, n = l)
    // on OpenBLAS 0.3.21 at D = 2000, M = 10 000, l = 20, with the same digits.
    Eigen::MatrixXd y = Multiply(a, true, x, true).transpose();
    if (centre) y -= mean * a.colwise().sum();
    return y;
  };
  const auto transposed_times = [&](const Eigen::MatrixXd& b) {
    // As (B^T X)^T: OpenBLAS runs the wide product 5-10 % faster than X^T B.
    Eigen::MatrixXd z = Multiply(b, true, x, false).transpose();
    if (centre) z.rowwise() -= mean.transpose() * b;
    return z;
  };
  Eigen::MatrixXd q = times(omega);  // D x l
  if (power_iterations <= 0) {
    // Rayleigh-Ritz: X^T Q = P R, R = U_R S V_R^T, so Q^T X = V_R S (P U_R)^T and
    // X ~ Q Q^T X = (Q V_R) S (P U_R)^T.
    q = Orthonormalise(q);
    Eigen::HouseholderQR<Eigen::MatrixXd> qr(transposed_times(q));
    const Eigen::MatrixXd r = qr.matrixQR().topRows(l).triangularView<Eigen::Upper>();
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(r, Eigen::ComputeFullV);
    out.u = q * svd.matrixV().leftCols(k);
    out.sigma = svd.singularValues().head(k);
    return out;
  }
  // Power iterations normalised by LU (as scikit-learn's range finder):
  // B_i = LU(X^T LU(Q_{i-1})) spans (X^T X)^i Omega, Q_i = X B_i. After each,
  // a cheap estimate of the leading vectors (SettlingEstimate, no pass over X); the
  // iterations stop once the leading k pairs have settled (Settled: every group of
  // separated leading vectors within 1e-12 in angle), at most power_iterations
  // (scikit-learn's fixed count, which it always spends). On the scikit-learn
  // benchmark's data (5 components carry the variance, then a cluster of
  // near-equal 1e-6 values across the cut at 10) the 5 have settled after 4; a
  // slowly decaying spectrum (no gap) runs to the cap.
  // (Both products of an iteration in one pass over X, a block of columns at a
  // time, with one LU per iteration: the angle went from 1.3e-15 to 5.9e-14 for
  // no measurable gain in this VM; not kept.) The pairs returned are the
  // Householder Rayleigh-Ritz ones of the last iterate (RitzPairs), once.
  Estimate previous;
  Eigen::MatrixXd b;
  for (int it = 0; it < power_iterations; ++it) {
    b = LuBasis(transposed_times(LuBasis(std::move(q))));
    q = times(b);
    out.power_iterations = it + 1;
    if (it + 1 == power_iterations) break;
    Estimate estimate = SettlingEstimate(b, q);
    if (Settled(previous, estimate, k)) break;
    previous = std::move(estimate);
  }
  const int iterations = out.power_iterations;
  out = RitzPairs(b, q, l, k);
  out.power_iterations = iterations;
  return out;
}

}  // namespace nrmc
