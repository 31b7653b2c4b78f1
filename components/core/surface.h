// A textured deforming surface, the camera simulator's TEXTURED render mode
// (docs/design.md, "Textured surface").
//
// The object's square as a mesh: a grid of (cells + 1)^2 vertices whose rest
// positions are moved by the configured motion model (core/motion, the same
// model as the object's points, built on the dense grid), textured with a
// procedural albedo (value noise at several scales, random discs and checks:
// corners at several scales; seeded, no files), Gouraud-shaded (Lambert from a
// light direction, normals of the deformed mesh, an optional specular
// highlight whose light circles), rendered with the TRUE camera by a
// rasteriser of its own (z-buffer; texture and shading by barycentric
// interpolation in the image), with optional motion blur (the mean of renders
// at sub-frame times over the exposure) and sensor noise. Deterministic per
// (options, time, pose, noise seed). Immutable after Make; Render is const
// and thread-compatible.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/camera.h"
#include "core/motion.h"
#include "core/render.h"
#include "core/status.h"

namespace nrmc {

class SurfaceRenderer {
 public:
  // Errors: bad render or surface options, bad object or motion, bad camera.
  static Result<std::unique_ptr<SurfaceRenderer>> Make(const RenderOptions& render, const ObjectConfig& object,
                                                       const MotionConfig& motion, const Intrinsics& true_camera);

  // The image (mono8) of the surface at time t seen from T_cw with the true
  // camera: the mean over surface.blur_samples renders at t - exposure / 2
  // ... t + exposure / 2 (one render at t when 1), then noise_sigma.
  Result<cv::Mat> Render(const Pose& T_cw, double t, uint64_t noise_seed) const;

  // The rest positions (world, 3 x n) of the surface points seen at pixels
  // `px` at time t from T_cw (the front-most triangle under each pixel; its
  // barycentric coordinates applied to the rest triangle). Errors: a pixel
  // where the surface is not seen.
  Result<Eigen::Matrix3Xd> RestPointsAt(const Pose& T_cw, double t, const std::vector<Eigen::Vector2d>& px) const;

  // The mesh's rest vertices (3 x (cells + 1)^2) and its motion.
  const MotionModel& mesh_motion() const { return *mesh_; }
  // The albedo texture over the square, CV_32FC1 in [0, 1] (row: y, column: x).
  const cv::Mat& texture() const { return texture_; }

 private:
  SurfaceRenderer() = default;
  struct Projected;
  Result<Projected> Project(const Pose& T_cw, double t) const;
  void Rasterise(const Projected& p, cv::Mat* acc) const;

  RenderOptions options_;
  Intrinsics camera_;
  std::unique_ptr<MotionModel> mesh_;
  int side_ = 0;  // vertices per side
  Eigen::Matrix2Xd texcoord_;  // per vertex, texels
  cv::Mat texture_;
};

// The procedural albedo, side x side texels in [0, 1] (CV_32FC1). Exposed for tests.
cv::Mat MakeSurfaceTexture(int side, uint64_t seed);

}  // namespace nrmc
