// DetectBlobsNear: windowed detection equals full-frame detection for blobs
// inside the windows, and skips what a window would truncate.
#include <gtest/gtest.h>

#include "core/detect.h"
#include "core/render.h"

namespace nrmc {
namespace {

cv::Mat Render(const std::vector<Eigen::Vector2d>& centres, double noise) {
  RenderOptions r;
  r.noise_sigma = noise;
  auto image = RenderBlobs(centres, r, 42);
  EXPECT_TRUE(image.ok());
  return image.ok() ? *image : cv::Mat();
}

const Detection* Nearest(const std::vector<Detection>& d, const Eigen::Vector2d& p) {
  const Detection* best = nullptr;
  for (const Detection& x : d)
    if (!best || (x.center_px - p).norm() < (best->center_px - p).norm()) best = &x;
  return best;
}

TEST(DetectNearTest, EqualsFullFrameDetectionInsideTheWindows) {
  const std::vector<Eigen::Vector2d> centres = {{100.3, 80.7}, {400.25, 300.5}, {320.9, 240.1}, {600.4, 50.2}};
  for (double noise : {0.0, 5.0}) {
    const cv::Mat image = Render(centres, noise);
    DetectOptions o;
    o.background = 20;  // the same background for both (the estimate differs by design)
    auto full = DetectBlobs(image, o);
    ASSERT_TRUE(full.ok());
    ASSERT_EQ(full->size(), centres.size());
    // Windows around predictions 3 px off the truth.
    std::vector<Eigen::Vector2d> predicted;
    for (const auto& c : centres) predicted.push_back(c + Eigen::Vector2d(3, -2));
    auto near = DetectBlobsNear(image, predicted, 16, o);
    ASSERT_TRUE(near.ok()) << near.status().ToString();
    ASSERT_EQ(near->size(), centres.size());
    for (const Detection& d : *near) {
      const Detection* f = Nearest(*full, d.center_px);
      ASSERT_NE(f, nullptr);
      // The same pixels and weights; the moments are summed in window
      // coordinates, so only rounding differs.
      EXPECT_LT((d.center_px - f->center_px).norm(), 1e-9) << "noise " << noise;
      EXPECT_EQ(d.area_px, f->area_px);
      EXPECT_NEAR(d.mass, f->mass, 1e-9 * f->mass);
    }
  }
}

TEST(DetectNearTest, OnlyBlobsInsideWindowsAndNoneTruncated) {
  const std::vector<Eigen::Vector2d> centres = {{100, 100}, {200, 100}, {300, 300}};
  const cv::Mat image = Render(centres, 0);
  DetectOptions o;
  // One window on the first blob; one whose edge cuts the second blob (centre 2 px inside).
  auto d = DetectBlobsNear(image, {{100, 100}, {200 - 14, 100}}, 16, o);
  ASSERT_TRUE(d.ok());
  ASSERT_EQ(d->size(), 1u);
  EXPECT_LT(((*d)[0].center_px - centres[0]).norm(), 0.05);
  // Overlapping windows report a blob once.
  auto twice = DetectBlobsNear(image, {{300, 300}, {302, 301}}, 16, o);
  ASSERT_TRUE(twice.ok());
  EXPECT_EQ(twice->size(), 1u);
}

TEST(DetectNearTest, WindowsAtTheImageEdgeMatchFullFrame) {
  const std::vector<Eigen::Vector2d> centres = {{5.5, 240.0}};
  const cv::Mat image = Render(centres, 0);
  DetectOptions o;
  o.background = 20;
  auto full = DetectBlobs(image, o);
  auto near = DetectBlobsNear(image, centres, 16, o);
  ASSERT_TRUE(full.ok() && near.ok());
  ASSERT_EQ(full->size(), 1u);
  ASSERT_EQ(near->size(), 1u);
  EXPECT_LT(((*near)[0].center_px - (*full)[0].center_px).norm(), 1e-9);
}

TEST(DetectNearTest, RejectsBadArguments) {
  const cv::Mat image = Render({{100, 100}}, 0);
  EXPECT_FALSE(DetectBlobsNear(image, {{100, 100}}, 3, {}).ok());
  EXPECT_FALSE(DetectBlobsNear(image, {{NAN, 100}}, 16, {}).ok());
  EXPECT_FALSE(DetectBlobsNear(cv::Mat(), {{100, 100}}, 16, {}).ok());
}

}  // namespace
}  // namespace nrmc
