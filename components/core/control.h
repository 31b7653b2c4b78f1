// Image-based visual servoing for motion canceling (docs/design.md, "Control"; the paper's eqs. 3-5).
//
// Interaction matrix of point features (unit focal length, depth Z):
//   [-1/Z, 0, x/Z, x y, -(1+x^2), y ; 0, -1/Z, y/Z, 1+y^2, -x y, -x].
// Control law (camera twist in the camera frame):
//   V = -lambda L+ (s - s_d) - L+ s_obj'
// with s_obj' the feature velocity the object will cause (predicted from the
// manifold, or true for the oracle). With the feed-forward alone and perfect
// prediction the features do not move: s' = L V + s_obj' = 0. L+ is a damped
// pseudo-inverse; the twist is scaled to respect velocity limits. Pure
// functions; thread-compatible.
#pragma once

#include <string>

#include <Eigen/Core>

#include "core/camera.h"
#include "core/status.h"

namespace nrmc {

enum class ControlMode { kPassive, kFeedback, kPredictive, kOracle };

// "passive" | "feedback" | "predictive" | "oracle".
Result<ControlMode> ParseControlMode(const std::string& name);
const char* ControlModeName(ControlMode mode);

// Checks a set of image points (normalised coordinates) for servoing: finite,
// at least 3, not collinear.
Status CheckServoPoints(const Eigen::Matrix2Xd& xy);

// Stacked 2N x 6 interaction matrix. Errors: size mismatch, < 3 points,
// non-finite values, non-positive depth (behind the camera), collinear points.
Result<Eigen::MatrixXd> InteractionMatrix(const Eigen::Matrix2Xd& xy, const Eigen::VectorXd& depth);

// Damped pseudo-inverse V diag(s / (s^2 + mu^2)) U^T, mu = damping * s_max;
// singular values below rank_tolerance * s_max count as zero. Errors: empty
// or non-finite input, rank below min_rank.
Result<Eigen::MatrixXd> DampedPseudoInverse(const Eigen::MatrixXd& m, double damping = 1e-6,
                                            double rank_tolerance = 1e-9, int min_rank = 0);

struct ControlOptions {
  ControlMode mode = ControlMode::kPredictive;
  double gain = 10.0;               // lambda, 1/s
  double max_linear_mps = 2.0;      // |v| limit
  double max_angular_radps = 4.0;   // |w| limit
  double damping = 1e-6;            // pseudo-inverse damping, relative to s_max
};

Status ValidateControlOptions(const ControlOptions& options);

struct ControlInput {
  Eigen::Matrix2Xd xy;           // current features, normalised
  Eigen::Matrix2Xd xy_desired;   // s_d
  Eigen::VectorXd depth;         // estimated depths of the current features
  Eigen::VectorXd feedforward;   // 2N: s_obj' (normalised units per second); empty = none
  // With a loop delay the twist acts later than s was seen; the error is
  // taken where the features will be by then (a Smith predictor):
  // e = s - s_d + L * committed + object_lead, with `committed` the camera
  // motion already commanded but not executed (sum of in-flight twists x dt)
  // and `object_lead` (2N, empty = none) the object's predicted feature
  // displacement over the same interval.
  Vector6d committed = Vector6d::Zero();
  Eigen::VectorXd object_lead = Eigen::VectorXd();
};

struct ControlOutput {
  Vector6d twist = Vector6d::Zero();
  double error_norm = 0;  // ||s - s_d||
  bool limited = false;   // the twist was scaled down to the limits
};

// The control law for the given mode (passive gives V = 0; feedback ignores
// the feed-forward; predictive and oracle require it).
Result<ControlOutput> ComputeTwist(const ControlInput& input, const ControlOptions& options);

// Scales the twist as a whole (keeping its direction) so |v| and |w| respect the limits.
Vector6d LimitTwist(const Vector6d& twist, double max_linear, double max_angular, bool* limited = nullptr);

// The safety envelope (docs/design.md, "Safety envelope"): an error naming the
// value when the twist is not finite or faster than the limits. LimitTwist's
// output always passes (a relative tolerance of 1e-9 for its rounding).
Status CheckTwistEnvelope(const Vector6d& twist, double max_linear, double max_angular);

}  // namespace nrmc
