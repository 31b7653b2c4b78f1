// Rendering point features as anti-aliased blobs into an 8-bit gray image.
//
// The camera simulator's image: each feature is a smooth blob centred on its
// sub-pixel projection, on a uniform background, with optional Gaussian
// gray-level noise and optional Gaussian blur. Deterministic for a noise seed.
// Thread-compatible (pure functions).
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/status.h"

namespace nrmc {

// The TEXTURED mode's surface (core/surface.h; docs/design.md, "Textured surface").
struct SurfaceOptions {
  int mesh_cells = 59;          // grid cells per side: (cells + 1)^2 vertices
  int texture_px = 256;         // texels per side of the square's albedo
  uint64_t texture_seed = 1;
  double ambient = 0.3;         // shade = ambient + diffuse max(0, n.l)
  double diffuse = 0.7;
  double specular = 0;          // gray levels at the highlight's peak (0: none)
  double shininess = 30;        // Blinn-Phong exponent
  double light_circle_hz = 0.2; // the light's direction circles at this rate (the highlight moves)
  int blur_samples = 1;         // motion blur: renders averaged over the exposure (1: none)
  double exposure_s = 0.01;     // the exposure the blur spans (centred on the frame's time)
};

struct RenderOptions {
  enum class Mode { kBlobs, kTextured };
  Mode mode = Mode::kBlobs;
  SurfaceOptions surface;        // kTextured
  int width = 640;
  int height = 480;
  double blob_radius_px = 3.0;   // radius of the blob (see render.cc for the profile)
  double background = 20.0;      // gray level of the background
  double peak = 220.0;           // gray level at a blob's centre (before noise)
  double noise_sigma = 0.0;      // std-dev of additive Gaussian gray-level noise
  double blur_sigma_px = 0.0;    // Gaussian blur applied after drawing (0 = none)
};

// Renders blobs centred at `centers_px` (pixel coordinates, u right, v down,
// pixel centres at integer coordinates). Points outside the image are skipped.
// Errors: non-finite centre, non-positive size/radius, negative noise/blur.
Result<cv::Mat> RenderBlobs(const std::vector<Eigen::Vector2d>& centers_px,
                            const RenderOptions& options, uint64_t noise_seed);

// Adds N(0, sigma^2) per pixel to a CV_32FC1 image, deterministic for the
// seed (the sensor noise of every render mode).
void AddImageNoise(double sigma, uint64_t seed, cv::Mat* acc);

namespace internal {
// The reference pipeline over the whole frame (float image, blur, noise,
// conversion). RenderBlobs takes a sparse path without blur and noise that
// must give the identical image; this is what it is tested against.
Result<cv::Mat> RenderBlobsFullFrame(const std::vector<Eigen::Vector2d>& centers_px, const RenderOptions& options,
                                     uint64_t noise_seed);
}  // namespace internal

}  // namespace nrmc
