// Incremental PCA (sequential KL, Ross et al. 2008, scatter forgetting by f):
// equivalence with batch PCA for f = 1 over random batch splits (D = 12 and
// D = 200) and single-column updates; with f < 1, equality with the
// eigen-decomposition of the exponentially weighted scatter, the memory
// m / (1 - f), the old distribution's weight f^j after a switch; the total
// variance under max_rank truncation; FitPca's rank rule in ToSubspace;
// FromState; errors.
#include "core/incremental_pca.h"

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <random>
#include <vector>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <gtest/gtest.h>

#include "core/appearance_model.h"
#include "core/camera.h"
#include "core/motion.h"
#include "core/random.h"
#include "core/subspace.h"

namespace nrmc {
namespace {

// Columns mean + A z + noise, A = Q diag(10, 5, 2, 1, 0.5) with Q (d x 5)
// orthonormal, z standard normal, noise white with standard deviation `noise`.
Eigen::MatrixXd MakeData(int d, int m, uint64_t seed, double noise = 0.05) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::MatrixXd g(d, 5);
  for (int j = 0; j < 5; ++j)
    for (int i = 0; i < d; ++i) g(i, j) = normal(rng);
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(g);
  const Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(d, 5);
  Eigen::VectorXd norms(5);
  norms << 10, 5, 2, 1, 0.5;
  const Eigen::MatrixXd a = q * norms.asDiagonal();
  Eigen::VectorXd mean(d);
  for (int i = 0; i < d; ++i) mean(i) = 3 * normal(rng);
  Eigen::MatrixXd data(d, m);
  for (int j = 0; j < m; ++j) {
    Eigen::VectorXd z(5), e(d);
    for (int i = 0; i < 5; ++i) z(i) = normal(rng);
    for (int i = 0; i < d; ++i) e(i) = noise * normal(rng);
    data.col(j) = mean + a * z + e;
  }
  return data;
}

// Reference-view appearances (2N x m, normalised) of the default oscillatory
// motion sampled at 100 Hz, plus white noise of `noise` (normalised units).
Eigen::MatrixXd MakeAppearances(int n, int m, double noise, uint64_t seed) {
  ObjectConfig object;
  object.num_points = n;
  auto motion = MakeMotion(MotionConfig{}, object);
  EXPECT_TRUE(motion.ok()) << motion.status().ToString();
  Eigen::MatrixXd a(2 * n, m);
  for (int j = 0; j < m; ++j) {
    auto xy = ProjectNormalized(ToCamera(Pose::Identity(), (*motion)->Points(0.01 * j)));
    EXPECT_TRUE(xy.ok());
    a.col(j) = Flatten(*xy);
  }
  for (Eigen::Index i = 0; i < a.size(); ++i) a.data()[i] += noise * GaussianAt(seed, i);
  return a;
}

// Largest principal angle between span(a) and span(b) (same column count),
// acos of the smallest singular value of a^T b, clamped to [0, 1].
double MaxPrincipalAngle(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(a.transpose() * b);
  const double s_min = std::clamp(svd.singularValues().minCoeff(), 0.0, 1.0);
  return std::acos(s_min);
}

// The same angle from its sine, ||(I - b b^T) a||_2 (accurate for small angles,
// where acos of a singular value near 1 rounds to ~1e-8).
double MaxPrincipalAngleSine(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(a - b * (b.transpose() * a));
  return std::asin(std::clamp(svd.singularValues()(0), 0.0, 1.0));
}

double MaxRelativeError(const Eigen::VectorXd& value, const Eigen::VectorXd& reference) {
  double worst = 0;
  for (Eigen::Index i = 0; i < reference.size(); ++i)
    worst = std::max(worst, std::abs(value(i) - reference(i)) / reference(i));
  return worst;
}

struct Comparison {
  double max_eig_rel = 0;
  double mean_err = 0;
  double angle = 0;
  double angle_sine = 0;
  double basis_err = 0;

  void Worst(const Comparison& c) {
    max_eig_rel = std::max(max_eig_rel, c.max_eig_rel);
    mean_err = std::max(mean_err, c.mean_err);
    angle = std::max(angle, c.angle);
    angle_sine = std::max(angle_sine, c.angle_sine);
    basis_err = std::max(basis_err, c.basis_err);
  }
};

std::ostream& operator<<(std::ostream& os, const Comparison& c) {
  return os << "max eigenvalue rel err " << c.max_eig_rel << ", max mean err " << c.mean_err
            << ", max principal angle " << c.angle << " rad (acos), " << c.angle_sine
            << " rad (asin), max basis entry err " << c.basis_err;
}

// Compares all eigenvalues (FitPca's count must equal the incremental rank)
// and the top-k subspace.
Comparison Compare(const IncrementalPca& inc, const Subspace& batch, int k) {
  Comparison c;
  const Eigen::VectorXd ev = inc.Eigenvalues();
  EXPECT_EQ(ev.size(), batch.eigenvalues.size());
  if (ev.size() != batch.eigenvalues.size()) {
    c.max_eig_rel = std::numeric_limits<double>::infinity();
    return c;
  }
  c.max_eig_rel = MaxRelativeError(ev, batch.eigenvalues);
  c.mean_err = (inc.mean() - batch.mean).cwiseAbs().maxCoeff();
  c.angle = MaxPrincipalAngle(inc.basis().leftCols(k), batch.basis.leftCols(k));
  c.angle_sine = MaxPrincipalAngleSine(inc.basis().leftCols(k), batch.basis.leftCols(k));
  c.basis_err = (inc.basis().leftCols(k) - batch.basis.leftCols(k)).cwiseAbs().maxCoeff();
  return c;
}

double OrthonormalityError(const Eigen::MatrixXd& u) {
  return (u.transpose() * u - Eigen::MatrixXd::Identity(u.cols(), u.cols())).norm();
}

// Feeds `data` in consecutive batches of random sizes in [lo, hi].
void FeedRandomSplit(const Eigen::MatrixXd& data, int lo, int hi, std::mt19937_64* rng, IncrementalPca* inc) {
  std::uniform_int_distribution<int> size(lo, hi);
  for (Eigen::Index start = 0; start < data.cols();) {
    const int m = std::min<int>(size(*rng), static_cast<int>(data.cols() - start));
    ASSERT_TRUE(inc->Update(data.middleCols(start, m)).ok());
    start += m;
  }
}

constexpr int kD = 12;
constexpr int kM = 600;
constexpr int kTop = 5;

// The acceptance test, f = 1: over >= 50 random batch splits (sizes
// 1..50, single columns included) the incremental result is batch PCA:
// largest principal angle of the top-5 subspace < 1e-6 rad, every eigenvalue
// within 1e-9 relative.
void ExpectSplitsMatchBatchPca(int d, int m, int splits, uint64_t seed) {
  const Eigen::MatrixXd data = MakeData(d, m, seed);
  auto batch = FitPca(data, {1.0, 0});
  ASSERT_TRUE(batch.ok()) << batch.status().ToString();
  ASSERT_EQ(batch->k(), d);
  std::mt19937_64 rng(seed + 1);
  Comparison worst;
  for (int split = 0; split < splits; ++split) {
    IncrementalPca inc(d);
    FeedRandomSplit(data, 1, 50, &rng, &inc);
    EXPECT_EQ(inc.count(), m);
    EXPECT_LT(OrthonormalityError(inc.basis()), 1e-10);
    const Comparison c = Compare(inc, *batch, kTop);
    EXPECT_LT(c.max_eig_rel, 1e-9) << "split " << split;
    EXPECT_LT(c.mean_err, 1e-12) << "split " << split;
    EXPECT_LT(c.angle, 1e-6) << "split " << split;
    EXPECT_LT(c.angle_sine, 1e-6) << "split " << split;
    EXPECT_LT(c.basis_err, 1e-6) << "split " << split;
    worst.Worst(c);
  }
  std::cout << "[random splits x" << splits << ", D = " << d << ", M = " << m << "] " << worst << "\n";
}

TEST(IncrementalPcaTest, RandomBatchSplitsMatchBatchPca) { ExpectSplitsMatchBatchPca(kD, kM, 60, 20240601); }

TEST(IncrementalPcaTest, RandomBatchSplitsMatchBatchPcaAtD200) { ExpectSplitsMatchBatchPca(200, 300, 50, 777); }

// With exactly low-rank data (rank 5 plus the mean) max_rank = 16 discards
// only numerical zeros, so the truncated update is exact too (D = 400).
TEST(IncrementalPcaTest, TruncatedUpdatesAreExactOnLowRankData) {
  const int d = 400, m = 500;
  const Eigen::MatrixXd data = MakeData(d, m, 4711, 0.0);
  auto batch = FitPca(data, {1.0, 0});
  ASSERT_TRUE(batch.ok());
  IncrementalPcaOptions options;
  options.max_rank = 16;
  std::mt19937_64 rng(8);
  Comparison worst;
  for (int split = 0; split < 50; ++split) {
    IncrementalPca inc(d, options);
    FeedRandomSplit(data, 1, 50, &rng, &inc);
    ASSERT_EQ(inc.rank(), kTop);  // the rank tolerance drops the numerical zeros
    Comparison c;
    c.max_eig_rel = MaxRelativeError(inc.Eigenvalues(), batch->eigenvalues.head(kTop));
    c.mean_err = (inc.mean() - batch->mean).cwiseAbs().maxCoeff();
    c.angle = MaxPrincipalAngle(inc.basis(), batch->basis.leftCols(kTop));
    c.angle_sine = MaxPrincipalAngleSine(inc.basis(), batch->basis.leftCols(kTop));
    c.basis_err = (inc.basis() - batch->basis.leftCols(kTop)).cwiseAbs().maxCoeff();
    EXPECT_LT(c.max_eig_rel, 1e-9) << "split " << split;
    EXPECT_LT(c.mean_err, 1e-12) << "split " << split;
    EXPECT_LT(c.angle_sine, 1e-6) << "split " << split;
    EXPECT_LT(c.basis_err, 1e-6) << "split " << split;
    EXPECT_NEAR(inc.TotalVariance(), batch->eigenvalues.sum(), 1e-12 * batch->eigenvalues.sum());
    worst.Worst(c);
  }
  std::cout << "[rank-5 data, max_rank 16, x50, D = 400] " << worst << "\n";
}

TEST(IncrementalPcaTest, SingleColumnUpdatesMatchBatchPca) {
  const Eigen::MatrixXd data = MakeData(kD, kM, 99);
  auto batch = FitPca(data, {1.0, 0});
  ASSERT_TRUE(batch.ok());
  IncrementalPca inc(kD);
  for (int j = 0; j < kM; ++j) {
    ASSERT_TRUE(inc.Update(data.col(j)).ok());
    if (j == 0) {
      EXPECT_EQ(inc.basis().cols(), 0);  // one sample: no variance yet
      EXPECT_EQ(inc.Eigenvalues().size(), 0);
      EXPECT_EQ(inc.total_scatter(), 0);
    }
  }
  EXPECT_EQ(inc.count(), kM);
  const Comparison c = Compare(inc, *batch, kTop);
  EXPECT_LT(c.max_eig_rel, 1e-9);
  EXPECT_LT(c.mean_err, 1e-12);
  EXPECT_LT(c.angle, 1e-6);
  EXPECT_LT(c.angle_sine, 1e-6);
  EXPECT_LT(c.basis_err, 1e-6);
  std::cout << "[single columns] " << c << "\n";
}

// With f < 1 the state is exactly the eigen-decomposition of the weighted
// scatter sum_j w_j (a_j - mu_w)(a_j - mu_w)^T, w_j = f^(updates after a_j's),
// mu_w = sum_j w_j a_j / n, n = sum_j w_j, built here directly.
TEST(IncrementalPcaTest, ForgettingEqualsTheExponentiallyWeightedScatter) {
  const int batches = 40;
  std::mt19937_64 rng(2718);
  std::uniform_int_distribution<int> size(15, 60);  // >= D: every batch alone has full rank
  for (double f : {0.5, 0.9, 0.99}) {
    Comparison worst;
    double worst_count = 0, worst_total = 0;
    for (int split = 0; split < 10; ++split) {
      std::vector<int> sizes(batches);
      int m_total = 0;
      for (int& s : sizes) m_total += (s = size(rng));
      const Eigen::MatrixXd data = MakeData(kD, m_total, 1000 * split + static_cast<uint64_t>(100 * f));
      IncrementalPcaOptions options;
      options.forgetting = f;
      IncrementalPca inc(kD, options);
      Eigen::VectorXd w(m_total);
      for (int b = 0, start = 0; b < batches; start += sizes[b++]) {
        ASSERT_TRUE(inc.Update(data.middleCols(start, sizes[b])).ok());
        w.segment(start, sizes[b]).setConstant(std::pow(f, batches - 1 - b));
      }
      const double n = w.sum();
      const Eigen::VectorXd mu = data * w / n;
      const Eigen::MatrixXd x = data.colwise() - mu;
      const Eigen::MatrixXd scatter = x * w.asDiagonal() * x.transpose();
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(scatter);
      ASSERT_EQ(eig.info(), Eigen::Success);
      const Eigen::VectorXd lambda = eig.eigenvalues().reverse() / (n - 1);
      const Eigen::MatrixXd top = eig.eigenvectors().rowwise().reverse().leftCols(kTop);

      ASSERT_EQ(inc.rank(), kD);
      Comparison c;
      c.max_eig_rel = MaxRelativeError(inc.Eigenvalues(), lambda);
      c.mean_err = (inc.mean() - mu).cwiseAbs().maxCoeff();
      c.angle = MaxPrincipalAngle(inc.basis().leftCols(kTop), top);
      c.angle_sine = MaxPrincipalAngleSine(inc.basis().leftCols(kTop), top);
      const double count_err = std::abs(inc.count() - n) / n;
      const double total_err = std::abs(inc.total_scatter() - scatter.trace()) / scatter.trace();
      EXPECT_LT(c.max_eig_rel, 1e-9) << "f " << f << " split " << split;
      EXPECT_LT(c.mean_err, 1e-12) << "f " << f << " split " << split;
      EXPECT_LT(c.angle, 1e-6) << "f " << f << " split " << split;
      EXPECT_LT(c.angle_sine, 1e-6) << "f " << f << " split " << split;
      EXPECT_LT(count_err, 1e-12);
      EXPECT_LT(total_err, 1e-12);
      worst.Worst(c);
      worst_count = std::max(worst_count, count_err);
      worst_total = std::max(worst_total, total_err);
    }
    std::cout << "[weighted scatter, f = " << f << ", x10] " << worst << ", count rel err " << worst_count
              << ", total scatter rel err " << worst_total << "\n";
  }
}

// Batches of m columns: dominant direction `major` (sd 10), `minor` (sd 1), noise.
Eigen::MatrixXd SwitchBatch(std::mt19937_64* rng, int d, int m, int major, int minor) {
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::MatrixXd b(d, m);
  for (int j = 0; j < m; ++j) {
    for (int i = 0; i < d; ++i) b(i, j) = 1.0 + 0.1 * normal(*rng);
    b(major, j) += 10 * normal(*rng);
    b(minor, j) += 1 * normal(*rng);
  }
  return b;
}

// Memory m / (1 - f) for the count and for the eigenvalues: on stationary data
// the eigenvalues estimate the variance (Ross et al.'s f * S would give ~1 / (1 + f)).
TEST(IncrementalPcaTest, ForgettingMemoryIsMOverOneMinusF) {
  const int d = 6, m = 10, batches = 5000;
  const double f = 0.9;
  IncrementalPcaOptions options;
  options.forgetting = f;
  IncrementalPca inc(d, options);
  std::mt19937_64 rng(31);
  double sum_var0 = 0, sum_var1 = 0;
  int samples = 0;
  for (int b = 0; b < batches; ++b) {
    ASSERT_TRUE(inc.Update(SwitchBatch(&rng, d, m, 0, 1)).ok());
    if (b < 100) continue;  // past the transient (f^100 ~ 3e-5)
    // Variance along e0 and e1 from the model: e^T U diag(lambda) U^T e.
    const Eigen::VectorXd ev = inc.Eigenvalues();
    sum_var0 += inc.basis().row(0).array().square().matrix().dot(ev);
    sum_var1 += inc.basis().row(1).array().square().matrix().dot(ev);
    ++samples;
  }
  // n = m (1 - f^5000) / (1 - f) = 100 to rounding.
  EXPECT_NEAR(inc.count(), m / (1 - f), 1e-9);
  const double var0 = sum_var0 / samples, var1 = sum_var1 / samples;
  std::cout << "[memory] f = 0.9, m = 10: count " << inc.count() << ", mean variance estimate along e0 " << var0
            << " (true 100.01), e1 " << var1 << " (true 1.01)\n";
  // Exact weighted Bessel factor: (n - sum w^2 / n) / (n - 1) = (100 - 0.526) / 99.
  const double bias = (100 - m / (1 - f * f) / 100) / 99;
  EXPECT_NEAR(var0 / (100.01 * bias), 1.0, 0.03);
  EXPECT_NEAR(var1 / (1.01 * bias), 1.0, 0.03);
}

// After a switch of distribution the old one weighs f^j after j updates: the
// new batches sit exactly on the old mean along e0, so the scatter along e0 is
// the old one times f^j, exactly. And the basis follows the new distribution
// within a few memory lengths, while f = 1 keeps the old one.
TEST(IncrementalPcaTest, ForgettingTracksASwitchedDistribution) {
  const int d = 6, m = 10, before = 200, after = 100;
  struct Run {
    double count = 0;
    double worst_weight_rel = 0;  // max_j |scatter_e0(j) / scatter_e0(0) / f^j - 1|, j <= 30
    double align_new_at_30 = 0;   // |u_1 . e_new| 30 batches (3 memory lengths) after the switch
    int first_aligned = -1;       // first batch after the switch with |u_1 . e_new| > 0.99
  };
  auto run = [&](double f) {
    IncrementalPcaOptions options;
    options.forgetting = f;
    IncrementalPca inc(d, options);
    std::mt19937_64 rng(4242);
    Run out;
    for (int b = 0; b < before; ++b) EXPECT_TRUE(inc.Update(SwitchBatch(&rng, d, m, 0, 1)).ok());
    EXPECT_GT(std::abs(inc.basis()(0, 0)), 0.99);
    const double old_mean0 = inc.mean()(0);
    auto scatter_e0 = [&] { return inc.basis().row(0).array().square().matrix().dot(inc.singular_values().array().square().matrix()); };
    const double scatter0 = scatter_e0();
    for (int b = 1; b <= after; ++b) {
      Eigen::MatrixXd batch = SwitchBatch(&rng, d, m, 2, 3);
      batch.row(0).setConstant(old_mean0);  // no deviation, no mean shift along e0
      EXPECT_TRUE(inc.Update(batch).ok());
      if (b <= 30)
        out.worst_weight_rel = std::max(out.worst_weight_rel, std::abs(scatter_e0() / scatter0 / std::pow(f, b) - 1));
      const double align = std::abs(inc.basis()(2, 0));
      if (out.first_aligned < 0 && align > 0.99) out.first_aligned = b;
      if (b == 30) out.align_new_at_30 = align;
    }
    out.count = inc.count();
    EXPECT_LT(OrthonormalityError(inc.basis()), 1e-10);
    return out;
  };
  const Run forget = run(0.9);
  const Run keep = run(1.0);
  // 300 batches: n = m (1 - f^300) / (1 - f) -> m / (1 - f) = 100.
  EXPECT_NEAR(forget.count, m / (1 - 0.9), 1e-9);
  EXPECT_EQ(keep.count, (before + after) * m);
  EXPECT_LT(forget.worst_weight_rel, 1e-9);
  EXPECT_LT(keep.worst_weight_rel, 1e-9);
  // Memory m / (1 - f) = 100 samples = 10 batches: the new distribution
  // dominates once 1 - f^j > f^j (j ~ 7).
  EXPECT_GT(forget.first_aligned, 0);
  EXPECT_LE(forget.first_aligned, 15);
  EXPECT_GT(forget.align_new_at_30, 0.99);
  // Without forgetting the 2000 old samples still dominate 300 new ones.
  EXPECT_LT(keep.align_new_at_30, 0.1);
  std::cout << "[switch] f = 0.9: count " << forget.count << ", old weight vs f^j (j <= 30) max rel err "
            << forget.worst_weight_rel << ", aligned after " << forget.first_aligned
            << " batches, |u1.e_new| at 30 = " << forget.align_new_at_30
            << "; f = 1: weight rel err " << keep.worst_weight_rel << ", |u1.e_new| at 30 = " << keep.align_new_at_30
            << "\n";
}

// max_rank truncation keeps the total variance (trace of the scatter), so the
// energy criterion is FitPca's: on low-rank-plus-noise data the kept energy
// fractions and the k selected by theta are batch PCA's.
TEST(IncrementalPcaTest, TruncationKeepsTheTotalVariance) {
  const int d = 40, m = 2000, max_rank = 8;
  const Eigen::MatrixXd data = MakeData(d, m, 5150, 1e-3);  // noise 1e-4 of the largest mode
  auto full = FitPca(data, {1.0, 0});
  ASSERT_TRUE(full.ok());
  IncrementalPcaOptions options;
  options.max_rank = max_rank;
  IncrementalPca inc(d, options);
  std::mt19937_64 rng(12);
  FeedRandomSplit(data, 1, 50, &rng, &inc);
  ASSERT_EQ(inc.rank(), max_rank);
  const double total = full->eigenvalues.sum();
  EXPECT_NEAR(inc.TotalVariance(), total, 1e-12 * total);
  EXPECT_GT(inc.TotalVariance(), inc.Eigenvalues().sum() * (1 + 1e-8));  // the discarded tail is counted
  // The signal components (k <= 5): the energy criterion's range. Beyond, the
  // kept noise components are only approximations of batch PCA's (printed).
  const Eigen::VectorXd ev = inc.Eigenvalues();
  double worst_fraction = 0, worst_noise_fraction = 0, kept = 0;
  for (int k = 1; k <= max_rank; ++k) {
    kept += ev(k - 1);
    const double err = std::abs(kept / inc.TotalVariance() - full->EnergyFraction(k));
    double& worst = k <= kTop ? worst_fraction : worst_noise_fraction;
    worst = std::max(worst, err);
  }
  EXPECT_LT(worst_fraction, 1e-9);
  const double top_rel = MaxRelativeError(ev.head(kTop), full->eigenvalues.head(kTop));
  const double angle = MaxPrincipalAngleSine(inc.basis().leftCols(kTop), full->basis.leftCols(kTop));
  for (double theta : {0.9, 0.99}) {
    auto batch = FitPca(data, {theta, 0});
    auto s = inc.ToSubspace(theta);
    ASSERT_TRUE(batch.ok());
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    EXPECT_EQ(s->k(), batch->k()) << "theta " << theta;
    std::cout << "[truncation, theta " << theta << "] k = " << s->k() << " (FitPca " << batch->k() << ")\n";
  }
  std::cout << "[truncation, D = 40, max_rank 8] total variance rel err "
            << std::abs(inc.TotalVariance() - total) / total << ", max energy fraction err " << worst_fraction << " (k <= 5), " << worst_noise_fraction << " (k = 6..8)"
            << ", top-5 eigenvalue rel err " << top_rel << ", top-5 principal angle " << angle << " rad\n";
}

TEST(IncrementalPcaTest, ToSubspaceMatchesFitPcaK) {
  const Eigen::MatrixXd data = MakeData(kD, kM, 31337);
  IncrementalPca inc(kD);
  for (int start = 0; start < kM; start += 25) ASSERT_TRUE(inc.Update(data.middleCols(start, 25)).ok());
  for (double theta : {0.9, 0.99, 0.999}) {
    auto batch = FitPca(data, {theta, 0});
    auto s = inc.ToSubspace(theta);
    ASSERT_TRUE(batch.ok());
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    EXPECT_EQ(s->k(), batch->k()) << "theta " << theta;
    EXPECT_NEAR(s->theta, theta, 0);
    EXPECT_LT((s->mean - batch->mean).norm(), 1e-12);
    if (s->k() == batch->k()) {
      EXPECT_LT((s->basis - batch->basis).cwiseAbs().maxCoeff(), 1e-6) << "theta " << theta;
      EXPECT_NEAR(s->EnergyFraction(s->k()), batch->EnergyFraction(batch->k()), 1e-9);
    }
    std::cout << "[theta " << theta << "] k = " << s->k() << " (FitPca " << batch->k() << ")\n";
  }
}

// The project's learning options (theta, residual floor, noise guard) select
// the same k from the incremental state as FitPca does, with the same basis:
// full rank, exactly low rank (the rank tolerance drops the zero eigenvalues
// FitPca lists) and truncated by max_rank (the noise guard then counts the
// components not kept as sharing the discarded variance).
TEST(IncrementalPcaTest, ToSubspaceWithLearnOptionsMatchesFitPca) {
  const PcaOptions options = LearnOptions().pca;
  struct Case {
    const char* name;
    Eigen::MatrixXd data;
    int max_rank;
    double basis_tol;  // exact but for rounding, or a truncated (approximate) update
  };
  const Case cases[] = {
      {"random 5 modes, D = 12", MakeData(kD, kM, 606), 0, 1e-9},
      {"oscillatory N = 4, D = 8", MakeAppearances(4, 1000, 1e-5, 3), 0, 1e-9},
      {"oscillatory N = 100, D = 200", MakeAppearances(100, 1000, 1e-5, 4), 0, 1e-9},
      {"rank 5 noise-free, D = 40", MakeData(40, 500, 607, 0.0), 0, 1e-9},
      {"rank 5 noise-free, D = 40, max_rank 8", MakeData(40, 500, 607, 0.0), 8, 1e-9},
      // Truncation of a tail that is not empty: approximate.
      {"random 5 modes + 1e-3 noise, D = 40, max_rank 8", MakeData(40, 2000, 608, 1e-3), 8, 1e-6},
      {"oscillatory N = 100, D = 200, max_rank 16", MakeAppearances(100, 1000, 1e-5, 4), 16, 1e-4},
  };
  for (const Case& c : cases) {
    auto batch = FitPca(c.data, options);
    ASSERT_TRUE(batch.ok()) << batch.status().ToString();
    IncrementalPcaOptions inc_options;
    inc_options.max_rank = c.max_rank;
    IncrementalPca inc(static_cast<int>(c.data.rows()), inc_options);
    std::mt19937_64 rng(5);
    FeedRandomSplit(c.data, 1, 50, &rng, &inc);
    auto s = inc.ToSubspace(options);
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    EXPECT_EQ(s->k(), batch->k()) << c.name;
    EXPECT_EQ(s->theta, options.theta);
    EXPECT_LT((s->mean - batch->mean).cwiseAbs().maxCoeff(), 1e-12) << c.name;
    double basis_err = std::numeric_limits<double>::infinity();
    if (s->k() == batch->k()) {
      basis_err = s->k() > 0 ? (s->basis - batch->basis).cwiseAbs().maxCoeff() : 0.0;
      EXPECT_LT(basis_err, c.basis_tol) << c.name;
    }
    std::cout << "[LearnOptions, " << c.name << "] k = " << s->k() << " (FitPca " << batch->k()
              << "), rank " << inc.rank() << ", max basis entry err " << basis_err << "\n";
  }
}

TEST(IncrementalPcaTest, FromStateContinuesIdentically) {
  const Eigen::MatrixXd data = MakeData(kD, 300, 17, 1e-3);
  IncrementalPcaOptions options;
  options.forgetting = 0.95;
  options.max_rank = 4;
  IncrementalPca a(kD, options);
  ASSERT_TRUE(a.Update(data.leftCols(100)).ok());
  auto b = IncrementalPca::FromState(kD, options, a.state());
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  EXPECT_EQ(b->total_scatter(), a.total_scatter());
  EXPECT_GT(a.total_scatter(), a.singular_values().squaredNorm());
  for (int start = 100; start < 300; start += 40) {
    ASSERT_TRUE(a.Update(data.middleCols(start, 40)).ok());
    ASSERT_TRUE(b->Update(data.middleCols(start, 40)).ok());
  }
  EXPECT_EQ(a.count(), b->count());
  EXPECT_EQ(a.mean(), b->mean());
  EXPECT_EQ(a.basis(), b->basis());
  EXPECT_EQ(a.singular_values(), b->singular_values());
  EXPECT_EQ(a.total_scatter(), b->total_scatter());

  IncrementalPcaState bad = a.state();
  bad.total_scatter = -1;
  EXPECT_FALSE(IncrementalPca::FromState(kD, options, bad).ok());
  bad = a.state();
  bad.mean.resize(kD - 1);
  EXPECT_FALSE(IncrementalPca::FromState(kD, options, bad).ok());
  bad = a.state();
  bad.basis.col(0) *= 2;
  EXPECT_FALSE(IncrementalPca::FromState(kD, options, bad).ok());
  // A state without a recorded total (0) counts as having discarded nothing.
  bad = a.state();
  bad.total_scatter = 0;
  auto legacy = IncrementalPca::FromState(kD, options, bad);
  ASSERT_TRUE(legacy.ok());
  EXPECT_EQ(legacy->total_scatter(), 0);
  EXPECT_NEAR(legacy->TotalVariance(), legacy->Eigenvalues().sum(), 1e-12 * legacy->Eigenvalues().sum());
}

TEST(IncrementalPcaTest, ErrorsLeaveTheStateUnchanged) {
  IncrementalPca inc(4);
  EXPECT_FALSE(inc.ToSubspace(0.9).ok());  // no samples yet
  Eigen::MatrixXd good(4, 3);
  good << 1, 2, 3, 4, 5, 6, 7, 8, 10, 0, 1, -1;
  ASSERT_TRUE(inc.Update(good).ok());
  const Eigen::VectorXd mean = inc.mean();
  const Eigen::MatrixXd basis = inc.basis();
  const double count = inc.count();
  const double total = inc.total_scatter();
  EXPECT_NEAR(total, (good.colwise() - good.rowwise().mean()).squaredNorm(), 1e-12);
  auto unchanged = [&] {
    EXPECT_EQ(inc.count(), count);
    EXPECT_EQ(inc.mean(), mean);
    EXPECT_EQ(inc.basis(), basis);
    EXPECT_EQ(inc.total_scatter(), total);
  };

  Status st = inc.Update(Eigen::MatrixXd::Ones(3, 2));
  EXPECT_FALSE(st.ok());
  EXPECT_EQ(st.code(), Code::kInvalidArgument);
  EXPECT_NE(st.message().find("rows"), std::string::npos) << st.message();
  unchanged();

  Eigen::MatrixXd bad = Eigen::MatrixXd::Ones(4, 2);
  bad(2, 1) = std::numeric_limits<double>::quiet_NaN();
  st = inc.Update(bad);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("non-finite"), std::string::npos) << st.message();
  unchanged();

  bad(2, 1) = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(inc.Update(bad).ok());
  unchanged();

  st = inc.Update(Eigen::MatrixXd(4, 0));
  EXPECT_FALSE(st.ok());
  EXPECT_FALSE(st.message().empty());
  unchanged();

  EXPECT_FALSE(inc.ToSubspace(0).ok());
  EXPECT_FALSE(inc.ToSubspace(1.5).ok());
  PcaOptions negative_floor;
  negative_floor.max_residual_rms = -1;
  EXPECT_FALSE(inc.ToSubspace(negative_floor).ok());
  PcaOptions negative_k;
  negative_k.max_k = -1;
  EXPECT_FALSE(inc.ToSubspace(negative_k).ok());

  IncrementalPcaOptions options;
  options.forgetting = 0;
  IncrementalPca no_memory(4, options);
  st = no_memory.Update(good);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("forgetting"), std::string::npos) << st.message();
  EXPECT_EQ(no_memory.count(), 0);
}

TEST(IncrementalPcaTest, MaxRankTruncates) {
  const Eigen::MatrixXd data = MakeData(kD, kM, 5);
  IncrementalPcaOptions options;
  options.max_rank = 3;
  IncrementalPca inc(kD, options);
  for (int start = 0; start < kM; start += 20) ASSERT_TRUE(inc.Update(data.middleCols(start, 20)).ok());
  ASSERT_EQ(inc.rank(), 3);
  const Eigen::MatrixXd& u = inc.basis();
  EXPECT_LT(OrthonormalityError(u), 1e-10);
  auto batch = FitPca(data, {1.0, 0});
  ASSERT_TRUE(batch.ok());
  // Truncated sequential KL is approximate, but with a 0.05 noise floor and a
  // gap to the 4th component the top-3 subspace is close.
  EXPECT_LT(MaxPrincipalAngle(u, batch->basis.leftCols(3)), 0.05);
  // theta = 1 cannot be reached with 3 of 12 components: k is all that is kept.
  auto s = inc.ToSubspace(1.0);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->k(), 3);
}

}  // namespace
}  // namespace nrmc
