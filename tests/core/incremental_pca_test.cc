// Incremental PCA (sequential KL, Ross et al. 2008): equivalence with batch PCA
// for f = 1 over random batch splits and single-column updates, forgetting
// (count limit, tracking a switched distribution), errors, the theta criterion.
#include "core/incremental_pca.h"

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <random>
#include <vector>

#include <Eigen/QR>
#include <Eigen/SVD>
#include <gtest/gtest.h>

#include "core/subspace.h"

namespace nrmc {
namespace {

// Columns mean + A z + noise, A = Q diag(10, 5, 2, 1, 0.5) with Q orthonormal.
Eigen::MatrixXd MakeData(int d, int m, uint64_t seed) {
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
    Eigen::VectorXd z(5), noise(d);
    for (int i = 0; i < 5; ++i) z(i) = normal(rng);
    for (int i = 0; i < d; ++i) noise(i) = 0.05 * normal(rng);
    data.col(j) = mean + a * z + noise;
  }
  return data;
}

// Largest principal angle between span(a) and span(b) (same column count),
// acos of the smallest singular value of a^T b, clamped to [0, 1].
double MaxPrincipalAngle(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(a.transpose() * b);
  const double s_min = std::clamp(svd.singularValues().minCoeff(), 0.0, 1.0);
  return std::acos(s_min);
}

// The same angle from its sine, ||(I - b b^T) a||_2 (accurate for small angles,
// where acos of a singular value near 1 rounds to 0).
double MaxPrincipalAngleSine(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(a - b * (b.transpose() * a));
  return std::asin(std::clamp(svd.singularValues()(0), 0.0, 1.0));
}

struct Comparison {
  double max_eig_rel = 0;
  double mean_err = 0;
  double angle = 0;
  double angle_sine = 0;
  double basis_err = 0;
};

Comparison Compare(const IncrementalPca& inc, const Subspace& batch, int k) {
  Comparison c;
  const Eigen::VectorXd ev = inc.Eigenvalues();
  EXPECT_EQ(ev.size(), batch.eigenvalues.size());
  if (ev.size() != batch.eigenvalues.size()) {
    c.max_eig_rel = std::numeric_limits<double>::infinity();
    return c;
  }
  for (Eigen::Index i = 0; i < ev.size(); ++i)
    c.max_eig_rel = std::max(c.max_eig_rel, std::abs(ev(i) - batch.eigenvalues(i)) / batch.eigenvalues(i));
  c.mean_err = (inc.mean() - batch.mean).cwiseAbs().maxCoeff();
  c.angle = MaxPrincipalAngle(inc.basis().leftCols(k), batch.basis.leftCols(k));
  c.angle_sine = MaxPrincipalAngleSine(inc.basis().leftCols(k), batch.basis.leftCols(k));
  c.basis_err = (inc.basis().leftCols(k) - batch.basis.leftCols(k)).cwiseAbs().maxCoeff();
  return c;
}

constexpr int kD = 12;
constexpr int kM = 600;
constexpr int kTop = 5;

TEST(IncrementalPcaTest, RandomBatchSplitsMatchBatchPca) {
  const Eigen::MatrixXd data = MakeData(kD, kM, 20240601);
  auto batch = FitPca(data, {1.0, 0});
  ASSERT_TRUE(batch.ok()) << batch.status().ToString();
  ASSERT_EQ(batch->k(), kD);
  std::mt19937_64 rng(77);
  std::uniform_int_distribution<int> size(1, 50);
  Comparison worst;
  for (int split = 0; split < 20; ++split) {
    IncrementalPca inc(kD);
    int start = 0;
    while (start < kM) {
      const int m = std::min(size(rng), kM - start);
      ASSERT_TRUE(inc.Update(data.middleCols(start, m)).ok());
      start += m;
    }
    EXPECT_EQ(inc.count(), kM);
    const Eigen::MatrixXd& u = inc.basis();
    EXPECT_LT((u.transpose() * u - Eigen::MatrixXd::Identity(u.cols(), u.cols())).norm(), 1e-10);
    const Comparison c = Compare(inc, *batch, kTop);
    EXPECT_LT(c.max_eig_rel, 1e-9) << "split " << split;
    EXPECT_LT(c.mean_err, 1e-12) << "split " << split;
    EXPECT_LT(c.angle, 1e-6) << "split " << split;
    EXPECT_LT(c.angle_sine, 1e-6) << "split " << split;
    EXPECT_LT(c.basis_err, 1e-6) << "split " << split;
    worst.max_eig_rel = std::max(worst.max_eig_rel, c.max_eig_rel);
    worst.mean_err = std::max(worst.mean_err, c.mean_err);
    worst.angle = std::max(worst.angle, c.angle);
    worst.angle_sine = std::max(worst.angle_sine, c.angle_sine);
    worst.basis_err = std::max(worst.basis_err, c.basis_err);
  }
  std::cout << "[random splits x20] max eigenvalue rel err " << worst.max_eig_rel << ", max mean err "
            << worst.mean_err << ", max principal angle (top " << kTop << ") " << worst.angle
            << " rad (acos), " << worst.angle_sine << " rad (asin), max basis entry err " << worst.basis_err << "\n";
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
    }
  }
  EXPECT_EQ(inc.count(), kM);
  const Comparison c = Compare(inc, *batch, kTop);
  EXPECT_LT(c.max_eig_rel, 1e-9);
  EXPECT_LT(c.mean_err, 1e-12);
  EXPECT_LT(c.angle, 1e-6);
  EXPECT_LT(c.angle_sine, 1e-6);
  EXPECT_LT(c.basis_err, 1e-6);
  std::cout << "[single columns] max eigenvalue rel err " << c.max_eig_rel << ", mean err " << c.mean_err
            << ", max principal angle " << c.angle << " rad (acos), " << c.angle_sine << " rad (asin), max basis entry err " << c.basis_err << "\n";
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

TEST(IncrementalPcaTest, ForgettingLimitsMemoryAndTracksASwitch) {
  const int d = 6, m = 10, before = 200, after = 100;
  struct Run {
    double count = 0;
    double align_new_at_30 = 0;  // |u_1 . e_new| 30 batches (3 memory lengths) after the switch
    int first_aligned = -1;      // first batch after the switch with |u_1 . e_new| > 0.99
  };
  auto run = [&](double f) {
    IncrementalPcaOptions options;
    options.forgetting = f;
    IncrementalPca inc(d, options);
    std::mt19937_64 rng(4242);
    Run out;
    for (int b = 0; b < before; ++b) EXPECT_TRUE(inc.Update(SwitchBatch(&rng, d, m, 0, 1)).ok());
    EXPECT_GT(std::abs(inc.basis()(0, 0)), 0.99);
    for (int b = 1; b <= after; ++b) {
      EXPECT_TRUE(inc.Update(SwitchBatch(&rng, d, m, 2, 0)).ok());
      const double align = std::abs(inc.basis()(2, 0));
      if (out.first_aligned < 0 && align > 0.99) out.first_aligned = b;
      if (b == 30) out.align_new_at_30 = align;
    }
    out.count = inc.count();
    const Eigen::MatrixXd& u = inc.basis();
    EXPECT_LT((u.transpose() * u - Eigen::MatrixXd::Identity(u.cols(), u.cols())).norm(), 1e-10);
    return out;
  };
  const Run forget = run(0.9);
  const Run keep = run(1.0);
  // 300 batches: n = m (1 - f^300) / (1 - f) -> m / (1 - f) = 100.
  EXPECT_NEAR(forget.count, m / (1 - 0.9), 1e-9);
  EXPECT_EQ(keep.count, (before + after) * m);
  // Memory length m / (1 - f) = 100 samples = 10 batches: aligned within 3.
  EXPECT_GT(forget.first_aligned, 0);
  EXPECT_LE(forget.first_aligned, 30);
  EXPECT_GT(forget.align_new_at_30, 0.99);
  // Without forgetting the 2000 old samples still dominate 300 new ones.
  EXPECT_LT(keep.align_new_at_30, 0.1);
  std::cout << "[forgetting] f=0.9: count " << forget.count << ", aligned after " << forget.first_aligned
            << " batches, |u1.e_new| at 30 = " << forget.align_new_at_30
            << "; f=1: |u1.e_new| at 30 = " << keep.align_new_at_30 << "\n";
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
  auto unchanged = [&] {
    EXPECT_EQ(inc.count(), count);
    EXPECT_EQ(inc.mean(), mean);
    EXPECT_EQ(inc.basis(), basis);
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

  IncrementalPcaOptions options;
  options.forgetting = 0;
  IncrementalPca no_memory(4, options);
  st = no_memory.Update(good);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("forgetting"), std::string::npos) << st.message();
  EXPECT_EQ(no_memory.count(), 0);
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

TEST(IncrementalPcaTest, MaxRankTruncates) {
  const Eigen::MatrixXd data = MakeData(kD, kM, 5);
  IncrementalPcaOptions options;
  options.max_rank = 3;
  IncrementalPca inc(kD, options);
  for (int start = 0; start < kM; start += 20) ASSERT_TRUE(inc.Update(data.middleCols(start, 20)).ok());
  ASSERT_EQ(inc.rank(), 3);
  const Eigen::MatrixXd& u = inc.basis();
  EXPECT_LT((u.transpose() * u - Eigen::MatrixXd::Identity(3, 3)).norm(), 1e-10);
  auto batch = FitPca(data, {1.0, 0});
  ASSERT_TRUE(batch.ok());
  // Truncated sequential KL is approximate, but with a 0.05 noise floor and a
  // gap to the 4th component the top-3 subspace is close.
  EXPECT_LT(MaxPrincipalAngle(u, batch->basis.leftCols(3)), 0.05);
  auto s = inc.ToSubspace(1.0);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->k(), 3);
}

}  // namespace
}  // namespace nrmc
