// nrmc's side of the PCA comparison with scikit-learn (deploy/bench-pca.sh runs
// both sides and prints the table; tests/bench/pca_sklearn.py is the other side).
//
//   nrmc-bench-pca-sklearn write DIR        writes the data sets and their exact answers
//   nrmc-bench-pca-sklearn run DIR REPS     times nrmc on them, one line per case
//
// Data (seeded, exact answer known by construction): for D in {8, 200, 2000},
// M = 10 000 samples x_j = mu + Q S v_j, with Q (D x r, r = min(D, 60))
// orthonormal (Householder QR of a seeded Gaussian matrix), V = [v_1 .. v_M]^T
// (M x r) with orthonormal columns orthogonal to the ones vector (QR of
// [1, G]), so the sample mean is mu and the scatter is Q S^2 Q^T exactly (to
// rounding). S_i^2 = lambda_i (M - 1): the sample covariance's eigenvalues are
// lambda = 1, 0.25, 0.04, 0.01, 0.0025 (the five components that carry variance,
// the ratios of pca_update_bench's modes) and a noise tail of r - 5 eigenvalues
// from 1e-6 down to 0.5e-6; its eigenvectors are Q's columns. mu is seeded
// Gaussian. The files are .npy (float64, C order): x_<D>.npy (M x D, one sample
// per row: the column-major D x M matrix nrmc reads), exact_<D>.npy (6 x D:
// row 0 holds lambda_1..5 in its first five entries, rows 1..5 the exact
// components).
//
// Accuracy of a result against the exact answer (both sides compute it the
// same way): the largest principal angle between the estimated and exact
// top-5 subspaces, asin ||(I - E E^T) U_5||_2, and the largest relative error
// of the top-5 eigenvalues.
//
// Cases (each timed REPS times; the median is taken by the table script):
//   incremental b = 10, 100: IncrementalPca (max_rank = min(D, 10), the
//     n_components sklearn's partial_fit gets) fed all M samples in batches
//     of b; time per sample = total / M.
//   fit full: FitPca (every eigenvalue, exact thin decomposition);
//   fit truncated: FitPca with max_rank = min(D, 10) (docs/design.md,
//     "Subspace and manifold": only the leading components are computed).
#include <malloc.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/QR>
#include <Eigen/SVD>

#include "core/incremental_pca.h"
#include "core/random.h"
#include "core/subspace.h"

namespace nrmc {
namespace {

constexpr int kSamples = 10000;
constexpr int kCarry = 5;  // components that carry variance
constexpr double kLambda[kCarry] = {1, 0.25, 0.04, 0.01, 0.0025};
constexpr int kMaxModes = 60;
constexpr int kKeep = 10;  // n_components / max_rank
const int kDims[] = {8, 200, 2000};

// --- .npy (version 1.0, '<f8', C order, 2-D) -----------------------------------------
bool WriteNpy(const std::string& path, const double* data, long rows, long cols) {
  std::string header = "{'descr': '<f8', 'fortran_order': False, 'shape': (" + std::to_string(rows) + ", " +
                       std::to_string(cols) + "), }";
  const size_t total = 10 + header.size() + 1;
  header.append((64 - total % 64) % 64, ' ');
  header += '\n';
  std::ofstream out(path, std::ios::binary);
  const char magic[] = "\x93NUMPY\x01\x00";
  out.write(magic, 8);
  const uint16_t len = static_cast<uint16_t>(header.size());
  out.write(reinterpret_cast<const char*>(&len), 2);
  out.write(header.data(), static_cast<std::streamsize>(header.size()));
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(sizeof(double) * rows * cols));
  return static_cast<bool>(out);
}

// Reads a file WriteNpy wrote: returns the C-order rows x cols data as a
// column-major cols x rows matrix (one row of the file per column).
Result<Eigen::MatrixXd> ReadNpyTransposed(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char magic[8];
  uint16_t len = 0;
  if (!in.read(magic, 8) || std::memcmp(magic, "\x93NUMPY\x01\x00", 8) != 0 ||
      !in.read(reinterpret_cast<char*>(&len), 2))
    return Status::InvalidArgument(path + ": not a version 1.0 .npy file");
  std::string header(len, '\0');
  in.read(header.data(), len);
  long rows = 0, cols = 0;
  const size_t at = header.find("'shape': (");
  if (header.find("'<f8'") == std::string::npos || header.find("False") == std::string::npos ||
      at == std::string::npos || std::sscanf(header.c_str() + at, "'shape': (%ld, %ld)", &rows, &cols) != 2)
    return Status::InvalidArgument(path + ": expected a 2-D '<f8' C-order array, header " + header);
  Eigen::MatrixXd m(cols, rows);
  if (!in.read(reinterpret_cast<char*>(m.data()), static_cast<std::streamsize>(sizeof(double) * m.size())))
    return Status::InvalidArgument(path + ": truncated");
  return m;
}

std::string DataPath(const std::string& dir, int d) { return dir + "/x_" + std::to_string(d) + ".npy"; }
std::string ExactPath(const std::string& dir, int d) { return dir + "/exact_" + std::to_string(d) + ".npy"; }

Eigen::MatrixXd OrthonormalColumns(const Eigen::MatrixXd& g) {
  return Eigen::HouseholderQR<Eigen::MatrixXd>(g).householderQ() * Eigen::MatrixXd::Identity(g.rows(), g.cols());
}

Status Write(const std::string& dir) {
  for (const int d : kDims) {
    const int r = std::min(d, kMaxModes);
    Eigen::VectorXd lambda(r);
    for (int i = 0; i < r; ++i)
      lambda(i) = i < kCarry ? kLambda[i] : 1e-6 * (1 - 0.5 * (i - kCarry) / std::max(r - kCarry - 1, 1));
    Eigen::MatrixXd g(d, r);
    for (Eigen::Index i = 0; i < g.size(); ++i) g.data()[i] = GaussianAt(1000 + d, i);
    const Eigen::MatrixXd q = OrthonormalColumns(g);
    Eigen::MatrixXd h(kSamples, r + 1);
    h.col(0).setOnes();
    for (Eigen::Index i = kSamples; i < h.size(); ++i) h.data()[i] = GaussianAt(2000 + d, i);
    const Eigen::MatrixXd v = OrthonormalColumns(h).rightCols(r);  // orthogonal to 1: zero mean
    Eigen::VectorXd mu(d);
    for (int i = 0; i < d; ++i) mu(i) = GaussianAt(3000 + d, i);
    const Eigen::VectorXd s = (lambda * (kSamples - 1.0)).cwiseSqrt();
    Eigen::MatrixXd x = (q * s.asDiagonal()) * v.transpose();  // D x M
    x.colwise() += mu;
    Eigen::MatrixXd exact = Eigen::MatrixXd::Zero(d, kCarry + 1);  // written transposed: 6 x D
    exact.col(0).head(kCarry) = lambda.head(kCarry);
    exact.rightCols(kCarry) = q.leftCols(kCarry);
    if (!WriteNpy(DataPath(dir, d), x.data(), kSamples, d) ||
        !WriteNpy(ExactPath(dir, d), exact.data(), kCarry + 1, d))
      return Status::Internal("cannot write to " + dir);
    std::fprintf(stderr, "wrote D = %d (r = %d)\n", d, r);
  }
  return Status::Ok();
}

struct Accuracy {
  double angle = NAN, eig_rel = NAN;
};

Accuracy Measure(const Eigen::MatrixXd& exact, const Eigen::MatrixXd& basis, const Eigen::VectorXd& eigenvalues) {
  Accuracy a;
  if (basis.cols() < kCarry || eigenvalues.size() < kCarry) return a;
  const Eigen::MatrixXd e = exact.rightCols(kCarry);
  const Eigen::MatrixXd u = basis.leftCols(kCarry);
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(u - e * (e.transpose() * u));
  a.angle = std::asin(std::clamp(svd.singularValues()(0), 0.0, 1.0));
  a.eig_rel = 0;
  for (int i = 0; i < kCarry; ++i)
    a.eig_rel = std::max(a.eig_rel, std::abs(eigenvalues(i) - exact(i, 0)) / exact(i, 0));
  return a;
}

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// One output line: side, D, case, batch, seconds per unit (sample or fit), accuracy.
void Print(int d, const char* what, int batch, double seconds, const Accuracy& a) {
  std::printf("nrmc\t%d\t%s\t%d\t%.9g\t%.3e\t%.3e\n", d, what, batch, seconds, a.angle, a.eig_rel);
  std::fflush(stdout);
}

Status Run(const std::string& dir, int reps) {
  for (const int d : kDims) {
    NRMC_ASSIGN_OR_RETURN(const Eigen::MatrixXd x, ReadNpyTransposed(DataPath(dir, d)));
    NRMC_ASSIGN_OR_RETURN(const Eigen::MatrixXd exact, ReadNpyTransposed(ExactPath(dir, d)));
    if (x.rows() != d || x.cols() != kSamples || exact.rows() != d)
      return Status::InvalidArgument("data of D = " + std::to_string(d) + " has the wrong shape");
    const int keep = std::min(d, kKeep);
    for (int rep = 0; rep < reps; ++rep) {
      for (const int batch : {10, 100}) {
        IncrementalPcaOptions options;
        options.max_rank = keep;
        IncrementalPca pca(d, options);
        const double t0 = Now();
        for (int j = 0; j < kSamples; j += batch) NRMC_RETURN_IF_ERROR(pca.Update(x.middleCols(j, batch)));
        const double t1 = Now();
        Print(d, "incremental", batch, (t1 - t0) / kSamples, Measure(exact, pca.basis(), pca.Eigenvalues()));
      }
      for (const bool truncated : {false, true}) {
        PcaOptions options;
        options.theta = 1.0;
        options.max_k = kCarry;
        if (truncated) options.max_rank = keep;
        const double t0 = Now();
        NRMC_ASSIGN_OR_RETURN(const Subspace s, FitPca(x, options));
        const double t1 = Now();
        Print(d, truncated ? "fit-truncated" : "fit-full", 0, t1 - t0, Measure(exact, s.basis, s.eigenvalues));
      }
    }
  }
  return Status::Ok();
}

}  // namespace
}  // namespace nrmc

int main(int argc, char** argv) {
  // As in pca_update_bench: keep freed heap memory in the process (page faults
  // of re-growing it dominate small fits in this VM); numpy's allocations are
  // cached by Python's allocator and the OS alike.
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  const std::string mode = argc > 1 ? argv[1] : "";
  nrmc::Status st = nrmc::Status::InvalidArgument("usage: nrmc-bench-pca-sklearn write DIR | run DIR REPS");
  if (mode == "write" && argc == 3) st = nrmc::Write(argv[2]);
  if (mode == "run" && argc == 4) st = nrmc::Run(argv[2], std::max(1, std::atoi(argv[3])));
  if (!st.ok()) {
    std::fprintf(stderr, "%s\n", st.ToString().c_str());
    return 1;
  }
  return 0;
}
