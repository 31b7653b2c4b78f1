// Motion models: exact derivatives, reproducibility, the throbbing SNR, bad parameters.
#include "core/motion.h"

#include <cmath>

#include <gtest/gtest.h>

namespace nrmc {
namespace {

class MotionKindTest : public ::testing::TestWithParam<std::string> {};

TEST_P(MotionKindTest, VelocityIsTheTimeDerivative) {
  MotionConfig m;
  m.kind = GetParam();
  m.noise_rate_hz = 50;  // throbbing: check inside a noise segment
  auto motion = MakeMotion(m, ObjectConfig{});
  ASSERT_TRUE(motion.ok()) << motion.status().ToString();
  const double h = 1e-6;
  for (double t : {0.013, 0.77, 1.91, 3.333, 7.05}) {
    const Eigen::Matrix3Xd numeric = ((*motion)->Points(t + h) - (*motion)->Points(t - h)) / (2 * h);
    const Eigen::Matrix3Xd analytic = (*motion)->Velocities(t);
    EXPECT_LT((numeric - analytic).norm(), 1e-6 * std::max(1.0, analytic.norm())) << m.kind << " at t=" << t;
  }
}

TEST_P(MotionKindTest, ReproducibleForASeedAndMoving) {
  MotionConfig m;
  m.kind = GetParam();
  m.seed = 42;
  auto a = MakeMotion(m, ObjectConfig{});
  auto b = MakeMotion(m, ObjectConfig{});
  ASSERT_TRUE(a.ok() && b.ok());
  // Sampling order does not matter: a pure function of t.
  (void)(*b)->Points(5.0);
  EXPECT_EQ((*a)->Points(1.234), (*b)->Points(1.234));
  EXPECT_GT(((*a)->Points(0.3) - (*a)->Points(0.0)).norm(), 1e-3);
  EXPECT_EQ((*a)->size(), 4);
}

INSTANTIATE_TEST_SUITE_P(AllKinds, MotionKindTest,
                         ::testing::Values("oscillatory", "throbbing", "cardiac", "nonrigid"));

TEST(MotionTest, OscillatorySwaysTwentyDegreesAboutThePivot) {
  MotionConfig m;
  auto motion = MakeMotion(m, ObjectConfig{});
  ASSERT_TRUE(motion.ok());
  const Eigen::Vector3d pivot = ObjectConfig{}.center_w + m.pivot_offset_m;
  // At t = T/4 the sway is at its extreme: the arm has turned by 20 degrees.
  const Eigen::Vector3d arm0 = (*motion)->Points(0).col(0) - pivot;
  const Eigen::Vector3d arm = (*motion)->Points(0.5).col(0) - pivot;
  EXPECT_NEAR(arm.norm(), arm0.norm(), 1e-12);
  const Eigen::Vector3d axis = m.axis_w.normalized();
  const Eigen::Vector3d a0 = arm0 - axis * axis.dot(arm0), a1 = arm - axis * axis.dot(arm);
  EXPECT_NEAR(std::acos(a0.normalized().dot(a1.normalized())) * 180 / M_PI, 20.0, 1e-9);
  EXPECT_DOUBLE_EQ((*motion)->NominalPeriod(), 2.0);
}

TEST(MotionTest, ThrobbingNoiseHasTheConfiguredSnr) {
  MotionConfig m;
  m.kind = "throbbing";
  m.snr_db = 10;
  m.noise_rate_hz = 100;
  ObjectConfig object;
  auto motion = MakeMotion(m, object);
  ASSERT_TRUE(motion.ok());
  // Scale from the first point's offset; separate signal and noise at the noise samples.
  const Eigen::Vector3d offset0 = (*motion)->rest_shape().col(0) - object.center_w;
  double signal = 0, noise = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const double t = i / m.noise_rate_hz;
    const double s = ((*motion)->Points(t).col(0) - object.center_w).x() / offset0.x();
    const double clean = 1 + m.scale_amplitude * std::sin(2 * M_PI * m.frequency_hz * t);
    signal += std::pow(clean - 1, 2);
    noise += std::pow(s - clean, 2);
  }
  const double snr_db = 10 * std::log10(signal / noise);
  std::cout << "measured throbbing SNR " << snr_db << " dB\n";
  EXPECT_NEAR(snr_db, 10.0, 0.2);
}

TEST(MotionTest, RestShapeIsTheSquareAndGridsScale) {
  auto square = MakeRestShape(ObjectConfig{});
  ASSERT_TRUE(square.ok());
  EXPECT_NEAR((square->col(0) - Eigen::Vector3d(-0.1, -0.1, 1)).norm(), 0, 1e-15);
  EXPECT_NEAR((square->col(3) - Eigen::Vector3d(0.1, 0.1, 1)).norm(), 0, 1e-15);
  ObjectConfig big;
  big.num_points = 1000;
  auto grid = MakeRestShape(big);
  ASSERT_TRUE(grid.ok());
  EXPECT_EQ(grid->cols(), 1000);
}

TEST(MotionTest, BadParametersNameTheField) {
  MotionConfig m;
  m.kind = "tumbling";
  auto unknown = MakeMotion(m, ObjectConfig{});
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.status().message().find("motion.kind 'tumbling'"), std::string::npos);
  m.kind = "oscillatory";
  m.frequency_hz = -1;
  auto negative = MakeMotion(m, ObjectConfig{});
  ASSERT_FALSE(negative.ok());
  EXPECT_NE(negative.status().message().find("frequency_hz"), std::string::npos);
  m.frequency_hz = std::nan("");
  EXPECT_FALSE(MakeMotion(m, ObjectConfig{}).ok());
  ObjectConfig two;
  two.num_points = 2;
  auto few = MakeMotion(MotionConfig{}, two);
  ASSERT_FALSE(few.ok());
  EXPECT_NE(few.status().message().find("at least 3 points"), std::string::npos);
}

TEST(MotionTest, MeanShapeOfSwayLiesInsideTheArc) {
  auto motion = MakeMotion(MotionConfig{}, ObjectConfig{});
  ASSERT_TRUE(motion.ok());
  const Eigen::Matrix3Xd mean = MeanShape(**motion, 0, 10);
  // Symmetric sway: the mean is the rest shape pulled slightly towards the pivot.
  EXPECT_LT((mean - (*motion)->rest_shape()).norm(), 0.05);
  EXPECT_GT((mean - (*motion)->rest_shape()).norm(), 1e-4);
}

}  // namespace
}  // namespace nrmc
