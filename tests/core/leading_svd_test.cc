// ComputeLeadingSvd (the polished Gram route of FitPca and IncrementalPca,
// docs/design.md "PCA algorithm") against matrices whose SVD is known by
// construction: X = Q_D diag(s) Q_n^T with seeded orthonormal Q_D, Q_n, for
// both Gram sides (n <= D and n > D), truncated and full, a spectrum spanning
// 10 decades, an exactly rank-deficient matrix and choose_k.
#include "core/leading_svd.h"

#include <algorithm>
#include <cmath>

#include <Eigen/QR>
#include <Eigen/SVD>
#include <gtest/gtest.h>

#include "core/random.h"

namespace nrmc {
namespace {

Eigen::MatrixXd Orthonormal(int rows, int cols, uint64_t seed) {
  Eigen::MatrixXd g(rows, cols);
  for (Eigen::Index i = 0; i < g.size(); ++i) g.data()[i] = GaussianAt(seed, i);
  return Eigen::HouseholderQR<Eigen::MatrixXd>(g).householderQ() * Eigen::MatrixXd::Identity(rows, cols);
}

struct Known {
  Eigen::MatrixXd x, u;  // x = u diag(s) v^T
  Eigen::VectorXd s;
};

// s_i = 10^(-decades * i / (r - 1)), i < r = min(d, n) - deficiency; the rest exactly 0.
Known Make(int d, int n, double decades, int deficiency, uint64_t seed) {
  const int r = std::min(d, n) - deficiency;
  Known k;
  k.u = Orthonormal(d, r, seed);
  const Eigen::MatrixXd v = Orthonormal(n, r, seed + 1);
  k.s.resize(r);
  for (int i = 0; i < r; ++i) k.s(i) = std::pow(10.0, -decades * i / std::max(r - 1, 1));
  k.x = k.u * k.s.asDiagonal() * v.transpose();
  return k;
}

// sin of the largest principal angle between span(a) and span(b) (b orthonormal).
double SinAngle(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return Eigen::JacobiSVD<Eigen::MatrixXd>(a - b * (b.transpose() * a)).singularValues()(0);
}

void ExpectRecovers(int d, int n, int k, double decades, double sigma_tol, double angle_tol) {
  SCOPED_TRACE(testing::Message() << "D = " << d << ", n = " << n << ", k = " << k << ", decades " << decades);
  const Known known = Make(d, n, decades, 0, 100 + d + n);
  const LeadingSvd svd = ComputeLeadingSvd(known.x, k);
  ASSERT_EQ(svd.sigma.size(), k);
  ASSERT_EQ(svd.u.rows(), d);
  ASSERT_EQ(svd.u.cols(), k);
  EXPECT_LT((svd.u.transpose() * svd.u - Eigen::MatrixXd::Identity(k, k)).norm(), 1e-13);
  for (int i = 0; i < k; ++i) EXPECT_NEAR(svd.sigma(i), known.s(i), sigma_tol * known.s(i)) << i;
  // Each vector against its own (the spectrum has no repeated values), and the
  // subspace; a direct SVD is accurate to eps * s_1 / s_i for the i-th.
  for (int i = 0; i < k; ++i)
    EXPECT_LT(SinAngle(svd.u.col(i), known.u.col(i)), angle_tol * known.s(0) / known.s(i)) << i;
  EXPECT_LT(SinAngle(svd.u, known.u.leftCols(k)), angle_tol * known.s(0) / known.s(k - 1));
}

TEST(LeadingSvdTest, RecoversAKnownSvdWithTheRightGram) {  // n <= D: X^T X
  ExpectRecovers(300, 40, 40, 4, 1e-13, 1e-14);
  ExpectRecovers(300, 40, 10, 4, 1e-13, 1e-14);
  ExpectRecovers(2000, 21, 10, 2, 1e-13, 1e-14);
}

TEST(LeadingSvdTest, RecoversAKnownSvdWithTheLeftGram) {  // n > D: X X^T
  ExpectRecovers(8, 10000, 8, 3, 1e-13, 1e-14);
  ExpectRecovers(40, 500, 5, 4, 1e-13, 1e-14);
  ExpectRecovers(200, 211, 200, 2, 1e-12, 1e-13);
}

// Ten decades: G alone would lose the small singular values (eps * s_1^2 / s_i^2
// = 2e-16 * 1e10 relative for the last one in the squared spectrum's terms);
// the polish keeps them to eps * s_1 / s_i.
TEST(LeadingSvdTest, PolishKeepsSmallSingularValuesAccurate) {
  const Known known = Make(100, 30, 5, 0, 7);  // s from 1 to 1e-5
  const LeadingSvd svd = ComputeLeadingSvd(known.x, 30);
  ASSERT_EQ(svd.sigma.size(), 30);
  for (int i = 0; i < 30; ++i) EXPECT_NEAR(svd.sigma(i), known.s(i), 1e-10 * known.s(i)) << i;
  EXPECT_NEAR(svd.sigma(29), 1e-5, 1e-15);
}

TEST(LeadingSvdTest, RankDeficientMatrixGivesZeroSingularValues) {
  for (const auto& [d, n] : {std::pair{50, 20}, std::pair{20, 50}}) {
    const Known known = Make(d, n, 2, 6, 11);  // rank 14
    const LeadingSvd svd = ComputeLeadingSvd(known.x, 20);
    ASSERT_EQ(svd.sigma.size(), 20);
    for (int i = 0; i < 14; ++i) EXPECT_NEAR(svd.sigma(i), known.s(i), 1e-13 * known.s(i));
    for (int i = 14; i < 20; ++i) EXPECT_LT(svd.sigma(i), 1e-14) << i;
    EXPECT_LT(SinAngle(svd.u.leftCols(14), known.u), 1e-13);
  }
}

TEST(LeadingSvdTest, ChooseKSeesEveryGramEigenvalue) {
  const Known known = Make(30, 200, 3, 0, 5);
  int seen = -1;
  const LeadingSvd svd = ComputeLeadingSvd(known.x, 30, [&](const Eigen::VectorXd& g) {
    seen = static_cast<int>(g.size());
    for (int i = 0; i < 30; ++i) EXPECT_NEAR(g(i), known.s(i) * known.s(i), 1e-14) << i;
    return 4;
  });
  EXPECT_EQ(seen, 30);
  ASSERT_EQ(svd.sigma.size(), 4);
  ASSERT_EQ(svd.gram_eigenvalues.size(), 30);
  EXPECT_LT(SinAngle(svd.u, known.u.leftCols(4)), 1e-14);
  // k is clamped to [0, min(D, n)].
  EXPECT_EQ(ComputeLeadingSvd(known.x, 99).sigma.size(), 30);
  EXPECT_EQ(ComputeLeadingSvd(known.x, 0).u.cols(), 0);
}

// The randomized route on a spectrum with a gap (10 leading values from 1 to
// 0.1, then a tail at 1e-4), shifted by a mean it removes implicitly: converged
// to rounding after its power iterations; the same seed gives the same digits.
TEST(LeadingSvdTest, RandomizedRecoversTheLeadingPairsAcrossAGap) {
  for (const auto& [d, n] : {std::pair{400, 3000}, std::pair{3000, 400}}) {
    SCOPED_TRACE(testing::Message() << "D = " << d << ", n = " << n);
    Known known = Make(d, n, 1, 0, 21);  // s from 1 to 0.1 over min(D, n) values
    const Eigen::MatrixXd v = Orthonormal(n, 400, 22);
    Eigen::VectorXd s = known.s;
    s.tail(s.size() - 10).setConstant(1e-4);
    for (int i = 0; i < 10; ++i) s(i) = std::pow(10.0, -i / 9.0);
    const Eigen::MatrixXd x = known.u * s.asDiagonal() * v.transpose();
    // Decomposed with a mean it takes off implicitly.
    Eigen::VectorXd mean(d);
    for (int i = 0; i < d; ++i) mean(i) = GaussianAt(23, i);
    const Eigen::MatrixXd shifted = x.colwise() + mean;
    const LeadingSvd svd = RandomizedLeadingSvd(shifted, mean, 10, 10, 7, 99);
    ASSERT_EQ(svd.sigma.size(), 10);
    for (int i = 0; i < 10; ++i) EXPECT_NEAR(svd.sigma(i), s(i), 1e-13 * s(i)) << i;
    // The implicit centring cancels: up to eps ||mean 1^T||_2 / s_10 ~ 2e-12 here.
    EXPECT_LT(SinAngle(svd.u, known.u.leftCols(10)), 2e-12);
    EXPECT_LT((svd.u.transpose() * svd.u - Eigen::MatrixXd::Identity(10, 10)).norm(), 1e-13);
    const LeadingSvd again = RandomizedLeadingSvd(shifted, mean, 10, 10, 7, 99);
    EXPECT_EQ(again.sigma, svd.sigma);
    EXPECT_EQ(again.u, svd.u);
  }
}

// The power iterations stop once the leading vectors have settled: across a wide
// gap (10 values from 1 to 0.1, a tail at 1e-6) after a few, with the accuracy of
// the full count; with a near-degenerate cluster across the cut, once the vectors
// before it have; without a gap (values decaying slowly through k + 10) they run
// to the cap, as scikit-learn always does.
TEST(LeadingSvdTest, RandomizedStopsEarlyOnlyOnceTheSubspaceHasSettled) {
  const int d = 600, n = 2000;
  Known known = Make(d, n, 1, 0, 31);
  const Eigen::MatrixXd v = Orthonormal(n, d, 32);
  Eigen::VectorXd s = known.s;
  s.tail(s.size() - 10).setConstant(1e-6);
  for (int i = 0; i < 10; ++i) s(i) = std::pow(10.0, -i / 9.0);
  const Eigen::MatrixXd gap = known.u * s.asDiagonal() * v.transpose();
  const LeadingSvd early = RandomizedLeadingSvd(gap, Eigen::VectorXd(), 10, 10, 7, 5);
  EXPECT_GE(early.power_iterations, 2);  // two iterates to compare
  EXPECT_LT(early.power_iterations, 7);
  EXPECT_LT(SinAngle(early.u, known.u.leftCols(10)), 1e-14);
  for (int i = 0; i < 10; ++i) EXPECT_NEAR(early.sigma(i), s(i), 1e-14 * s(i)) << i;

  // A cluster of near-equal values across the cut (5 leading values, then 1e-3
  // falling by 1 % per value through the cut at 10, as scikit-learn's benchmark):
  // the cluster's vectors never settle and are not waited for; the 5 are exact.
  for (int i = 0; i < s.size(); ++i) s(i) = i < 5 ? std::pow(10.0, -i / 4.0) : 1e-3 * std::pow(0.995, i - 5);
  const Eigen::MatrixXd cluster = known.u * s.asDiagonal() * v.transpose();
  const LeadingSvd across = RandomizedLeadingSvd(cluster, Eigen::VectorXd(), 10, 10, 7, 5);
  EXPECT_LT(across.power_iterations, 7);
  EXPECT_LT(SinAngle(across.u.leftCols(5), known.u.leftCols(5)), 1e-14);
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(across.sigma(i), s(i), 1e-14 * s(i)) << i;

  for (int i = 0; i < s.size(); ++i) s(i) = std::pow(0.97, i);  // sigma_20 / sigma_10 = 0.74
  const Eigen::MatrixXd slow = known.u * s.asDiagonal() * v.transpose();
  const LeadingSvd capped = RandomizedLeadingSvd(slow, Eigen::VectorXd(), 10, 10, 7, 5);
  EXPECT_EQ(capped.power_iterations, 7);
}

TEST(LeadingSvdTest, GramMatrixIsTheFullSymmetricProduct) {
  const Eigen::MatrixXd x = Orthonormal(7, 3, 3) * 2.0 + Eigen::MatrixXd::Constant(7, 3, 0.5);
  EXPECT_LT((GramMatrix(x, true) - x.transpose() * x).norm(), 1e-14);
  EXPECT_LT((GramMatrix(x, false) - x * x.transpose()).norm(), 1e-14);
}

}  // namespace
}  // namespace nrmc
