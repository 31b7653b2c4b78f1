// Pinhole camera geometry: intrinsics, poses, projection, the view mapping of
// the paper's eq. 2, and SE(3) integration of a camera twist.
//
// Conventions (docs/design.md, "Conventions"; binding): a pose T_cw maps world to camera,
// P_c = R P_w + t. Pixels (u right, v down); normalised coordinates
// x = (u - cx)/fx, y = (v - cy)/fy. Point sets are Matrix2Xd / Matrix3Xd with
// one column per point. Twists are (v, w) in the camera frame, integrated as
// T_wc <- T_wc * exp([V]^ dt) (ViSP's wMc = wMc * expMap(v, dt)).
// All functions are pure and thread-compatible.
#pragma once

#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/status.h"

namespace nrmc {

using Pose = Eigen::Isometry3d;            // T_cw unless a name says otherwise
using Vector6d = Eigen::Matrix<double, 6, 1>;  // twist (vx, vy, vz, wx, wy, wz)

struct Intrinsics {
  double fx = 800.0, fy = 800.0, cx = 320.0, cy = 240.0;
  int width = 640, height = 480;

  Eigen::Matrix3d K() const;
  // Errors: non-finite or non-positive focal lengths, non-finite centre, bad size.
  Status Validate() const;
};

// K with each of fx, fy, cx, cy scaled by (1 + e), e ~ N(0, relative_error),
// drawn from `seed`: a miscalibrated camera matrix for robustness studies.
Intrinsics PerturbedIntrinsics(const Intrinsics& k, double relative_error, uint64_t seed);

// Pose from a rotation (angle-axis, radians) and translation; a convenience for
// building T_cw in configurations and tests.
Pose MakePose(const Eigen::Vector3d& rotation_vector, const Eigen::Vector3d& translation);

// Checks that every entry of a matrix is finite; names `what` in the error.
Status CheckFinite(const Eigen::Ref<const Eigen::MatrixXd>& m, const char* what);

// Camera-frame points P_c = T_cw P_w.
Eigen::Matrix3Xd ToCamera(const Pose& T_cw, const Eigen::Matrix3Xd& points_w);

// Normalised coordinates of camera-frame points. Errors: a point with Z <= min_depth
// (behind or at the camera), non-finite input.
Result<Eigen::Matrix2Xd> ProjectNormalized(const Eigen::Matrix3Xd& points_c, double min_depth = 1e-6);

// Pixel coordinates of world points seen by a camera (K, T_cw).
Result<Eigen::Matrix2Xd> ProjectPixels(const Intrinsics& k, const Pose& T_cw,
                                       const Eigen::Matrix3Xd& points_w);

Eigen::Matrix2Xd PixelsToNormalized(const Intrinsics& k, const Eigen::Matrix2Xd& px);
Eigen::Matrix2Xd NormalizedToPixels(const Intrinsics& k, const Eigen::Matrix2Xd& xy);

// Back-projects normalised coordinates with depths Z (camera frame): P = Z [x y 1].
// Errors: size mismatch, non-finite or non-positive depth.
Result<Eigen::Matrix3Xd> BackProject(const Eigen::Matrix2Xd& xy, const Eigen::VectorXd& depth);

// The view mapping (eq. 2) in normalised coordinates: points seen at `xy_from`
// with depths `depth_from` by a camera at T_from are re-imaged by a camera at
// T_to: P_to = T_to T_from^-1 (Z K^-1 p). Intrinsics do not enter in normalised
// coordinates; use MapViewPixels for the pixel form. Writes the depths in the
// target camera to `depth_to` when non-null. Errors: sizes, non-finite values,
// non-positive depths, a mapped point behind the target camera.
Result<Eigen::Matrix2Xd> MapView(const Eigen::Matrix2Xd& xy_from, const Eigen::VectorXd& depth_from,
                                 const Pose& T_from, const Pose& T_to,
                                 Eigen::VectorXd* depth_to = nullptr);

// Eq. 2 in pixels with each camera's own intrinsics: p_to = pi(K_to T_to T_from^-1 Z K_from^-1 p).
Result<Eigen::Matrix2Xd> MapViewPixels(const Eigen::Matrix2Xd& px_from, const Eigen::VectorXd& depth_from,
                                       const Intrinsics& k_from, const Pose& T_from,
                                       const Intrinsics& k_to, const Pose& T_to,
                                       Eigen::VectorXd* depth_to = nullptr);

// exp of a twist: the rigid motion of the camera frame after moving with
// constant body twist V for dt (closed-form Rodrigues with the SE(3) left Jacobian).
Pose ExpTwist(const Vector6d& twist, double dt);

// Integrates a camera-frame twist: T_wc <- T_wc exp(V dt), returned as the new T_cw.
Pose IntegrateTwist(const Pose& T_cw, const Vector6d& twist, double dt);

// Appearance vector (x1, y1, x2, y2, ...) of a 2 x N point set and back.
Eigen::VectorXd Flatten(const Eigen::Matrix2Xd& points);
Eigen::Matrix2Xd Unflatten(const Eigen::VectorXd& a);

}  // namespace nrmc
