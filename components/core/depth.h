// Depth of the tracked features in the current camera, for the view mapping
// (eq. 2) and the interaction matrix.
//
// Two sources, each with a configurable relative error:
//  - "model": a partial 3-D model (the object's mean shape, world frame) seen
//    from the known camera pose; the error is a fixed per-point bias
//    Z (1 + e_i), e_i ~ N(0, sigma), drawn once (a wrong model stays wrong).
//  - "sensor": a simulated depth sensor measuring the true depth with fresh
//    per-frame noise Z (1 + e_{i,k}).
// Thread-compatible (const methods).
#pragma once

#include <cstdint>
#include <string>

#include <Eigen/Core>

#include "core/camera.h"
#include "core/status.h"

namespace nrmc {

struct DepthConfig {
  std::string source = "model";  // model | sensor
  double relative_error = 0.0;   // sigma of the relative error
  uint64_t seed = 7;
};

class DepthEstimator {
 public:
  // Errors: unknown source, negative or >= 0.9 relative error, empty or
  // non-finite model.
  static Result<DepthEstimator> Make(const DepthConfig& config, Eigen::Matrix3Xd model_points_w);

  // Depths of the N features in the camera T_cw at frame `frame`. The sensor
  // needs the true points (world frame); the model ignores them. Errors:
  // sizes, a point behind the camera.
  Result<Eigen::VectorXd> Depths(const Pose& T_cw, const Eigen::Matrix3Xd& true_points_w, uint64_t frame) const;

  const DepthConfig& config() const { return config_; }

 private:
  DepthEstimator(DepthConfig config, Eigen::Matrix3Xd model) : config_(std::move(config)), model_(std::move(model)) {}
  DepthConfig config_;
  Eigen::Matrix3Xd model_;
  Eigen::VectorXd bias_;
};

}  // namespace nrmc
