// Rendering point features as anti-aliased blobs into an 8-bit gray image.
//
// Blob profile: the isotropic Gaussian
//
//   f(u, v) = (peak - background) * exp(-((u - cu)^2 + (v - cv)^2) / (2 s^2)),
//   s = blob_radius_px / 2,
//
// averaged exactly over each pixel's unit square (separable, via erf). So
// blob_radius_px is the 2-sigma radius, where the continuous profile has fallen
// to exp(-2) = 13.5 % of its amplitude; the default 3 px gives s = 1.5 px.
//
// Why this profile: box-averaging a Gaussian and sampling it at the pixel
// centres keeps the intensity-weighted centroid exact except for aliasing
// terms of relative size exp(-2 pi^2 s^2) (~1e-19 at s = 1.5), so the
// detector can be checked against the true centres to well below 0.01 px;
// the remaining error is 8-bit quantisation. A flat-topped disc would alias.
//
// Pipeline: background + sum of blobs (float) -> optional Gaussian blur
// (optics) -> optional additive Gaussian noise (sensor) -> round and clamp to
// [0, 255], so overlapping blobs add and saturate at 255.
#include "core/render.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <string>

#include <opencv2/imgproc.hpp>

#include "core/random.h"

namespace nrmc {
namespace {

constexpr double kSigmaPerRadius = 0.5;  // s = blob_radius_px / 2
constexpr double kWindowSigmas = 5.0;    // tail beyond 5 s is < 1e-5 of the peak
constexpr int kMaxImageSide = 1 << 15;   // guards against absurd allocations
constexpr size_t kSparseMaxBlobs = 64;   // beyond, merging boxes costs more than the full frame

// Formats a value for an error message.
std::string Str(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

// Checks one option and names it with its value when it is bad.
Status Check(bool good, const char* field, double value, const char* rule) {
  if (good) return Status::Ok();
  return Status::InvalidArgument(std::string("RenderOptions.") + field + " must be " + rule +
                                 " (got " + Str(value) + ")");
}

// Rejects options that would give an empty, huge or NaN image.
Status ValidateOptions(const RenderOptions& o) {
  NRMC_RETURN_IF_ERROR(Check(o.width > 0 && o.width <= kMaxImageSide, "width", o.width, "in [1, 32768]"));
  NRMC_RETURN_IF_ERROR(Check(o.height > 0 && o.height <= kMaxImageSide, "height", o.height, "in [1, 32768]"));
  NRMC_RETURN_IF_ERROR(Check(std::isfinite(o.blob_radius_px) && o.blob_radius_px > 0, "blob_radius_px",
                             o.blob_radius_px, "finite and > 0"));
  NRMC_RETURN_IF_ERROR(Check(std::isfinite(o.background), "background", o.background, "finite"));
  NRMC_RETURN_IF_ERROR(Check(std::isfinite(o.peak), "peak", o.peak, "finite"));
  NRMC_RETURN_IF_ERROR(Check(std::isfinite(o.noise_sigma) && o.noise_sigma >= 0, "noise_sigma",
                             o.noise_sigma, "finite and >= 0"));
  return Check(std::isfinite(o.blur_sigma_px) && o.blur_sigma_px >= 0, "blur_sigma_px", o.blur_sigma_px,
               "finite and >= 0");
}

// Rejects non-finite centres, naming the first bad index.
Status ValidateCenters(const std::vector<Eigen::Vector2d>& centers) {
  for (size_t i = 0; i < centers.size(); ++i) {
    if (!centers[i].allFinite()) {
      return Status::InvalidArgument("centre " + std::to_string(i) + " is not finite (" +
                                     Str(centers[i].x()) + ", " + Str(centers[i].y()) + ")");
    }
  }
  return Status::Ok();
}

// Mean of exp(-(x - c)^2 / (2 s^2)) over the unit pixels centred at
// first, first + 1, ..., first + n - 1: the 1-D factor of the separable blob.
std::vector<float> PixelAverages(double c, double s, int first, int n) {
  const double k = 1.0 / (std::numbers::sqrt2 * s);
  const double scale = s * std::sqrt(std::numbers::pi / 2.0);
  std::vector<float> out(n);
  double lo = std::erf((first - 0.5 - c) * k);
  for (int i = 0; i < n; ++i) {
    const double hi = std::erf((first + i + 0.5 - c) * k);
    out[i] = static_cast<float>(scale * (hi - lo));
    lo = hi;
  }
  return out;
}

// The pixels blob `c` writes: its window of kWindowSigmas s (+1), clipped to the image.
cv::Rect BlobBox(const Eigen::Vector2d& c, double s, int width, int height) {
  const double half = kWindowSigmas * s + 1.0;
  const int u0 = std::max(0, static_cast<int>(std::floor(c.x() - half)));
  const int u1 = std::min(width - 1, static_cast<int>(std::ceil(c.x() + half)));
  const int v0 = std::max(0, static_cast<int>(std::floor(c.y() - half)));
  const int v1 = std::min(height - 1, static_cast<int>(std::ceil(c.y() + half)));
  return cv::Rect(u0, v0, u1 - u0 + 1, v1 - v0 + 1);
}

// Adds one blob inside its box only, so N blobs cost O(N s^2). `acc` covers
// the image pixels from `origin` on.
void AddBlob(const Eigen::Vector2d& c, double amplitude, double s, const cv::Rect& box, cv::Point origin,
             cv::Mat* acc) {
  const std::vector<float> wu = PixelAverages(c.x(), s, box.x, box.width);
  const std::vector<float> wv = PixelAverages(c.y(), s, box.y, box.height);
  for (int v = box.y; v < box.y + box.height; ++v) {
    float* row = acc->ptr<float>(v - origin.y) - origin.x;
    const float a = static_cast<float>(amplitude) * wv[v - box.y];
    for (int u = box.x; u < box.x + box.width; ++u) row[u] += a * wu[u - box.x];
  }
}

// Disjoint rectangles covering the boxes, each box inside exactly one: boxes
// are merged (as their bounding rectangle) while any two rectangles overlap.
// O(n^2) per pass: for the few blobs of the sparse path.
std::vector<cv::Rect> MergeOverlapping(std::vector<cv::Rect> rects) {
  for (bool merged = true; merged;) {
    merged = false;
    for (size_t i = 0; i < rects.size(); ++i)
      for (size_t j = i + 1; j < rects.size();)
        if ((rects[i] & rects[j]).area() > 0) {
          rects[i] |= rects[j];
          rects.erase(rects.begin() + static_cast<std::ptrdiff_t>(j));
          merged = true;
        } else {
          ++j;
        }
  }
  return rects;
}

// Adds N(0, sigma^2) per pixel from OpenCV's RNG (a fixed multiply-with-carry
// generator with a Ziggurat normal, so the same seed gives the same image on
// every platform, unlike std::normal_distribution), ~10x faster than hashing
// True if the centre lies on a pixel of the image (pixel centres are integers).
bool InsideImage(const Eigen::Vector2d& c, int width, int height) {
  return c.x() >= -0.5 && c.x() < width - 0.5 && c.y() >= -0.5 && c.y() < height - 0.5;
}

// The whole pipeline over the full frame (validated input).
cv::Mat FullFrame(const std::vector<Eigen::Vector2d>& centers_px, const RenderOptions& options, uint64_t noise_seed) {
  cv::Mat acc(options.height, options.width, CV_32FC1, cv::Scalar(options.background));
  const double s = kSigmaPerRadius * options.blob_radius_px;
  const double amplitude = options.peak - options.background;
  for (const Eigen::Vector2d& c : centers_px) {
    if (InsideImage(c, options.width, options.height))
      AddBlob(c, amplitude, s, BlobBox(c, s, options.width, options.height), cv::Point(0, 0), &acc);
  }
  if (options.blur_sigma_px > 0) {
    cv::GaussianBlur(acc, acc, cv::Size(0, 0), options.blur_sigma_px, options.blur_sigma_px,
                     cv::BORDER_REPLICATE);
  }
  if (options.noise_sigma > 0) AddImageNoise(options.noise_sigma, noise_seed, &acc);
  cv::Mat image;
  acc.convertTo(image, CV_8UC1);  // rounds to nearest and saturates to [0, 255]
  return image;
}

}  // namespace

// OpenCV's RNG: a fixed multiply-with-carry generator with a Ziggurat normal,
// so the same seed gives the same image on every platform, unlike
// std::normal_distribution; ~10x faster than hashing per pixel (noise covers
// the whole image every frame).
void AddImageNoise(double sigma, uint64_t seed, cv::Mat* acc) {
  cv::Mat noise(acc->size(), CV_32F);
  cv::RNG rng(Mix64(seed) | 1u);  // cv::RNG maps a zero state to a fixed one
  rng.fill(noise, cv::RNG::NORMAL, 0.0, sigma);
  *acc += noise;
}

Result<cv::Mat> RenderBlobs(const std::vector<Eigen::Vector2d>& centers_px,
                            const RenderOptions& options, uint64_t noise_seed) {
  NRMC_RETURN_IF_ERROR(ValidateOptions(options));
  NRMC_RETURN_IF_ERROR(ValidateCenters(centers_px));
  if (options.blur_sigma_px != 0 || options.noise_sigma != 0 || centers_px.size() > kSparseMaxBlobs)
    return FullFrame(centers_px, options, noise_seed);
  // Sparse: outside the blobs' boxes every pixel is the background, so only
  // the boxes (merged where they overlap) are accumulated in float; each
  // pixel sees the same additions in the same order as in FullFrame, so the
  // image is identical (tests/core/render_test.cc). The full-image float fill
  // and conversion were 60 % of camera-sim's time at 1 kHz (perf).
  const double s = kSigmaPerRadius * options.blob_radius_px;
  const double amplitude = options.peak - options.background;
  std::vector<Eigen::Vector2d> inside;
  std::vector<cv::Rect> boxes;
  for (const Eigen::Vector2d& c : centers_px)
    if (InsideImage(c, options.width, options.height)) {
      inside.push_back(c);
      boxes.push_back(BlobBox(c, s, options.width, options.height));
    }
  // The background pixel as convertTo makes it from the float image (round, saturate).
  const uint8_t background = cv::saturate_cast<uint8_t>(static_cast<float>(options.background));
  cv::Mat image(options.height, options.width, CV_8UC1, cv::Scalar(background));
  for (const cv::Rect& r : MergeOverlapping(boxes)) {
    cv::Mat acc(r.height, r.width, CV_32FC1, cv::Scalar(options.background));
    for (size_t i = 0; i < inside.size(); ++i)
      if ((boxes[i] & r).area() > 0) AddBlob(inside[i], amplitude, s, boxes[i], r.tl(), &acc);
    cv::Mat roi = image(r);
    acc.convertTo(roi, CV_8UC1);
  }
  return image;
}

namespace internal {
Result<cv::Mat> RenderBlobsFullFrame(const std::vector<Eigen::Vector2d>& centers_px, const RenderOptions& options,
                                     uint64_t noise_seed) {
  NRMC_RETURN_IF_ERROR(ValidateOptions(options));
  NRMC_RETURN_IF_ERROR(ValidateCenters(centers_px));
  return FullFrame(centers_px, options, noise_seed);
}
}  // namespace internal

}  // namespace nrmc
