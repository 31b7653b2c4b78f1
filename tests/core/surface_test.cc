// Tests for the textured surface (core/surface): determinism, texture, the
// inverse mapping to the surface's rest points, shading, blur, noise and
// validation (docs/design.md, "Textured surface").
#include "core/surface.h"

#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <gtest/gtest.h>

#include "core/camera.h"
#include "core/motion.h"

namespace nrmc {
namespace {

struct Scene {
  RenderOptions render;
  ObjectConfig object;
  MotionConfig motion;
  Intrinsics camera;
  Scene() {
    render.mode = RenderOptions::Mode::kTextured;
    object.size_m = 1.6;  // fills the view (compose/textured.pbtxt)
    render.surface.texture_px = 1536;
  }
  std::unique_ptr<SurfaceRenderer> Make() const {
    auto r = SurfaceRenderer::Make(render, object, motion, camera);
    EXPECT_TRUE(r.ok()) << r.status().ToString();
    return r.ok() ? std::move(r).value() : nullptr;
  }
};

double MaxAbsDiff(const cv::Mat& a, const cv::Mat& b) {
  double m = 0;
  cv::minMaxLoc(cv::abs(a - b), nullptr, &m);  // saturating 8-bit difference both ways
  double m2 = 0;
  cv::minMaxLoc(cv::abs(b - a), nullptr, &m2);
  return std::max(m, m2);
}

TEST(SurfaceTest, DeterministicPerTimePoseAndNoiseSeed) {
  Scene s;
  s.render.noise_sigma = 3;
  auto r = s.Make();
  ASSERT_TRUE(r);
  auto a = r->Render(Pose::Identity(), 0.37, 11), b = r->Render(Pose::Identity(), 0.37, 11);
  auto c = r->Render(Pose::Identity(), 0.37, 12), d = r->Render(Pose::Identity(), 0.62, 11);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok() && d.ok());
  EXPECT_EQ(a->type(), CV_8UC1);
  EXPECT_EQ(a->cols, 640);
  EXPECT_EQ(MaxAbsDiff(*a, *b), 0) << "same time, pose and seed: the same image";
  EXPECT_GT(MaxAbsDiff(*a, *c), 0) << "the noise seed changes the noise";
  EXPECT_GT(MaxAbsDiff(*a, *d), 50) << "the surface moved";
  // A second renderer with the same options renders the same image.
  auto again = s.Make()->Render(Pose::Identity(), 0.37, 11);
  EXPECT_EQ(MaxAbsDiff(*a, *again), 0);
}

TEST(SurfaceTest, TextureIsCornerRichAndFillsTheView) {
  Scene s;
  s.render.background = 0;  // the surface is never darker than 0.05 x ambient x 255
  auto r = s.Make();
  ASSERT_TRUE(r);
  auto img = r->Render(Pose::Identity(), 0, 1);
  ASSERT_TRUE(img.ok());
  cv::Scalar mean, sd;
  cv::meanStdDev(*img, mean, sd);
  EXPECT_GT(sd[0], 30) << "textured, not flat";
  // No background pixel: the surface covers the whole view.
  EXPECT_EQ(cv::countNonZero(*img == 0), 0);
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(*img, corners, 1000, 0.01, 10);
  EXPECT_GT(corners.size(), 500u) << "corners at several scales";
  // A different texture seed, a different texture.
  s.render.surface.texture_seed = 2;
  auto other = s.Make()->Render(Pose::Identity(), 0, 1);
  EXPECT_GT(MaxAbsDiff(*img, *other), 100);
}

// The inverse mapping: the rest points under pixels, moved by the motion and
// projected, land on those pixels (the judge's truth for natural features).
// Affine motions move the mesh's triangles exactly; the travelling wave is
// bent between vertices (27 mm apart here, 0.4 m wavelength): a few tenths of
// a pixel.
TEST(SurfaceTest, RestPointsUnderPixelsProjectBackOntoThem) {
  for (const char* kind : {"oscillatory", "nonrigid", "throbbing"}) {
    const double tolerance_px = std::string(kind) == "nonrigid" ? 0.5 : 0.05;
    Scene s;
    s.motion.kind = kind;
    auto r = s.Make();
    ASSERT_TRUE(r);
    const Pose pose = MakePose(Eigen::Vector3d(0.05, -0.03, 0.02), Eigen::Vector3d(0.02, 0.01, 0.05));
    const double t = 0.37;
    std::vector<Eigen::Vector2d> px;
    for (int i = 0; i < 40; ++i) px.emplace_back(100 + 11.3 * i, 90 + 7.1 * i);
    auto rest = r->RestPointsAt(pose, t, px);
    ASSERT_TRUE(rest.ok()) << rest.status().ToString();
    auto moved = MakeMotionOn(s.motion, s.object, *rest, s.object.center_w);
    ASSERT_TRUE(moved.ok());
    auto back = ProjectPixels(s.camera, pose, (*moved)->Points(t));
    ASSERT_TRUE(back.ok());
    for (size_t i = 0; i < px.size(); ++i)
      EXPECT_LT((back->col(static_cast<Eigen::Index>(i)) - px[i]).norm(), tolerance_px) << kind << " pixel " << i;
  }
}

TEST(SurfaceTest, PixelOffTheSurfaceIsAnError) {
  Scene s;
  s.object.size_m = 0.2;  // 160 px across: the corners of the image see no surface
  auto r = s.Make();
  ASSERT_TRUE(r);
  auto rest = r->RestPointsAt(Pose::Identity(), 0, {Eigen::Vector2d(5, 5)});
  ASSERT_FALSE(rest.ok());
  EXPECT_NE(rest.status().message().find("does not see the surface"), std::string::npos) << rest.status().ToString();
  auto img = r->Render(Pose::Identity(), 0, 1);
  EXPECT_EQ(img->at<uint8_t>(5, 5), 20) << "the background outside the surface";
}

TEST(SurfaceTest, SpecularHighlightBrightensAndMoves) {
  Scene s;
  auto plain = s.Make()->Render(Pose::Identity(), 0, 1);
  s.render.surface.specular = 120;
  s.render.surface.shininess = 20;
  auto r = s.Make();
  auto lit = r->Render(Pose::Identity(), 0, 1);
  ASSERT_TRUE(plain.ok() && lit.ok());
  cv::Mat gain;
  cv::subtract(*lit, *plain, gain);
  double lo = 0, hi = 0;
  cv::Point at0, at1;
  cv::minMaxLoc(gain, &lo, &hi, nullptr, &at0);
  EXPECT_GT(hi, 60) << "a highlight";
  // The light circles: a quarter period later the highlight's peak is elsewhere.
  s.render.surface.specular = 0;
  s.motion.amplitude_deg = 0;  // a still surface: only the light moves
  auto still_plain = s.Make()->Render(Pose::Identity(), 1.25, 1);
  s.render.surface.specular = 120;
  auto still_lit = s.Make()->Render(Pose::Identity(), 1.25, 1);
  cv::subtract(*still_lit, *still_plain, gain);
  cv::minMaxLoc(gain, &lo, &hi, nullptr, &at1);
  EXPECT_GT(std::hypot(at1.x - at0.x, at1.y - at0.y), 20);
}

TEST(SurfaceTest, MotionBlurAveragesSubFrames) {
  Scene s;
  s.render.surface.blur_samples = 4;
  s.render.surface.exposure_s = 0.02;
  auto blurred = s.Make()->Render(Pose::Identity(), 0.1, 1);  // near the sway's fastest
  s.render.surface.blur_samples = 1;
  auto sharp = s.Make()->Render(Pose::Identity(), 0.1, 1);
  ASSERT_TRUE(blurred.ok() && sharp.ok());
  EXPECT_GT(MaxAbsDiff(*blurred, *sharp), 20);
  // Less high-frequency energy when blurred.
  cv::Mat lb, ls;
  cv::Laplacian(*blurred, lb, CV_32F);
  cv::Laplacian(*sharp, ls, CV_32F);
  EXPECT_LT(cv::norm(lb), 0.95 * cv::norm(ls));
  // A still surface: blur changes nothing.
  s.motion.amplitude_deg = 0;
  s.render.surface.light_circle_hz = 0;
  auto still_sharp = s.Make()->Render(Pose::Identity(), 0.1, 1);
  s.render.surface.blur_samples = 4;
  auto still_blurred = s.Make()->Render(Pose::Identity(), 0.1, 1);
  EXPECT_EQ(MaxAbsDiff(*still_sharp, *still_blurred), 0);
}

// The frame's time is mid-exposure: at the sway's fastest (t = 0, ~2 px of
// image motion per 5 ms) the blurred image sits where the sharp one at t does,
// not half an exposure behind (which lagged the whole loop: rho 0.027 instead
// of 0.0066 with 3 samples over 10 ms).
TEST(SurfaceTest, MotionBlurIsCentredOnTheFrameTime) {
  Scene s;
  auto sharp = s.Make();
  s.render.surface.blur_samples = 5;
  s.render.surface.exposure_s = 0.01;
  auto blurred = s.Make();
  ASSERT_TRUE(sharp && blurred);
  const cv::Mat at_t = *sharp->Render(Pose::Identity(), 0, 1), half_behind = *sharp->Render(Pose::Identity(), -0.005, 1);
  const cv::Mat blur_t = *blurred->Render(Pose::Identity(), 0, 1);
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(at_t(cv::Rect(160, 120, 320, 240)), corners, 30, 0.01, 10);
  ASSERT_GE(corners.size(), 20u);
  for (cv::Point2f& c : corners) c += cv::Point2f(160, 120);
  auto median_shift = [&](const cv::Mat& other) {
    std::vector<cv::Point2f> moved = corners;
    std::vector<uchar> st;
    std::vector<float> err;
    cv::calcOpticalFlowPyrLK(at_t, other, corners, moved, st, err);
    std::vector<double> d;
    for (size_t i = 0; i < corners.size(); ++i)
      if (st[i]) d.push_back(std::hypot(moved[i].x - corners[i].x, moved[i].y - corners[i].y));
    std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
    return d[d.size() / 2];
  };
  EXPECT_GT(median_shift(half_behind), 1.5) << "the surface must move ~2 px in half an exposure";
  EXPECT_LT(median_shift(blur_t), 0.3) << "the blur lags the frame's time";
}

TEST(SurfaceTest, BadOptionsNameTheField) {
  Scene s;
  s.render.surface.mesh_cells = 0;
  auto r = SurfaceRenderer::Make(s.render, s.object, s.motion, s.camera);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("mesh_cells"), std::string::npos) << r.status().ToString();
  s = Scene();
  s.render.surface.blur_samples = 100;
  r = SurfaceRenderer::Make(s.render, s.object, s.motion, s.camera);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("blur_samples"), std::string::npos);
  s = Scene();
  s.motion.kind = "wobble";
  r = SurfaceRenderer::Make(s.render, s.object, s.motion, s.camera);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("wobble"), std::string::npos);
}

}  // namespace
}  // namespace nrmc
