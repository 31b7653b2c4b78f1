// Detecting blobs with sub-pixel centroids.
//
// Threshold above the background, connected components, then an intensity-
// weighted centroid of (I - background) over each component's neighbourhood.
// Thread-compatible (pure functions).
#pragma once

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/status.h"

namespace nrmc {

struct DetectOptions {
  double background = -1.0;  // gray level of the background; < 0: estimate (median)
  double threshold = 40.0;   // gray levels above background that count as blob
  int min_area_px = 3;       // smaller components are noise
  int max_area_px = 2000;    // larger components are rejected (merged blobs, glare)
};

struct Detection {
  Eigen::Vector2d center_px;  // sub-pixel centroid
  double mass = 0.0;          // sum of max(I - background, 0) over the centroid disc
  int area_px = 0;            // pixels above threshold
};

// Detects blobs in an 8-bit single-channel image. Errors: empty image, wrong
// type, bad options.
Result<std::vector<Detection>> DetectBlobs(const cv::Mat& image, const DetectOptions& options);

}  // namespace nrmc
