#include "core/control.h"

#include <cmath>
#include <cstdio>
#include <string>

#include <Eigen/SVD>

namespace nrmc {

Result<ControlMode> ParseControlMode(const std::string& name) {
  if (name == "passive") return ControlMode::kPassive;
  if (name == "feedback") return ControlMode::kFeedback;
  if (name == "predictive") return ControlMode::kPredictive;
  if (name == "oracle") return ControlMode::kOracle;
  return Status::InvalidArgument("control mode '" + name +
                                 "' is unknown (known: passive, feedback, predictive, oracle)");
}

const char* ControlModeName(ControlMode mode) {
  switch (mode) {
    case ControlMode::kPassive: return "passive";
    case ControlMode::kFeedback: return "feedback";
    case ControlMode::kPredictive: return "predictive";
    case ControlMode::kOracle: return "oracle";
  }
  return "unknown";
}

Status CheckServoPoints(const Eigen::Matrix2Xd& xy) {
  if (xy.cols() < 3)
    return Status::InvalidArgument("servo: at least 3 points are needed (got " + std::to_string(xy.cols()) + ")");
  NRMC_RETURN_IF_ERROR(CheckFinite(xy, "servo points"));
  const Eigen::Matrix2Xd centred = xy.colwise() - xy.rowwise().mean();
  const Eigen::Vector2d sv = Eigen::JacobiSVD<Eigen::MatrixXd>(centred).singularValues();
  if (!(sv(1) > 1e-9 * std::max(sv(0), 1e-12)))
    return Status::InvalidArgument("servo: the points are collinear (spread " + std::to_string(sv(1)) +
                                   " across the line), the interaction matrix is singular");
  return Status::Ok();
}

Result<Eigen::MatrixXd> InteractionMatrix(const Eigen::Matrix2Xd& xy, const Eigen::VectorXd& depth) {
  if (xy.cols() != depth.size())
    return Status::InvalidArgument("interaction matrix: " + std::to_string(xy.cols()) + " points but " +
                                   std::to_string(depth.size()) + " depths");
  NRMC_RETURN_IF_ERROR(CheckServoPoints(xy));
  Eigen::MatrixXd l(2 * xy.cols(), 6);
  for (Eigen::Index i = 0; i < xy.cols(); ++i) {
    const double x = xy(0, i), y = xy(1, i), z = depth(i);
    if (!std::isfinite(z) || z <= 0)
      return Status::InvalidArgument("interaction matrix: point " + std::to_string(i) +
                                     " has depth " + std::to_string(z) + " (behind the camera or invalid)");
    l.row(2 * i) << -1 / z, 0, x / z, x * y, -(1 + x * x), y;
    l.row(2 * i + 1) << 0, -1 / z, y / z, 1 + y * y, -x * y, -x;
  }
  return l;
}

Result<Eigen::MatrixXd> DampedPseudoInverse(const Eigen::MatrixXd& m, double damping, double rank_tolerance,
                                            int min_rank) {
  if (m.size() == 0) return Status::InvalidArgument("pseudo-inverse: empty matrix");
  NRMC_RETURN_IF_ERROR(CheckFinite(m, "pseudo-inverse input"));
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(m, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd s = svd.singularValues();
  const double s_max = s.size() > 0 ? s(0) : 0;
  const double mu2 = (damping * s_max) * (damping * s_max);
  Eigen::VectorXd inv = Eigen::VectorXd::Zero(s.size());
  int rank = 0;
  for (Eigen::Index i = 0; i < s.size(); ++i) {
    if (s(i) > rank_tolerance * s_max && s(i) > 0) {
      inv(i) = s(i) / (s(i) * s(i) + mu2);
      ++rank;
    }
  }
  if (rank < min_rank)
    return Status::FailedPrecondition("pseudo-inverse: rank " + std::to_string(rank) + " < " +
                                      std::to_string(min_rank) + " (degenerate configuration)");
  return Eigen::MatrixXd(svd.matrixV() * inv.asDiagonal() * svd.matrixU().transpose());
}

Status ValidateControlOptions(const ControlOptions& o) {
  if (!(o.gain >= 0) || !std::isfinite(o.gain)) return Status::InvalidArgument("control.gain must be finite and >= 0");
  if (!(o.max_linear_mps > 0) || !std::isfinite(o.max_linear_mps))
    return Status::InvalidArgument("control.max_linear_mps must be finite and > 0");
  if (!(o.max_angular_radps > 0) || !std::isfinite(o.max_angular_radps))
    return Status::InvalidArgument("control.max_angular_radps must be finite and > 0");
  if (!(o.damping >= 0 && o.damping < 1)) return Status::InvalidArgument("control.damping must be in [0, 1)");
  return Status::Ok();
}

Vector6d LimitTwist(const Vector6d& twist, double max_linear, double max_angular, bool* limited) {
  const double v = twist.head<3>().norm(), w = twist.tail<3>().norm();
  double scale = 1.0;
  if (v > max_linear) scale = std::min(scale, max_linear / v);
  if (w > max_angular) scale = std::min(scale, max_angular / w);
  if (limited != nullptr) *limited = scale < 1.0;
  return twist * scale;
}

Status CheckTwistEnvelope(const Vector6d& twist, double max_linear, double max_angular) {
  if (!twist.allFinite()) return Status::InvalidArgument("twist: not finite");
  const double v = twist.head<3>().norm(), w = twist.tail<3>().norm();
  char what[160];
  if (v > max_linear * (1 + 1e-9)) {
    std::snprintf(what, sizeof(what), "twist: |v| %.6g m/s exceeds the limit %.6g m/s", v, max_linear);
    return Status::InvalidArgument(what);
  }
  if (w > max_angular * (1 + 1e-9)) {
    std::snprintf(what, sizeof(what), "twist: |w| %.6g rad/s exceeds the limit %.6g rad/s", w, max_angular);
    return Status::InvalidArgument(what);
  }
  return Status::Ok();
}

Result<ControlOutput> ComputeTwist(const ControlInput& in, const ControlOptions& options) {
  NRMC_RETURN_IF_ERROR(ValidateControlOptions(options));
  if (in.xy.cols() != in.xy_desired.cols())
    return Status::InvalidArgument("control: " + std::to_string(in.xy.cols()) + " current but " +
                                   std::to_string(in.xy_desired.cols()) + " desired features");
  NRMC_RETURN_IF_ERROR(CheckFinite(in.xy_desired, "control desired features"));
  NRMC_ASSIGN_OR_RETURN(Eigen::MatrixXd l, InteractionMatrix(in.xy, in.depth));
  ControlOutput out;
  NRMC_RETURN_IF_ERROR(CheckFinite(in.committed, "control committed motion"));
  Eigen::VectorXd error = Flatten(in.xy) - Flatten(in.xy_desired) + l * in.committed;
  if (in.object_lead.size() != 0) {
    if (in.object_lead.size() != error.size())
      return Status::InvalidArgument("control: object lead has " + std::to_string(in.object_lead.size()) +
                                     " entries, expected " + std::to_string(error.size()));
    NRMC_RETURN_IF_ERROR(CheckFinite(in.object_lead, "control object lead"));
    error += in.object_lead;
  }
  out.error_norm = (Flatten(in.xy) - Flatten(in.xy_desired)).norm();
  if (options.mode == ControlMode::kPassive) return out;
  const bool needs_feedforward = options.mode == ControlMode::kPredictive || options.mode == ControlMode::kOracle;
  if (needs_feedforward && in.feedforward.size() != error.size())
    return Status::InvalidArgument(std::string("control: mode ") + ControlModeName(options.mode) +
                                   " needs a feed-forward of " + std::to_string(error.size()) + " entries (got " +
                                   std::to_string(in.feedforward.size()) + ")");
  if (needs_feedforward) NRMC_RETURN_IF_ERROR(CheckFinite(in.feedforward, "control feed-forward"));
  NRMC_ASSIGN_OR_RETURN(Eigen::MatrixXd l_pinv, DampedPseudoInverse(l, options.damping, 1e-9, 6));
  Eigen::VectorXd rhs = -options.gain * error;
  if (needs_feedforward) rhs -= in.feedforward;
  out.twist = LimitTwist(l_pinv * rhs, options.max_linear_mps, options.max_angular_radps, &out.limited);
  return out;
}

}  // namespace nrmc
