// PCA: analytic cases, the theta criterion, the paper's k <= 3 for oscillatory motion, bad input,
// the shared rank rule (SelectPcaRank) against the rule FitPca had inline before it was factored out.
#include "core/subspace.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <iostream>
#include <random>
#include <vector>

#include <Eigen/QR>
#include <Eigen/SVD>
#include <gtest/gtest.h>

#include "core/camera.h"
#include "core/motion.h"
#include "core/random.h"

namespace nrmc {
namespace {

TEST(SubspaceTest, RecoversAKnownPlane) {
  // Data on a 2-D plane in R^5 with variances 9 and 1 along known directions.
  Eigen::MatrixXd basis = Eigen::MatrixXd::Zero(5, 2);
  basis(0, 0) = basis(1, 0) = 1 / std::sqrt(2.0);
  basis(3, 1) = 1;
  Eigen::VectorXd mean(5);
  mean << 1, 2, 3, 4, 5;
  const int m = 400;
  Eigen::MatrixXd data(5, m);
  for (int j = 0; j < m; ++j) {
    const double t = 2 * M_PI * j / m;
    data.col(j) = mean + basis.col(0) * 3 * std::sqrt(2.0) * std::sin(t) + basis.col(1) * std::sqrt(2.0) * std::cos(t);
  }
  auto s = FitPca(data, {0.95, 0});
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->k(), 2);  // 0.9 < 0.95 needs both
  EXPECT_LT((s->mean - mean).norm(), 1e-12);
  EXPECT_NEAR(s->eigenvalues(0), 9.0 * m / (m - 1), 1e-9);
  EXPECT_NEAR(s->eigenvalues(1), 1.0 * m / (m - 1), 1e-9);
  EXPECT_NEAR(s->EnergyFraction(1), 0.9, 1e-12);
  // Same subspace, orthonormal, signs fixed.
  EXPECT_LT((s->basis * s->basis.transpose() - basis * basis.transpose()).norm(), 1e-10);
  EXPECT_LT((s->basis.transpose() * s->basis - Eigen::MatrixXd::Identity(2, 2)).norm(), 1e-12);
  EXPECT_GT(s->basis(0, 0), 0);
  // Round trip through coordinates; the out-of-subspace residual is zero for the data.
  EXPECT_LT((s->Reconstruct(s->Coordinates(data.col(7))) - data.col(7)).norm(), 1e-12);
  EXPECT_LT(s->OutOfSubspaceResidual(data.col(7)), 1e-12);
  auto one = FitPca(data, {0.85, 0});
  ASSERT_TRUE(one.ok());
  EXPECT_EQ(one->k(), 1);
}

// The paper's finding: from the reference pose, oscillatory motion needs at
// most three components for 99 % of the energy.
TEST(SubspaceTest, OscillatoryMotionNeedsAtMostThreeComponents) {
  auto motion = MakeMotion(MotionConfig{}, ObjectConfig{});
  ASSERT_TRUE(motion.ok());
  const Intrinsics k;
  const int m = 1000;
  Eigen::MatrixXd data(8, m);
  for (int j = 0; j < m; ++j) {
    auto px = ProjectPixels(k, Pose::Identity(), (*motion)->Points(j * 0.01));
    ASSERT_TRUE(px.ok());
    data.col(j) = Flatten(PixelsToNormalized(k, *px));
  }
  auto s = FitPca(data, {0.99, 0});
  ASSERT_TRUE(s.ok());
  std::cout.precision(12);
  std::cout << "oscillatory PCA energies (cumulative):";
  for (int i = 1; i <= 4; ++i) std::cout << " " << s->EnergyFraction(i);
  std::cout << "  k = " << s->k() << "\n";
  EXPECT_LE(s->k(), 3);
  EXPECT_GE(s->EnergyFraction(3), 0.99);
}

// The residual floor asks for sub-pixel reconstruction; on noisy data it must
// stop at the noise instead of modelling it.
TEST(SubspaceTest, ResidualFloorStopsAtTheNoiseLevel) {
  const int d = 40, m = 2000;
  Eigen::MatrixXd data(d, m);
  Eigen::MatrixXd directions = Eigen::MatrixXd::Zero(d, 3);
  directions(0, 0) = directions(1, 1) = directions(2, 2) = 1;
  uint64_t state = 12345;
  auto noise = [&state]() {  // deterministic uniform(-1, 1) * sqrt(3): unit variance
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return (static_cast<double>(state >> 11) / 9007199254740992.0 * 2 - 1) * std::sqrt(3.0);
  };
  for (int j = 0; j < m; ++j) {
    const double t = 2 * M_PI * j / 500.0;
    data.col(j) = directions.col(0) * std::sin(t) + directions.col(1) * 0.1 * std::cos(2 * t) +
                  directions.col(2) * 0.01 * std::sin(3 * t);
    for (int i = 0; i < d; ++i) data(i, j) += 1e-4 * noise();
  }
  // Without the noise guard a 1e-5 floor can only be met by modelling the noise.
  auto greedy = FitPca(data, {0.99, 1e-5, 0, 0});
  auto guarded = FitPca(data, {0.99, 1e-5, 10, 0});
  ASSERT_TRUE(greedy.ok() && guarded.ok());
  std::cout << "k with the floor alone " << greedy->k() << ", with the noise guard " << guarded->k() << "\n";
  EXPECT_GT(greedy->k(), 20);
  EXPECT_EQ(guarded->k(), 3);  // the 1 % harmonic is signal (100x the noise), kept
}

TEST(SubspaceTest, BadInputGivesClearErrors) {
  auto empty = FitPca(Eigen::MatrixXd(8, 0));
  ASSERT_FALSE(empty.ok());
  EXPECT_NE(empty.status().message().find("empty training set"), std::string::npos);
  EXPECT_FALSE(FitPca(Eigen::MatrixXd::Random(8, 1)).ok());
  Eigen::MatrixXd nan = Eigen::MatrixXd::Random(8, 10);
  nan(3, 4) = std::nan("");
  auto r = FitPca(nan);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("column 4, row 3"), std::string::npos) << r.status().message();
  EXPECT_FALSE(FitPca(Eigen::MatrixXd::Random(8, 10), {1.5, 0}).ok());
  auto constant = FitPca(Eigen::MatrixXd::Ones(8, 10));
  ASSERT_FALSE(constant.ok());
  EXPECT_NE(constant.status().message().find("no variance"), std::string::npos);
}

// FitPca's rank rule exactly as it was inline in FitPca before SelectPcaRank
// (same types, same arithmetic order): the lockstep equivalence tests compare
// exact numbers, so the factored rule must give the same k everywhere.
int InlineRuleBeforeRefactor(const Eigen::VectorXd& eigenvalues, Eigen::Index cols, Eigen::Index rows,
                             const PcaOptions& options) {
  const double total = eigenvalues.sum();
  const double to_point_ms = static_cast<double>(cols - 1) / cols / (rows / 2.0);
  const double max_discarded = options.max_residual_rms * options.max_residual_rms / to_point_ms;
  const int n = static_cast<int>(eigenvalues.size());
  int k = 0;
  double kept = 0;
  while (k < n && kept / total < options.theta * (1 - 1e-12)) kept += eigenvalues(k++);
  if (options.max_residual_rms > 0) {
    double noise_level = 0;
    if (options.noise_floor_factor > 0 && k < n) {
      std::vector<double> rest(eigenvalues.data() + k, eigenvalues.data() + n);
      std::nth_element(rest.begin(), rest.begin() + rest.size() / 2, rest.end());
      noise_level = options.noise_floor_factor * rest[rest.size() / 2];
    }
    while (k < n && total - kept > max_discarded && eigenvalues(k) > noise_level) kept += eigenvalues(k++);
  }
  if (options.max_k > 0) k = std::min(k, options.max_k);
  return k;
}

TEST(SubspaceTest, SelectPcaRankIsFitPcasRule) {
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::uniform_int_distribution<int> size(2, 60);
  const double thetas[] = {0.5, 0.9, 0.99, 0.999, 1.0};
  const double floors[] = {0, 1e-5, 2.5e-5, 1e-3};
  const double guards[] = {0, 10};
  const int caps[] = {0, 2, 5};
  int cases = 0, floor_added = 0;
  for (int trial = 0; trial < 400; ++trial) {
    // A descending spectrum: a few strong modes, a noise plateau, repeated values.
    const int n = size(rng);
    Eigen::VectorXd ev(n);
    for (int i = 0; i < n; ++i) ev(i) = i < 4 ? std::pow(10.0, -2 * i * unit(rng)) : 1e-9 * (1 + unit(rng));
    if (n > 3 && trial % 3 == 0) ev(2) = ev(3);
    std::sort(ev.data(), ev.data() + n, std::greater<double>());
    // FitPca lists min(D, M) eigenvalues: M = n frames (D >= n) or D = n (M >= D).
    const Eigen::Index extra = static_cast<Eigen::Index>(unit(rng) * 2000);
    const bool wide = n % 2 == 0 && trial % 2 == 0;
    const Eigen::Index cols = wide ? n + extra : n;
    const Eigen::Index rows = wide ? n : n + (n % 2) + 2 * extra;
    for (double theta : thetas) {
      const int k_theta = SelectPcaRank(ev, ev.sum(), static_cast<double>(cols), static_cast<int>(rows), {theta, 0, 0, 0});
      for (double floor : floors)
        for (double guard : guards)
          for (int cap : caps) {
            const PcaOptions options{theta, floor, guard, cap};
            const int k = SelectPcaRank(ev, ev.sum(), static_cast<double>(cols), static_cast<int>(rows), options);
            ASSERT_EQ(k, InlineRuleBeforeRefactor(ev, cols, rows, options))
                << "trial " << trial << " theta " << theta << " floor " << floor << " guard " << guard;
            if (cap == 0 && k > k_theta) ++floor_added;
            ++cases;
          }
    }
  }
  EXPECT_GT(floor_added, 100);  // the floor and its guard were exercised
  std::cout << "SelectPcaRank == inline rule on " << cases << " cases (" << floor_added
            << " where the floor added components)\n";

  // And FitPca's k is SelectPcaRank of its own eigenvalues; its output agrees
  // to rounding with the thin SVD of the centred data (BDCSVD, what FitPca
  // computed before the polished Gram route, docs/design.md "PCA algorithm";
  // the digits differ, so no longer bit for bit).
  auto motion = MakeMotion(MotionConfig{}, ObjectConfig{});
  ASSERT_TRUE(motion.ok());
  Eigen::MatrixXd data(8, 500);
  for (int j = 0; j < 500; ++j) {
    auto xy = ProjectNormalized(ToCamera(Pose::Identity(), (*motion)->Points(j * 0.01)));
    ASSERT_TRUE(xy.ok());
    data.col(j) = Flatten(*xy);
    for (int i = 0; i < 8; ++i) data(i, j) += 1e-5 * std::sin(12.9898 * (i + 8 * j));  // deterministic jitter
  }
  for (const PcaOptions& options : {PcaOptions{0.99, 0, 0, 0}, PcaOptions{0.99, 2.5e-5, 10.0, 0},
                                    PcaOptions{0.99, 2.5e-5, 0, 0}, PcaOptions{0.9, 0, 0, 1}}) {
    auto s = FitPca(data, options);
    ASSERT_TRUE(s.ok());
    EXPECT_EQ(s->k(), SelectPcaRank(s->eigenvalues, s->eigenvalues.sum(), 500, 8, options));
    const Eigen::VectorXd mean = data.rowwise().mean();
    const Eigen::MatrixXd centred = data.colwise() - mean;
    Eigen::BDCSVD<Eigen::MatrixXd> svd(centred, Eigen::ComputeThinU);
    const Eigen::VectorXd sigma = svd.singularValues();
    const Eigen::VectorXd eigenvalues = sigma.array().square() / static_cast<double>(data.cols() - 1);
    const int k = InlineRuleBeforeRefactor(eigenvalues, 500, 8, options);
    Eigen::MatrixXd basis = svd.matrixU().leftCols(k);
    FixBasisSigns(&basis);
    EXPECT_EQ(s->mean, mean);
    ASSERT_EQ(s->k(), k);
    ASSERT_EQ(s->eigenvalues.size(), eigenvalues.size());
    // The selected (polished) eigenvalues to 1e-12 relative, the rest (from the
    // Gram matrix) to 1e-13 of the largest; the basis to 1e-9 per entry (its
    // last vector's gap to the next is 1e-4 of the largest eigenvalue here).
    for (int i = 0; i < eigenvalues.size(); ++i)
      EXPECT_NEAR(s->eigenvalues(i), eigenvalues(i), (i < k ? 1e-12 * eigenvalues(i) : 0) + 1e-13 * eigenvalues(0))
          << i;
    EXPECT_LT((s->basis - basis).cwiseAbs().maxCoeff(), 1e-9);
  }
}

// FitPca with max_rank (the randomized route at D = 2000, the Gram route at
// D = 40) on data whose covariance is known exactly: 5 modes with eigenvalues
// 1, 0.25, 0.04, 0.01, 0.0025 along known directions plus a tail of 1e-6 in 55
// more; the sample mean and scatter are exact by construction (the
// coefficients are orthonormal columns orthogonal to the ones vector).
TEST(SubspaceTest, TruncatedFitRecoversAKnownCovariance) {
  for (const int d : {40, 2000}) {
    SCOPED_TRACE(testing::Message() << "D = " << d);
    const int m = 3000, r = std::min(d, 60);
    auto orthonormal = [](Eigen::MatrixXd g) {
      return Eigen::MatrixXd(Eigen::HouseholderQR<Eigen::MatrixXd>(g).householderQ() *
                             Eigen::MatrixXd::Identity(g.rows(), g.cols()));
    };
    Eigen::MatrixXd g(d, r), h(m, r + 1);
    for (Eigen::Index i = 0; i < g.size(); ++i) g.data()[i] = GaussianAt(31, i);
    h.col(0).setOnes();
    for (Eigen::Index i = m; i < h.size(); ++i) h.data()[i] = GaussianAt(32, i);
    const Eigen::MatrixXd q = orthonormal(g), v = orthonormal(h).rightCols(r);
    Eigen::VectorXd lambda = Eigen::VectorXd::Constant(r, 1e-6);
    lambda.head(5) << 1, 0.25, 0.04, 0.01, 0.0025;
    Eigen::VectorXd mean(d);
    for (int i = 0; i < d; ++i) mean(i) = GaussianAt(33, i);
    Eigen::MatrixXd data = q * (lambda * (m - 1.0)).cwiseSqrt().asDiagonal() * v.transpose();
    data.colwise() += mean;
    PcaOptions options{1.0, 0, 0, 5};
    options.max_rank = 10;
    auto s = FitPca(data, options);
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    ASSERT_EQ(s->k(), 5);
    ASSERT_EQ(s->eigenvalues.size(), 10);  // only the leading max_rank
    EXPECT_LT((s->mean - mean).cwiseAbs().maxCoeff(), 1e-14);
    for (int i = 0; i < 5; ++i) EXPECT_NEAR(s->eigenvalues(i), lambda(i), 1e-13 * lambda(i)) << i;
    for (int i = 5; i < 10; ++i) EXPECT_NEAR(s->eigenvalues(i), 1e-6, 1e-12) << i;
    const Eigen::MatrixXd e = q.leftCols(5);
    const double sine = Eigen::JacobiSVD<Eigen::MatrixXd>(s->basis - e * (e.transpose() * s->basis)).singularValues()(0);
    EXPECT_LT(sine, 1e-13);
  }
}

// The rule on a spectrum known by hand, including a total larger than the
// listed eigenvalues (a discarded tail, as IncrementalPca with max_rank has).
TEST(SubspaceTest, SelectPcaRankByHand) {
  Eigen::VectorXd ev(5);
  ev << 50, 30, 15, 4, 1;  // sum 100
  EXPECT_EQ(SelectPcaRank(ev, 100, 1000, 10, {0.5, 0, 0, 0}), 1);
  EXPECT_EQ(SelectPcaRank(ev, 100, 1000, 10, {0.8, 0, 0, 0}), 2);  // exactly 0.8: met
  EXPECT_EQ(SelectPcaRank(ev, 100, 1000, 10, {0.96, 0, 0, 0}), 4);
  EXPECT_EQ(SelectPcaRank(ev, 100, 1000, 10, {1.0, 0, 0, 0}), 5);
  EXPECT_EQ(SelectPcaRank(ev, 100, 1000, 10, {0.96, 0, 0, 2}), 2);
  // With a tail of 100 outside the list, theta = 0.4 needs 2 components
  // (50 / 200 < 0.4 <= 80 / 200) and theta = 0.99 cannot be met: all 5.
  EXPECT_EQ(SelectPcaRank(ev, 200, 1000, 10, {0.4, 0, 0, 0}), 2);
  EXPECT_EQ(SelectPcaRank(ev, 200, 1000, 10, {0.99, 0, 0, 0}), 5);
  // Residual floor: per-point mean square of the discarded part is
  // discarded * (M - 1) / M / (D / 2); with M = 5 (all min(D, M) = 5
  // eigenvalues listed), D = 10 a floor of sqrt(0.24) allows discarding at
  // most 1.5: theta = 0.5 would stop at 1, the floor takes 4 (discarding 1).
  EXPECT_EQ(SelectPcaRank(ev, 100, 5, 10, {0.5, std::sqrt(0.24), 0, 0}), 4);
  // The noise guard: beyond theta's k = 1, the median of {30, 15, 4, 1} is 15,
  // x 0.1 = 1.5: the floor may add 30, 15 and 4 (> 1.5), not 1; x 1 = 15 stops
  // at 30.
  EXPECT_EQ(SelectPcaRank(ev, 100, 5, 10, {0.5, 1e-6, 0.1, 0}), 4);
  EXPECT_EQ(SelectPcaRank(ev, 100, 5, 10, {0.5, 1e-6, 1.0, 0}), 2);
  // A truncated list (IncrementalPca): only 3 of min(D, M) = 10 listed, total
  // 100 + 0.7. The 7 missing share 0.7 evenly (0.1 each), so the guard's
  // median of {30, 15, 0.1 x 7} is 0.1, x 10 = 1: 30 and 15 are signal.
  // Without the missing ones the median of {30, 15} would be 30 (x 10: none).
  Eigen::VectorXd head(3);
  head << 55, 30, 15;
  EXPECT_EQ(SelectPcaRank(head, 100.7, 1001, 10, {0.5, 1e-6, 10.0, 0}), 3);
  EXPECT_EQ(SelectPcaRank(head, 100.7, 3, 10, {0.5, 1e-6, 10.0, 0}), 1);  // M = 3: all listed
}

TEST(SubspaceTest, ValidatePcaOptionsReasons) {
  EXPECT_TRUE(ValidatePcaOptions({}).ok());
  const Status theta = ValidatePcaOptions({0, 0, 0, 0});
  EXPECT_EQ(theta.code(), Code::kInvalidArgument);
  EXPECT_NE(theta.message().find("theta"), std::string::npos) << theta.message();
  EXPECT_NE(ValidatePcaOptions({0.9, 0, 0, -1}).message().find("max_k"), std::string::npos);
  EXPECT_NE(ValidatePcaOptions({0.9, -1, 0, 0}).message().find("max_residual_rms"), std::string::npos);
  EXPECT_FALSE(ValidatePcaOptions({0.9, std::nan(""), 0, 0}).ok());
}

}  // namespace
}  // namespace nrmc
