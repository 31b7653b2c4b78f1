// Visual servoing: interaction matrix, pseudo-inverse, control law, modes, bad input.
#include "core/control.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace nrmc {
namespace {

Eigen::Matrix3Xd Square(double half, double z) {
  Eigen::Matrix3Xd p(3, 4);
  p << -half, half, half, -half, -half, -half, half, half, z, z, z, z;
  return p;
}

TEST(ControlTest, InteractionMatrixMatchesNumericalDerivative) {
  Eigen::Matrix3Xd p_c(3, 5);
  p_c << -0.1, 0.12, 0.09, -0.11, 0.02, -0.1, -0.08, 0.1, 0.13, 0.01, 1.0, 1.2, 0.9, 1.1, 1.4;
  const Eigen::Matrix2Xd xy = *ProjectNormalized(p_c);
  const Eigen::VectorXd z = p_c.row(2).transpose();
  auto l = InteractionMatrix(xy, z);
  ASSERT_TRUE(l.ok()) << l.status().ToString();
  // d s / d V_j: move the camera by exp(h e_j), re-project, central difference.
  const double h = 1e-6;
  for (int j = 0; j < 6; ++j) {
    Vector6d e = Vector6d::Zero();
    e(j) = 1;
    const Pose plus = IntegrateTwist(Pose::Identity(), e, h), minus = IntegrateTwist(Pose::Identity(), e, -h);
    const Eigen::VectorXd numeric =
        (Flatten(*ProjectNormalized(ToCamera(plus, p_c))) - Flatten(*ProjectNormalized(ToCamera(minus, p_c)))) /
        (2 * h);
    const double rel = (numeric - l->col(j)).norm() / l->col(j).norm();
    EXPECT_LT(rel, 1e-6) << "column " << j;
  }
}

TEST(ControlTest, DampedPseudoInverseOfFullRankMatrixIsTheInverse) {
  Eigen::MatrixXd m = Eigen::MatrixXd::Random(8, 6);
  auto pinv = DampedPseudoInverse(m, 0.0);
  ASSERT_TRUE(pinv.ok());
  EXPECT_LT((*pinv * m - Eigen::MatrixXd::Identity(6, 6)).norm(), 1e-10);
  Eigen::MatrixXd rank2 = Eigen::MatrixXd::Random(8, 2) * Eigen::MatrixXd::Random(2, 6);
  EXPECT_FALSE(DampedPseudoInverse(rank2, 1e-6, 1e-9, 6).ok());
}

// ViSP's four-point example: start at t = (0.1, 0.2, 2) with rotation, target
// square at Z = 1 straight ahead; feedback alone converges exponentially.
TEST(ControlTest, FeedbackConvergesMonotonicallyOnStaticTarget) {
  const Eigen::Matrix3Xd target_o = Square(0.1, 0.0);
  const Pose desired = MakePose({0, 0, 0}, {0, 0, 1.0});
  Pose T = MakePose(Eigen::Vector3d(10, 20, 30) * M_PI / 180.0, {0.1, 0.2, 2.0});
  const Eigen::Matrix2Xd xy_d = *ProjectNormalized(ToCamera(desired, target_o));
  ControlOptions options;
  options.mode = ControlMode::kFeedback;
  options.gain = 1.0;
  const double dt = 0.02;
  double previous = std::numeric_limits<double>::infinity(), e2 = previous;
  int iterations = 0;
  for (; iterations < 5000; ++iterations) {
    const Eigen::Matrix3Xd p_c = ToCamera(T, target_o);
    auto xy = ProjectNormalized(p_c);
    ASSERT_TRUE(xy.ok());
    auto out = ComputeTwist({*xy, xy_d, p_c.row(2).transpose(), {}}, options);
    ASSERT_TRUE(out.ok()) << out.status().ToString();
    e2 = out->error_norm * out->error_norm;
    ASSERT_LE(e2, previous * (1 + 1e-12)) << "error grew at iteration " << iterations;
    previous = e2;
    if (e2 < 1e-4) break;
    T = IntegrateTwist(T, out->twist, dt);
  }
  std::cout << "feedback reached |e|^2 = " << e2 << " after " << iterations << " iterations\n";
  EXPECT_LT(e2, 1e-4);
}

// Sign convention: with the feed-forward alone (no error) and the true object
// motion, the features must not move.
TEST(ControlTest, FeedforwardAloneHoldsFeaturesOfMovingObject) {
  Eigen::Matrix3Xd p = Square(0.1, 1.0);
  Eigen::Vector3d v_obj(0.05, -0.02, 0.03), w_obj(0.1, -0.2, 0.3);  // rigid object twist (camera frame)
  Pose T = Pose::Identity();
  const Eigen::Matrix2Xd xy0 = *ProjectNormalized(p);
  ControlOptions options;
  options.mode = ControlMode::kOracle;
  options.gain = 0.0;
  const double dt = 1e-3;
  for (int step = 0; step < 200; ++step) {
    const Eigen::Matrix3Xd p_c = ToCamera(T, p);
    const Eigen::Matrix2Xd xy = *ProjectNormalized(p_c);
    // Object velocity in the world = camera frame at start (T rotates slowly).
    Eigen::Matrix3Xd vel(3, 4);
    for (int i = 0; i < 4; ++i) vel.col(i) = v_obj + w_obj.cross(p.col(i));
    const Eigen::Matrix3Xd vel_c = T.linear() * vel;
    Eigen::VectorXd ff(8);
    for (int i = 0; i < 4; ++i) {
      const double z = p_c(2, i);
      ff(2 * i) = (vel_c(0, i) - xy(0, i) * vel_c(2, i)) / z;
      ff(2 * i + 1) = (vel_c(1, i) - xy(1, i) * vel_c(2, i)) / z;
    }
    auto out = ComputeTwist({xy, xy0, p_c.row(2).transpose(), ff}, options);
    ASSERT_TRUE(out.ok());
    // Move object and camera over dt (midpoint-free Euler; error is O(dt)).
    for (int i = 0; i < 4; ++i) p.col(i) += vel.col(i) * dt;
    T = IntegrateTwist(T, out->twist, dt);
  }
  const Eigen::Matrix2Xd xy_end = *ProjectNormalized(ToCamera(T, p));
  EXPECT_LT((xy_end - xy0).cwiseAbs().maxCoeff(), 2e-4);  // vs ~0.1 of drift without it
  // And the opposite sign would double the motion: check the twist is not zero.
}

TEST(ControlTest, PassiveIsZeroAndFeedbackIgnoresFeedforward) {
  const Eigen::Matrix2Xd xy = *ProjectNormalized(Square(0.1, 1.0));
  Eigen::Matrix2Xd xy_d = xy;
  xy_d(0, 0) += 0.01;
  ControlOptions o;
  o.mode = ControlMode::kPassive;
  auto passive = ComputeTwist({xy, xy_d, Eigen::VectorXd::Ones(4), {}}, o);
  ASSERT_TRUE(passive.ok());
  EXPECT_EQ(passive->twist, Vector6d::Zero());
  o.mode = ControlMode::kFeedback;
  auto a = ComputeTwist({xy, xy_d, Eigen::VectorXd::Ones(4), {}}, o);
  auto b = ComputeTwist({xy, xy_d, Eigen::VectorXd::Ones(4), Eigen::VectorXd::Ones(8)}, o);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->twist, b->twist);
  EXPECT_GT(a->twist.norm(), 0);
  o.mode = ControlMode::kPredictive;
  auto missing = ComputeTwist({xy, xy_d, Eigen::VectorXd::Ones(4), {}}, o);
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("feed-forward"), std::string::npos);
}

TEST(ControlTest, VelocityLimitsKeepTheDirection) {
  Vector6d v;
  v << 3, 0, 4, 0, 0, 1;
  bool limited = false;
  const Vector6d out = LimitTwist(v, 1.0, 10.0, &limited);
  EXPECT_TRUE(limited);
  EXPECT_NEAR(out.head<3>().norm(), 1.0, 1e-12);
  EXPECT_NEAR(out(5), 0.2, 1e-12);
  EXPECT_EQ(LimitTwist(v, 10, 10, &limited), v);
  EXPECT_FALSE(limited);
}

// The safety envelope (docs/design.md, "Safety envelope"): whatever LimitTwist
// gives passes; faster or non-finite twists are refused with the value.
TEST(ControlTest, TwistEnvelopeAdmitsLimitedTwistsOnly) {
  Vector6d v;
  v << 3, 0, 4, 0.3, 0, 0.4;
  EXPECT_TRUE(CheckTwistEnvelope(LimitTwist(v, 2.0, 4.0), 2.0, 4.0).ok());
  EXPECT_TRUE(CheckTwistEnvelope(LimitTwist(v * 1e6, 2.0, 4.0), 2.0, 4.0).ok());
  EXPECT_TRUE(CheckTwistEnvelope(Vector6d::Zero(), 2.0, 4.0).ok());
  const Status fast = CheckTwistEnvelope(v, 2.0, 4.0);  // |v| 5
  ASSERT_FALSE(fast.ok());
  EXPECT_NE(fast.message().find("|v| 5 m/s exceeds the limit 2 m/s"), std::string::npos) << fast.message();
  Vector6d spin = Vector6d::Zero();
  spin(4) = 4.5;
  const Status spinning = CheckTwistEnvelope(spin, 2.0, 4.0);
  ASSERT_FALSE(spinning.ok());
  EXPECT_NE(spinning.message().find("|w| 4.5 rad/s exceeds the limit 4 rad/s"), std::string::npos);
  spin(4) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(CheckTwistEnvelope(spin, 2.0, 4.0).message().find("not finite"), std::string::npos);
}

TEST(ControlTest, BadInputGivesClearErrors) {
  const Eigen::Matrix2Xd xy = *ProjectNormalized(Square(0.1, 1.0));
  const Eigen::VectorXd z = Eigen::VectorXd::Ones(4);
  auto expect_error = [](const Result<Eigen::MatrixXd>& r, const std::string& text) {
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.status().message().find(text), std::string::npos) << r.status().message();
  };
  expect_error(InteractionMatrix(xy, Eigen::VectorXd::Ones(3)), "4 points but 3 depths");
  expect_error(InteractionMatrix(xy.leftCols(2), Eigen::VectorXd::Ones(2)), "at least 3 points");
  Eigen::Matrix2Xd line(2, 4);
  line << 0, 0.1, 0.2, 0.3, 0, 0.05, 0.1, 0.15;
  expect_error(InteractionMatrix(line, z), "collinear");
  Eigen::VectorXd behind = z;
  behind(2) = -1;
  expect_error(InteractionMatrix(xy, behind), "point 2 has depth");
  Eigen::Matrix2Xd nan = xy;
  nan(1, 3) = std::numeric_limits<double>::infinity();
  expect_error(InteractionMatrix(nan, z), "non-finite");
  ControlOptions o;
  o.mode = ControlMode::kFeedback;
  o.gain = std::nan("");
  EXPECT_FALSE(ComputeTwist({xy, xy, z, {}}, o).ok());
  EXPECT_FALSE(ParseControlMode("adaptive").ok());
  EXPECT_EQ(*ParseControlMode("oracle"), ControlMode::kOracle);
}

}  // namespace
}  // namespace nrmc
