// Tests for DetectBlobs: sub-pixel accuracy on rendered blobs (noise-free,
// with gray-level noise, with blur), background estimation, area rejection
// and input validation. All blobs use the default radius of 3 px (Gaussian,
// sigma 1.5 px; see render.cc).
#include "core/detect.h"

#include <cmath>
#include <iostream>
#include <limits>
#include <numbers>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "core/render.h"

namespace nrmc {
namespace {

// `n` random sub-pixel centres at least `min_sep` apart and `margin` from the
// border of a 640x480 image (rejection sampling, fixed seed).
std::vector<Eigen::Vector2d> RandomCenters(int n, uint64_t seed, double min_sep = 20, double margin = 12) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(margin, 640 - margin), v(margin, 480 - margin);
  std::vector<Eigen::Vector2d> centers;
  while (static_cast<int>(centers.size()) < n) {
    const Eigen::Vector2d c(u(rng), v(rng));
    bool far = true;
    for (const Eigen::Vector2d& o : centers) far = far && (o - c).norm() >= min_sep;
    if (far) centers.push_back(c);
  }
  return centers;
}

// RMS distance from each true centre to its nearest detection; fails the test
// if the detection count differs.
double RmsError(const std::vector<Eigen::Vector2d>& truth, const std::vector<Detection>& found) {
  EXPECT_EQ(found.size(), truth.size());
  double sum_sq = 0;
  for (const Eigen::Vector2d& t : truth) {
    double best = std::numeric_limits<double>::infinity();
    for (const Detection& d : found) best = std::min(best, (d.center_px - t).squaredNorm());
    sum_sq += best;
  }
  return std::sqrt(sum_sq / truth.size());
}

// Renders, detects and returns the RMS error, printing it with the setup.
double MeasureRms(int n, const RenderOptions& render, uint64_t seed, const std::string& label) {
  const std::vector<Eigen::Vector2d> truth = RandomCenters(n, seed);
  Result<cv::Mat> img = RenderBlobs(truth, render, seed + 1000);
  EXPECT_TRUE(img.ok()) << img.status().ToString();
  if (!img.ok()) return std::numeric_limits<double>::infinity();
  Result<std::vector<Detection>> found = DetectBlobs(*img, DetectOptions{});
  EXPECT_TRUE(found.ok()) << found.status().ToString();
  if (!found.ok()) return std::numeric_limits<double>::infinity();
  const double rms = RmsError(truth, *found);
  std::cout << label << ": " << n << " blobs, radius " << render.blob_radius_px << " px, noise sigma "
            << render.noise_sigma << ", blur " << render.blur_sigma_px << " px -> RMS " << rms << " px\n";
  return rms;
}

TEST(DetectTest, NoiseFreeSubPixelAccuracy) {
  RenderOptions render;
  const double rms4 = MeasureRms(4, render, 1, "noise-free");
  const double rms100 = MeasureRms(100, render, 2, "noise-free");
  RecordProperty("rms_noise_free_100_px", std::to_string(rms100));
  EXPECT_LT(rms4, 0.05);
  EXPECT_LT(rms100, 0.05);
  EXPECT_LT(rms100, 0.02);  // what the Gaussian profile should give
}

TEST(DetectTest, NoisySubPixelAccuracy) {
  RenderOptions render;
  render.noise_sigma = 5;
  const double rms4 = MeasureRms(4, render, 3, "noise sigma 5");
  const double rms100 = MeasureRms(100, render, 4, "noise sigma 5");
  RecordProperty("rms_noise5_100_px", std::to_string(rms100));
  EXPECT_LT(rms4, 0.3);
  EXPECT_LT(rms100, 0.3);
  EXPECT_LT(rms100, 0.15);
}

TEST(DetectTest, BlurredSubPixelAccuracy) {
  RenderOptions render;
  render.blur_sigma_px = 1;
  const double rms = MeasureRms(100, render, 5, "blur 1");
  render.noise_sigma = 5;
  const double rms_noisy = MeasureRms(100, render, 6, "blur 1 + noise 5");
  RecordProperty("rms_blur1_100_px", std::to_string(rms));
  RecordProperty("rms_blur1_noise5_100_px", std::to_string(rms_noisy));
  EXPECT_LT(rms, 0.05);
  EXPECT_LT(rms_noisy, 0.3);
}

TEST(DetectTest, ReportsMassAndArea) {
  RenderOptions render;
  Result<cv::Mat> img = RenderBlobs({{100.25, 80.5}}, render, 0);
  ASSERT_TRUE(img.ok());
  Result<std::vector<Detection>> found = DetectBlobs(*img, DetectOptions{});
  ASSERT_TRUE(found.ok());
  ASSERT_EQ(found->size(), 1u);
  // Mass of the Gaussian: amplitude * 2 pi sigma^2 = 200 * 2 pi 1.5^2 = 2827.
  EXPECT_NEAR((*found)[0].mass, 2827, 30);
  // Threshold 40 of amplitude 200: radius sigma * sqrt(2 ln 5) = 2.69 px.
  EXPECT_NEAR((*found)[0].area_px, std::numbers::pi * 2.69 * 2.69, 5);
}

TEST(DetectTest, EstimatedAndGivenBackgroundAgree) {
  RenderOptions render;
  render.background = 35;
  const std::vector<Eigen::Vector2d> truth = RandomCenters(20, 9);
  Result<cv::Mat> img = RenderBlobs(truth, render, 0);
  ASSERT_TRUE(img.ok());
  DetectOptions given;
  given.background = 35;
  Result<std::vector<Detection>> a = DetectBlobs(*img, DetectOptions{});
  Result<std::vector<Detection>> b = DetectBlobs(*img, given);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_LT(RmsError(truth, *a), 0.05);
  EXPECT_LT(RmsError(truth, *b), 0.05);
}

TEST(DetectTest, RejectsComponentsByArea) {
  RenderOptions render;
  const std::vector<Eigen::Vector2d> truth = RandomCenters(10, 10);
  Result<cv::Mat> img = RenderBlobs(truth, render, 0);
  ASSERT_TRUE(img.ok());
  DetectOptions too_small;
  too_small.min_area_px = 100;
  DetectOptions too_large;
  too_large.max_area_px = 5;
  Result<std::vector<Detection>> a = DetectBlobs(*img, too_small);
  Result<std::vector<Detection>> b = DetectBlobs(*img, too_large);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_TRUE(a->empty());
  EXPECT_TRUE(b->empty());
}

TEST(DetectTest, UniformImageHasNoBlobs) {
  cv::Mat img(480, 640, CV_8UC1, cv::Scalar(90));
  Result<std::vector<Detection>> found = DetectBlobs(img, DetectOptions{});
  ASSERT_TRUE(found.ok());
  EXPECT_TRUE(found->empty());
}

TEST(DetectTest, RejectsBadImagesAndOptions) {
  Result<std::vector<Detection>> empty = DetectBlobs(cv::Mat(), DetectOptions{});
  ASSERT_FALSE(empty.ok());
  EXPECT_NE(empty.status().message().find("empty"), std::string::npos);
  Result<std::vector<Detection>> color = DetectBlobs(cv::Mat(10, 10, CV_8UC3, cv::Scalar::all(0)), DetectOptions{});
  ASSERT_FALSE(color.ok());
  EXPECT_NE(color.status().message().find("CV_8UC1"), std::string::npos);
  Result<std::vector<Detection>> wide = DetectBlobs(cv::Mat(10, 10, CV_16UC1, cv::Scalar(0)), DetectOptions{});
  EXPECT_FALSE(wide.ok());

  const cv::Mat img(10, 10, CV_8UC1, cv::Scalar(0));
  const auto expect_field = [&img](DetectOptions o, const std::string& field) {
    Result<std::vector<Detection>> bad = DetectBlobs(img, o);
    ASSERT_FALSE(bad.ok()) << field;
    EXPECT_EQ(bad.status().code(), Code::kInvalidArgument);
    EXPECT_NE(bad.status().message().find(field), std::string::npos) << bad.status().message();
  };
  DetectOptions o;
  o.threshold = 0;
  expect_field(o, "threshold");
  o = DetectOptions{};
  o.background = NAN;
  expect_field(o, "background");
  o = DetectOptions{};
  o.background = 300;
  expect_field(o, "background");
  o = DetectOptions{};
  o.min_area_px = 0;
  expect_field(o, "min_area_px");
  o = DetectOptions{};
  o.max_area_px = 2;
  expect_field(o, "max_area_px");
}

}  // namespace
}  // namespace nrmc
