#include "core/depth.h"

#include <cmath>
#include <string>

#include "core/random.h"

namespace nrmc {

Result<DepthEstimator> DepthEstimator::Make(const DepthConfig& config, Eigen::Matrix3Xd model_points_w) {
  if (config.source != "model" && config.source != "sensor")
    return Status::InvalidArgument("depth.source '" + config.source + "' is unknown (known: model, sensor)");
  if (!(config.relative_error >= 0 && config.relative_error < 0.9))
    return Status::InvalidArgument("depth.relative_error = " + std::to_string(config.relative_error) +
                                   " is out of range (0 <= e < 0.9)");
  if (model_points_w.cols() == 0) return Status::InvalidArgument("depth: empty 3-D model");
  NRMC_RETURN_IF_ERROR(CheckFinite(model_points_w, "depth model points"));
  DepthEstimator d(config, std::move(model_points_w));
  d.bias_.resize(d.model_.cols());
  for (Eigen::Index i = 0; i < d.bias_.size(); ++i)
    d.bias_(i) = config.relative_error * GaussianAt(config.seed, static_cast<uint64_t>(i));
  return d;
}

Result<Eigen::VectorXd> DepthEstimator::Depths(const Pose& T_cw, const Eigen::Matrix3Xd& true_points_w,
                                               uint64_t frame) const {
  const bool sensor = config_.source == "sensor";
  const Eigen::Matrix3Xd& points = sensor ? true_points_w : model_;
  if (points.cols() != model_.cols())
    return Status::InvalidArgument("depth: " + std::to_string(points.cols()) + " points, the model has " +
                                   std::to_string(model_.cols()));
  Eigen::VectorXd z = ToCamera(T_cw, points).row(2).transpose();
  for (Eigen::Index i = 0; i < z.size(); ++i) {
    if (!std::isfinite(z(i)) || z(i) <= 0)
      return Status::InvalidArgument("depth: point " + std::to_string(i) + " is behind the camera");
    const double e = sensor ? config_.relative_error *
                                  GaussianAt(config_.seed + 1, frame * static_cast<uint64_t>(z.size()) + i)
                            : bias_(i);
    z(i) *= std::max(1.0 + e, 0.05);
  }
  return z;
}

}  // namespace nrmc
