// PCA: analytic cases, the theta criterion, the paper's k <= 3 for oscillatory motion, bad input.
#include "core/subspace.h"

#include <cmath>

#include <gtest/gtest.h>

#include "core/camera.h"
#include "core/motion.h"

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

}  // namespace
}  // namespace nrmc
