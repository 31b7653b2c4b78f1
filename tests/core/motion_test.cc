// Motion models: exact derivatives, reproducibility, the throbbing SNR, bad
// parameters, and a motion that changes mid-run.
#include "core/motion.h"

#include <cmath>

#include <Eigen/SVD>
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

// The change used below: +50 % amplitude, -20 % frequency from t = 3 s over 1.5 s.
MotionConfig Changed(const std::string& kind) {
  MotionConfig m;
  m.kind = kind;
  m.noise_rate_hz = 50;
  m.change.at_s = 3.0;
  m.change.transition_s = 1.5;
  m.change.amplitude_scale = 1.5;
  m.change.frequency_scale = 0.8;
  return m;
}

// tau(t) after the transition, derived independently: the clock gains
// (1 - f) T_tr / 2 less than 1 s/s during the transition, then runs at f.
double WarpedTimeAfter(const MotionChange& c, double t) {
  return c.at_s + c.transition_s * (1 + c.frequency_scale) / 2 + c.frequency_scale * (t - c.at_s - c.transition_s);
}

TEST_P(MotionKindTest, ChangeLeavesTheMotionUntouchedBeforeItStarts) {
  MotionConfig base_config;
  base_config.kind = GetParam();
  base_config.noise_rate_hz = 50;
  MotionConfig changed_config = Changed(GetParam());
  changed_config.change.new_mode_amplitude = 0.1;
  auto base = MakeMotion(base_config, ObjectConfig{});
  auto changed = MakeMotion(changed_config, ObjectConfig{});
  ASSERT_TRUE(base.ok() && changed.ok()) << changed.status().ToString();
  EXPECT_EQ((*changed)->kind(), GetParam());
  EXPECT_EQ((*changed)->NominalPeriod(), (*base)->NominalPeriod());
  EXPECT_EQ((*changed)->rest_shape(), (*base)->rest_shape());
  for (double t : {0.0, 0.5, 1.234, 2.999, 3.0}) {
    EXPECT_EQ((*changed)->Points(t), (*base)->Points(t)) << "t=" << t;
    EXPECT_EQ((*changed)->Velocities(t), (*base)->Velocities(t)) << "t=" << t;
  }
  EXPECT_GT(((*changed)->Points(6.0) - (*base)->Points(6.0)).norm(), 1e-3);
}

TEST_P(MotionKindTest, ChangedVelocityIsTheTimeDerivativeThroughTheTransition) {
  MotionConfig m = Changed(GetParam());
  m.change.new_mode_amplitude = 0.1;
  auto motion = MakeMotion(m, ObjectConfig{});
  ASSERT_TRUE(motion.ok()) << motion.status().ToString();
  const double h = 1e-6;
  // Before, at the start of, inside (including its middle) and after the transition.
  for (double t : {1.01, 3.0 + 1e-4, 3.13, 3.75, 4.2, 4.5 - 1e-4, 4.5 + 1e-4, 5.37, 9.11}) {
    const Eigen::Matrix3Xd numeric = ((*motion)->Points(t + h) - (*motion)->Points(t - h)) / (2 * h);
    const Eigen::Matrix3Xd analytic = (*motion)->Velocities(t);
    EXPECT_LT((numeric - analytic).norm(), 1e-6 * std::max(1.0, analytic.norm())) << m.kind << " at t=" << t;
  }
}

TEST(MotionChangeTest, AfterTheTransitionTheSwayIsScaledAndSlower) {
  const MotionConfig m = Changed("oscillatory");
  auto base = MakeMotion(MotionConfig{}, ObjectConfig{});
  auto changed = MakeMotion(m, ObjectConfig{});
  ASSERT_TRUE(base.ok() && changed.ok());
  const Eigen::Matrix3Xd& rest = (*base)->rest_shape();
  const double period = (*base)->NominalPeriod() / m.change.frequency_scale;
  EXPECT_DOUBLE_EQ(period, 2.5);
  for (double t : {4.5, 5.1, 6.77, 8.0, 13.3}) {
    const double tau = WarpedTimeAfter(m.change, t);
    const Eigen::Matrix3Xd expected = rest + 1.5 * ((*base)->Points(tau) - rest);
    EXPECT_LT(((*changed)->Points(t) - expected).norm(), 1e-12) << "t=" << t;
    // Periodic with the new period T0 / frequency_scale, also in velocity.
    EXPECT_LT(((*changed)->Points(t + period) - (*changed)->Points(t)).norm(), 1e-12) << "t=" << t;
    EXPECT_LT(((*changed)->Velocities(t + 3 * period) - (*changed)->Velocities(t)).norm(), 1e-11) << "t=" << t;
    // ... and not with the old one.
    EXPECT_GT(((*changed)->Points(t + 2.0) - (*changed)->Points(t)).norm(), 1e-3) << "t=" << t;
  }
  // The clock is continuous and its rate goes smoothly from 1 to 0.8 (C1):
  // the velocity is continuous across both ends of the transition.
  for (double edge : {3.0, 4.5}) {
    const double e = 1e-7;
    EXPECT_LT(((*changed)->Points(edge + e) - (*changed)->Points(edge - e)).norm(), 1e-6);
    EXPECT_LT(((*changed)->Velocities(edge + e) - (*changed)->Velocities(edge - e)).norm(), 1e-5);
  }
}

// Significant principal components (relative eigenvalue > 1e-9) of the 3-D
// points sampled over one period starting at t0.
int SignificantComponents(const MotionModel& motion, double t0, double period) {
  const int n = 400;
  Eigen::MatrixXd data(3 * motion.size(), n);
  for (int j = 0; j < n; ++j) {
    const Eigen::Matrix3Xd p = motion.Points(t0 + period * j / n);
    data.col(j) = Eigen::Map<const Eigen::VectorXd>(p.data(), p.size());
  }
  const Eigen::MatrixXd centred = data.colwise() - data.rowwise().mean();
  const Eigen::VectorXd sigma = Eigen::JacobiSVD<Eigen::MatrixXd>(centred).singularValues();
  int k = 0;
  while (k < sigma.size() && sigma(k) * sigma(k) > 1e-9 * sigma(0) * sigma(0)) ++k;
  return k;
}

TEST(MotionChangeTest, NewModeAddsAComponent) {
  MotionConfig m = Changed("oscillatory");
  auto plain = MakeMotion(m, ObjectConfig{});
  m.change.new_mode_amplitude = 0.05;
  auto breathing = MakeMotion(m, ObjectConfig{});
  ASSERT_TRUE(plain.ok() && breathing.ok());
  // A sway spans sin(theta) K arm and (1 - cos theta) K^2 arm: two components.
  EXPECT_EQ(SignificantComponents(**plain, 0.0, 2.0), 2);
  EXPECT_EQ(SignificantComponents(**plain, 6.0, 2.5), 2);
  EXPECT_EQ(SignificantComponents(**breathing, 0.0, 2.0), 2);
  EXPECT_EQ(SignificantComponents(**breathing, 6.0, 2.5), 3);
  // The breathing is about the centroid, with the relative scale asked for, in
  // quadrature: at the sway's zero crossing (tau a multiple of T0) the shape is
  // the rest shape scaled by 1 + b about its centroid.
  const double t = 4.5 + (8.0 - WarpedTimeAfter(m.change, 4.5)) / 0.8;  // tau(t) = 8 = 4 T0
  ASSERT_NEAR(WarpedTimeAfter(m.change, t), 8.0, 1e-12);
  const Eigen::Matrix3Xd& rest = (*breathing)->rest_shape();
  const Eigen::Vector3d centroid = rest.rowwise().mean();
  const Eigen::Matrix3Xd expected = (1.05 * (rest.colwise() - centroid)).colwise() + centroid;
  EXPECT_LT(((*breathing)->Points(t) - expected).norm(), 1e-12);
}

TEST(MotionChangeTest, StepChangeWithoutTransition) {
  MotionConfig m = Changed("throbbing");
  m.change.transition_s = 0;
  auto motion = MakeMotion(m, ObjectConfig{});
  ASSERT_TRUE(motion.ok()) << motion.status().ToString();
  const double h = 1e-6;
  for (double t : {3.001, 4.31}) {  // tau off the 50 Hz noise grid
    const Eigen::Matrix3Xd numeric = ((*motion)->Points(t + h) - (*motion)->Points(t - h)) / (2 * h);
    EXPECT_LT((numeric - (*motion)->Velocities(t)).norm(), 1e-6 * std::max(1.0, numeric.norm()));
  }
}

TEST(MotionChangeTest, BadChangeParametersNameTheField) {
  struct Case {
    const char* field;
    void (*set)(MotionChange*);
  };
  const Case cases[] = {
      {"change.at_s", [](MotionChange* c) { c->at_s = std::nan(""); }},
      {"change.at_s", [](MotionChange* c) { c->at_s = INFINITY; }},
      {"change.transition_s", [](MotionChange* c) { c->transition_s = -0.5; }},
      {"change.amplitude_scale", [](MotionChange* c) { c->amplitude_scale = 0; }},
      {"change.amplitude_scale", [](MotionChange* c) { c->amplitude_scale = -2; }},
      {"change.frequency_scale", [](MotionChange* c) { c->frequency_scale = 0; }},
      {"change.frequency_scale", [](MotionChange* c) { c->frequency_scale = std::nan(""); }},
      {"change.new_mode_amplitude", [](MotionChange* c) { c->new_mode_amplitude = -0.1; }},
      {"change.new_mode_amplitude", [](MotionChange* c) { c->new_mode_amplitude = 1.0; }},
  };
  for (const Case& c : cases) {
    MotionConfig m = Changed("oscillatory");
    c.set(&m.change);
    auto motion = MakeMotion(m, ObjectConfig{});
    ASSERT_FALSE(motion.ok()) << c.field;
    EXPECT_NE(motion.status().message().find(std::string("motion.") + c.field + " = "), std::string::npos)
        << motion.status().message();
  }
  MotionConfig valid = Changed("oscillatory");
  valid.change.transition_s = 0;
  valid.change.new_mode_amplitude = 0.99;
  EXPECT_TRUE(MakeMotion(valid, ObjectConfig{}).ok());
}

}  // namespace
}  // namespace nrmc
