#include "core/camera.h"

#include <cmath>
#include <string>

#include "core/random.h"

namespace nrmc {

Eigen::Matrix3d Intrinsics::K() const {
  Eigen::Matrix3d k;
  k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return k;
}

Status Intrinsics::Validate() const {
  if (!std::isfinite(fx) || !std::isfinite(fy) || fx <= 0 || fy <= 0)
    return Status::InvalidArgument("intrinsics: focal lengths must be finite and > 0 (fx=" +
                                   std::to_string(fx) + ", fy=" + std::to_string(fy) + ")");
  if (!std::isfinite(cx) || !std::isfinite(cy))
    return Status::InvalidArgument("intrinsics: principal point must be finite");
  if (width <= 0 || height <= 0)
    return Status::InvalidArgument("intrinsics: image size must be > 0 (" + std::to_string(width) +
                                   "x" + std::to_string(height) + ")");
  return Status::Ok();
}

Intrinsics PerturbedIntrinsics(const Intrinsics& k, double relative_error, uint64_t seed) {
  Intrinsics e = k;
  e.fx *= 1 + relative_error * GaussianAt(seed, 0);
  e.fy *= 1 + relative_error * GaussianAt(seed, 1);
  e.cx *= 1 + relative_error * GaussianAt(seed, 2);
  e.cy *= 1 + relative_error * GaussianAt(seed, 3);
  return e;
}

Pose MakePose(const Eigen::Vector3d& rotation_vector, const Eigen::Vector3d& translation) {
  Pose pose = Pose::Identity();
  const double angle = rotation_vector.norm();
  if (angle > 0) pose.linear() = Eigen::AngleAxisd(angle, rotation_vector / angle).toRotationMatrix();
  pose.translation() = translation;
  return pose;
}

Status CheckFinite(const Eigen::Ref<const Eigen::MatrixXd>& m, const char* what) {
  if (m.allFinite()) return Status::Ok();  // vectorised; the loop below only to name the entry
  for (Eigen::Index j = 0; j < m.cols(); ++j)
    for (Eigen::Index i = 0; i < m.rows(); ++i)
      if (!std::isfinite(m(i, j)))
        return Status::InvalidArgument(std::string(what) + ": non-finite value at column " +
                                       std::to_string(j) + ", row " + std::to_string(i));
  return Status::Ok();
}

Eigen::Matrix3Xd ToCamera(const Pose& T_cw, const Eigen::Matrix3Xd& points_w) {
  return (T_cw.linear() * points_w).colwise() + T_cw.translation();
}

Result<Eigen::Matrix2Xd> ProjectNormalized(const Eigen::Matrix3Xd& points_c, double min_depth) {
  NRMC_RETURN_IF_ERROR(CheckFinite(points_c, "points"));
  Eigen::Matrix2Xd xy(2, points_c.cols());
  for (Eigen::Index i = 0; i < points_c.cols(); ++i) {
    const double z = points_c(2, i);
    if (z <= min_depth)
      return Status::InvalidArgument("point " + std::to_string(i) + " is behind the camera (Z=" +
                                     std::to_string(z) + ")");
    xy.col(i) = points_c.col(i).head<2>() / z;
  }
  return xy;
}

Result<Eigen::Matrix2Xd> ProjectPixels(const Intrinsics& k, const Pose& T_cw,
                                       const Eigen::Matrix3Xd& points_w) {
  NRMC_RETURN_IF_ERROR(k.Validate());
  NRMC_ASSIGN_OR_RETURN(Eigen::Matrix2Xd xy, ProjectNormalized(ToCamera(T_cw, points_w)));
  return NormalizedToPixels(k, xy);
}

Eigen::Matrix2Xd PixelsToNormalized(const Intrinsics& k, const Eigen::Matrix2Xd& px) {
  Eigen::Matrix2Xd xy(2, px.cols());
  xy.row(0) = (px.row(0).array() - k.cx) / k.fx;
  xy.row(1) = (px.row(1).array() - k.cy) / k.fy;
  return xy;
}

Eigen::Matrix2Xd NormalizedToPixels(const Intrinsics& k, const Eigen::Matrix2Xd& xy) {
  Eigen::Matrix2Xd px(2, xy.cols());
  px.row(0) = xy.row(0).array() * k.fx + k.cx;
  px.row(1) = xy.row(1).array() * k.fy + k.cy;
  return px;
}

Result<Eigen::Matrix3Xd> BackProject(const Eigen::Matrix2Xd& xy, const Eigen::VectorXd& depth) {
  if (xy.cols() != depth.size())
    return Status::InvalidArgument("back-projection: " + std::to_string(xy.cols()) + " points but " +
                                   std::to_string(depth.size()) + " depths");
  NRMC_RETURN_IF_ERROR(CheckFinite(xy, "back-projection points"));
  Eigen::Matrix3Xd p(3, xy.cols());
  for (Eigen::Index i = 0; i < xy.cols(); ++i) {
    if (!std::isfinite(depth(i)) || depth(i) <= 0)
      return Status::InvalidArgument("back-projection: depth of point " + std::to_string(i) +
                                     " must be finite and > 0 (got " + std::to_string(depth(i)) + ")");
    p.col(i) << xy(0, i) * depth(i), xy(1, i) * depth(i), depth(i);
  }
  return p;
}

Result<Eigen::Matrix2Xd> MapView(const Eigen::Matrix2Xd& xy_from, const Eigen::VectorXd& depth_from,
                                 const Pose& T_from, const Pose& T_to, Eigen::VectorXd* depth_to) {
  NRMC_ASSIGN_OR_RETURN(Eigen::Matrix3Xd p_from, BackProject(xy_from, depth_from));
  const Pose T_to_from = T_to * T_from.inverse();
  const Eigen::Matrix3Xd p_to = ToCamera(T_to_from, p_from);
  auto xy_to = ProjectNormalized(p_to);
  if (!xy_to.ok()) return xy_to.status().WithContext("view mapping");
  if (depth_to != nullptr) *depth_to = p_to.row(2).transpose();
  return xy_to;
}

Result<Eigen::Matrix2Xd> MapViewPixels(const Eigen::Matrix2Xd& px_from, const Eigen::VectorXd& depth_from,
                                       const Intrinsics& k_from, const Pose& T_from,
                                       const Intrinsics& k_to, const Pose& T_to,
                                       Eigen::VectorXd* depth_to) {
  NRMC_RETURN_IF_ERROR(k_from.Validate().WithContext("source camera"));
  NRMC_RETURN_IF_ERROR(k_to.Validate().WithContext("target camera"));
  NRMC_ASSIGN_OR_RETURN(Eigen::Matrix2Xd xy,
                        MapView(PixelsToNormalized(k_from, px_from), depth_from, T_from, T_to, depth_to));
  return NormalizedToPixels(k_to, xy);
}

namespace {
Eigen::Matrix3d Hat(const Eigen::Vector3d& w) {
  Eigen::Matrix3d m;
  m << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
  return m;
}
}  // namespace

Pose ExpTwist(const Vector6d& twist, double dt) {
  const Eigen::Vector3d v = twist.head<3>() * dt;
  const Eigen::Vector3d w = twist.tail<3>() * dt;
  const double theta = w.norm();
  const Eigen::Matrix3d W = Hat(w);
  double a, b;  // (1 - cos)/theta^2 and (theta - sin)/theta^3, by series near 0
  if (theta < 1e-5) {
    a = 0.5 - theta * theta / 24.0;
    b = 1.0 / 6.0 - theta * theta / 120.0;
  } else {
    a = (1.0 - std::cos(theta)) / (theta * theta);
    b = (theta - std::sin(theta)) / (theta * theta * theta);
  }
  const double s = theta < 1e-5 ? 1.0 - theta * theta / 6.0 : std::sin(theta) / theta;
  Pose motion = Pose::Identity();
  motion.linear() = Eigen::Matrix3d::Identity() + s * W + a * W * W;
  motion.translation() = (Eigen::Matrix3d::Identity() + a * W + b * W * W) * v;
  return motion;
}

Pose IntegrateTwist(const Pose& T_cw, const Vector6d& twist, double dt) {
  // T_wc' = T_wc * M  =>  T_cw' = M^-1 * T_cw.
  return ExpTwist(twist, dt).inverse() * T_cw;
}

Eigen::VectorXd Flatten(const Eigen::Matrix2Xd& points) {
  return Eigen::Map<const Eigen::VectorXd>(points.data(), points.size());
}

Eigen::Matrix2Xd Unflatten(const Eigen::VectorXd& a) {
  return Eigen::Map<const Eigen::Matrix2Xd>(a.data(), 2, a.size() / 2);
}

}  // namespace nrmc
