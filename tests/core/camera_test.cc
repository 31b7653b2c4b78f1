// Geometry: projection, normalised coordinates, eq. 2 view mapping, SE(3) twist integration.
#include "core/camera.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

namespace nrmc {
namespace {

Eigen::Matrix3Xd SomePoints() {
  Eigen::Matrix3Xd p(3, 6);
  p << -0.1, 0.1, 0.1, -0.1, 0.03, -0.05,  //
      -0.1, -0.1, 0.1, 0.1, 0.02, 0.07,    //
      1.0, 1.05, 0.95, 1.1, 1.2, 0.9;
  return p;
}

TEST(CameraTest, ProjectionAgreesWithOpenCv) {
  Intrinsics k{812.5, 790.25, 331.0, 236.5, 640, 480};
  const Pose T = MakePose({0.1, -0.2, 0.05}, {0.02, -0.03, 0.1});
  const Eigen::Matrix3Xd p_w = SomePoints();
  auto ours = ProjectPixels(k, T, p_w);
  ASSERT_TRUE(ours.ok()) << ours.status().ToString();

  std::vector<cv::Point3d> object;
  for (Eigen::Index i = 0; i < p_w.cols(); ++i) object.emplace_back(p_w(0, i), p_w(1, i), p_w(2, i));
  const Eigen::AngleAxisd aa(T.linear());
  const Eigen::Vector3d rv = aa.axis() * aa.angle();
  cv::Mat rvec = (cv::Mat_<double>(3, 1) << rv.x(), rv.y(), rv.z());
  cv::Mat tvec = (cv::Mat_<double>(3, 1) << T.translation().x(), T.translation().y(), T.translation().z());
  cv::Mat kmat = (cv::Mat_<double>(3, 3) << k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
  std::vector<cv::Point2d> theirs;
  cv::projectPoints(object, rvec, tvec, kmat, cv::Mat(), theirs);
  for (size_t i = 0; i < theirs.size(); ++i) {
    EXPECT_NEAR((*ours)(0, i), theirs[i].x, 1e-9) << "point " << i;
    EXPECT_NEAR((*ours)(1, i), theirs[i].y, 1e-9) << "point " << i;
  }
}

TEST(CameraTest, NormalisedCoordinatesRoundTrip) {
  const Intrinsics k{800, 780, 320, 240, 640, 480};
  Eigen::Matrix2Xd px(2, 3);
  px << 0, 320, 639.5, 0, 240, 479.25;
  const Eigen::Matrix2Xd xy = PixelsToNormalized(k, px);
  EXPECT_NEAR(xy(0, 0), -320.0 / 800, 1e-15);
  EXPECT_NEAR(xy(1, 0), -240.0 / 780, 1e-15);
  EXPECT_LT((NormalizedToPixels(k, xy) - px).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(CameraTest, ViewMappingRoundTripsWithExactDepths) {
  const Intrinsics k_cur{800, 800, 320, 240, 640, 480}, k_ref{760, 770, 310, 250, 640, 480};
  const Pose T_ref = MakePose({0.05, 0.02, -0.03}, {0.0, 0.01, 0.0});
  const Pose T_cur = MakePose({-0.2, 0.3, 0.15}, {0.15, -0.08, 0.2});
  const Eigen::Matrix3Xd p_w = SomePoints();
  const Eigen::Matrix2Xd px_cur = *ProjectPixels(k_cur, T_cur, p_w);
  const Eigen::VectorXd z_cur = ToCamera(T_cur, p_w).row(2).transpose();

  Eigen::VectorXd z_ref;
  auto px_ref = MapViewPixels(px_cur, z_cur, k_cur, T_cur, k_ref, T_ref, &z_ref);
  ASSERT_TRUE(px_ref.ok()) << px_ref.status().ToString();
  // Agrees with projecting the truth into the reference camera...
  EXPECT_LT((*px_ref - *ProjectPixels(k_ref, T_ref, p_w)).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((z_ref - ToCamera(T_ref, p_w).row(2).transpose()).cwiseAbs().maxCoeff(), 1e-12);
  // ...and maps back to where it came from.
  auto back = MapViewPixels(*px_ref, z_ref, k_ref, T_ref, k_cur, T_cur);
  ASSERT_TRUE(back.ok());
  EXPECT_LT((*back - px_cur).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(CameraTest, ViewMappingRejectsBadInput) {
  const Pose I = Pose::Identity();
  Eigen::Matrix2Xd xy = Eigen::Matrix2Xd::Zero(2, 3);
  EXPECT_FALSE(MapView(xy, Eigen::VectorXd::Ones(2), I, I).ok());  // sizes
  Eigen::VectorXd z = Eigen::VectorXd::Ones(3);
  z(1) = -1;
  auto behind = MapView(xy, z, I, I);
  ASSERT_FALSE(behind.ok());
  EXPECT_NE(behind.status().message().find("depth of point 1"), std::string::npos) << behind.status().message();
  xy(0, 2) = std::nan("");
  auto nan = MapView(xy, Eigen::VectorXd::Ones(3), I, I);
  ASSERT_FALSE(nan.ok());
  EXPECT_NE(nan.status().message().find("non-finite"), std::string::npos);
  // A target camera that sees the point from behind.
  const Pose flipped = MakePose({0, M_PI, 0}, {0, 0, 0});
  EXPECT_FALSE(MapView(Eigen::Matrix2Xd::Zero(2, 3), Eigen::VectorXd::Ones(3), I, flipped).ok());
}

TEST(CameraTest, ProjectionRejectsPointsBehindAndBadIntrinsics) {
  Eigen::Matrix3Xd p = SomePoints();
  p(2, 4) = -0.5;
  auto r = ProjectPixels(Intrinsics{}, Pose::Identity(), p);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("point 4 is behind the camera"), std::string::npos);
  Intrinsics bad;
  bad.fx = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(ProjectPixels(bad, Pose::Identity(), SomePoints()).ok());
}

TEST(CameraTest, ExpTwistMatchesFineEulerIntegration) {
  Vector6d v;
  v << 0.3, -0.2, 0.5, 0.4, -0.7, 0.25;
  const double dt = 0.5;
  Pose euler = Pose::Identity();  // T_wc, integrated in many small body-frame steps
  const int steps = 200000;
  for (int i = 0; i < steps; ++i) {
    Pose step = Pose::Identity();
    const Eigen::Vector3d w = v.tail<3>() * dt / steps;
    step.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
    step.translation() = v.head<3>() * dt / steps;
    euler = euler * step;
  }
  const Pose exact = ExpTwist(v, dt);
  EXPECT_LT((exact.matrix() - euler.matrix()).cwiseAbs().maxCoeff(), 1e-5);
  // Small-angle branch agrees with the closed form at the switch-over.
  Vector6d tiny = v * 1e-7;
  const Pose a = ExpTwist(tiny, 1.0);
  EXPECT_LT((a.translation() - tiny.head<3>()).norm(), 1e-13);
}

TEST(CameraTest, IntegrateTwistMovesTheCameraInItsOwnFrame) {
  // Moving forward (+z in the camera frame) brings a point ahead closer.
  const Pose T = MakePose({0, 0.5, 0}, {0.1, 0, 0});
  Vector6d v = Vector6d::Zero();
  v(2) = 0.2;
  const Pose T2 = IntegrateTwist(T, v, 1.0);
  const Eigen::Vector3d c1 = T.inverse().translation(), c2 = T2.inverse().translation();
  const Eigen::Vector3d forward_w = T.linear().transpose() * Eigen::Vector3d::UnitZ();
  EXPECT_LT((c2 - c1 - 0.2 * forward_w).norm(), 1e-12);
}

TEST(CameraTest, FlattenUnflatten) {
  Eigen::Matrix2Xd p(2, 3);
  p << 1, 2, 3, 4, 5, 6;
  const Eigen::VectorXd a = Flatten(p);
  EXPECT_EQ(a(0), 1);
  EXPECT_EQ(a(1), 4);
  EXPECT_EQ(a(2), 2);
  EXPECT_EQ(Unflatten(a), p);
}

}  // namespace
}  // namespace nrmc
