// Tests for natural features (core/lk_tracker): the selection, tracking
// against the simulator's truth, occlusion and re-identification with the same
// ids, outlier rejection, errors (docs/design.md, "Natural features").
#include "core/lk_tracker.h"

#include <cmath>
#include <memory>
#include <vector>

#include <opencv2/imgproc.hpp>

#include <gtest/gtest.h>

#include "core/camera.h"
#include "core/motion.h"
#include "core/surface.h"

namespace nrmc {
namespace {

// A textured surface under the default sway (compose/textured.pbtxt's) and the
// true projections of the surface points under the chosen features.
struct World {
  RenderOptions render;
  ObjectConfig object;
  MotionConfig motion;
  Intrinsics camera;
  std::unique_ptr<SurfaceRenderer> surface;
  std::unique_ptr<MotionModel> points;
  std::vector<Eigen::Vector2d> chosen;

  explicit World(int n, const char* kind = "oscillatory") {
    render.mode = RenderOptions::Mode::kTextured;
    render.surface.texture_px = 1536;
    object.size_m = 1.6;
    motion.kind = kind;
    surface = std::move(SurfaceRenderer::Make(render, object, motion, camera)).value();
    auto first = surface->Render(Pose::Identity(), 0, 0);
    chosen = std::move(SelectSurfaceFeatures(*first, n)).value();
    auto rest = surface->RestPointsAt(Pose::Identity(), 0, chosen);
    points = std::move(MakeMotionOn(motion, object, std::move(rest).value(), object.center_w)).value();
  }
  cv::Mat Image(double t) const { return std::move(surface->Render(Pose::Identity(), t, 0)).value(); }
  Eigen::Matrix2Xd Truth(double t) const {
    return std::move(ProjectPixels(camera, Pose::Identity(), points->Points(t))).value();
  }
};

TEST(LkTrackerTest, SelectionIsStrongestFirstSpacedAndDeterministic) {
  World w(50);
  ASSERT_EQ(w.chosen.size(), 50u);
  auto again = SelectSurfaceFeatures(w.Image(0), 50);
  ASSERT_TRUE(again.ok());
  for (size_t i = 0; i < 50; ++i) {
    EXPECT_EQ((*again)[i], w.chosen[i]);
    EXPECT_GE(w.chosen[i].x(), 160);  // the central half of each side
    EXPECT_LE(w.chosen[i].x(), 480);
    EXPECT_GE(w.chosen[i].y(), 120);
    EXPECT_LE(w.chosen[i].y(), 360);
    for (size_t j = 0; j < i; ++j) EXPECT_GE((w.chosen[i] - w.chosen[j]).norm(), 10 - 1e-9);
  }
  // The first 20 of 50 are the 20 strongest.
  auto twenty = SelectSurfaceFeatures(w.Image(0), 20);
  for (size_t i = 0; i < 20; ++i) EXPECT_EQ((*twenty)[i], w.chosen[i]);
}

TEST(LkTrackerTest, FlatImageHasTooFewCorners) {
  cv::Mat flat(480, 640, CV_8UC1, cv::Scalar(90));
  auto c = SelectSurfaceFeatures(flat, 10);
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("0 corners in the image, 10 wanted"), std::string::npos) << c.status().ToString();
}

// Tracks frames 0..last (100 Hz) of w with every feature measured in every
// frame; entry k: the largest distance of a feature from its point's true
// projection over frames 0..k. Shorter on a failure (reported).
std::vector<double> WorstSoFar(const World& w, LkTracker* lk, int last) {
  std::vector<double> out;
  double worst = 0;
  for (int k = 0; k <= last; ++k) {
    const double t = k * 0.01;
    auto tracked = lk->Update(w.Image(t));
    if (!tracked.ok()) {
      ADD_FAILURE() << "frame " << k << ": " << tracked.status().ToString();
      return out;
    }
    const Eigen::Matrix2Xd truth = w.Truth(t);
    for (const TrackedFeature& f : *tracked) {
      if (!f.measured) {
        ADD_FAILURE() << "frame " << k << " feature " << f.id << " not measured";
        return out;
      }
      worst = std::max(worst, (f.px - truth.col(f.id)).norm());
    }
    out.push_back(worst);
  }
  return out;
}

// Two periods of the 20-degree sway (up to ~2.7 px per frame): every feature
// measured every frame, each near its own surface point. Each is refined
// against its reference patch warped by its neighbours' local affine motion,
// so the sway's image rotation leaves no bias of translation-only LK (that
// was 2.65 px at 20 degrees; measured now 0.54 px at most, interpolation),
// and nothing drifts (the second period is no worse than the first).
// Features are >= 10 px apart, so an id swap would show as more than 4 px.
TEST(LkTrackerTest, FollowsTheSurfaceWithStableIds) {
  World w(50);
  LkTracker lk;
  ASSERT_TRUE(lk.Initialize(w.Image(0), w.chosen).ok());
  const std::vector<double> so_far = WorstSoFar(w, &lk, 400);
  ASSERT_EQ(so_far.size(), 401u);
  const double worst = so_far.back(), worst_first = so_far[199];
  std::printf("[lk] worst distance from the truth: %.3f px (first period %.3f px)\n", worst, worst_first);
  EXPECT_LT(worst, 1.0);
  EXPECT_GT(worst, 0.05) << "interpolation leaves some error; none means the truth is not independent";
  EXPECT_LE(worst, worst_first + 0.25) << "drifting";
  EXPECT_EQ(lk.reacquisitions(), 0);
}

// The throbbing at 10 dB SNR: white scale noise moves a feature 160 px from
// the centre by ~5 px from one frame to the next, radially, so its neighbours
// (tens of px away) move by a few px more or less than it does. Their median
// flow called those features outliers and lost them (a run ended "feature lost"
// within 0.6 s at N = 20 and 50), and frame-to-frame LK under the scale noise
// drifted off its point (5-6 px after 20 s at N = 20, 12.5 px at N = 100): the
// local affine flow keeps them, and the warped reference patch holds each on
// its own point (docs/design.md, "Natural features").
TEST(LkTrackerTest, FollowsTheThrobbingsScaleNoiseWithoutDrift) {
  World w(20, "throbbing");
  LkTracker lk;
  ASSERT_TRUE(lk.Initialize(w.Image(0), w.chosen).ok());
  const std::vector<double> so_far = WorstSoFar(w, &lk, 600);
  ASSERT_EQ(so_far.size(), 601u);
  const double worst = so_far.back();
  std::printf("[lk] throbbing: worst distance from the truth: %.3f px\n", worst);
  EXPECT_LT(worst, 1.0);
  EXPECT_GT(worst, 0.0);
}

// A rectangle hides some features for 5 frames: they coast (unmeasured, still
// valid), are predicted from their neighbours and re-identified against the
// reference with their own ids when it goes.
TEST(LkTrackerTest, OccludedFeaturesComeBackWithTheirIds) {
  World w(50);
  LkTracker lk;
  ASSERT_TRUE(lk.Initialize(w.Image(0), w.chosen).ok());
  const cv::Rect occluder(250, 180, 70, 70);
  std::vector<int> hidden;
  for (int i = 0; i < 50; ++i)
    if (occluder.contains(cv::Point(static_cast<int>(w.chosen[static_cast<size_t>(i)].x()),
                                    static_cast<int>(w.chosen[static_cast<size_t>(i)].y()))))
      hidden.push_back(i);
  ASSERT_GE(hidden.size(), 2u) << "the occluder must hide some features";
  for (int k = 0; k <= 200; ++k) {
    const double t = k * 0.01;
    cv::Mat img = w.Image(t);
    const bool occluded = k >= 100 && k < 105;
    if (occluded) img(occluder).setTo(0);
    auto tracked = lk.Update(img);
    ASSERT_TRUE(tracked.ok());
    const Eigen::Matrix2Xd truth = w.Truth(t);
    for (int i : hidden) {
      const TrackedFeature& f = (*tracked)[static_cast<size_t>(i)];
      EXPECT_TRUE(f.valid);
      if (occluded) EXPECT_FALSE(f.measured) << "frame " << k << " feature " << i << " seen through the occluder";
      if (k >= 106) {
        EXPECT_TRUE(f.measured) << "frame " << k << " feature " << i << " not re-identified";
        EXPECT_LT((f.px - truth.col(i)).norm(), 4.0) << "frame " << k << " feature " << i;
      }
    }
  }
  EXPECT_GE(lk.reacquisitions(), static_cast<int>(hidden.size()));
}

// A feature whose flow disagrees with its neighbours' (a patch pasted where it
// is not) is rejected, not followed.
TEST(LkTrackerTest, OutlierFlowIsRejected) {
  World w(50);
  LkTracker lk;
  ASSERT_TRUE(lk.Initialize(w.Image(0), w.chosen).ok());
  ASSERT_TRUE(lk.Update(w.Image(0)).ok());
  // Frame 1: the surface still (t = 0) but feature 0's neighbourhood shifted by 6 px.
  cv::Mat img = w.Image(0);
  const cv::Point c(static_cast<int>(w.chosen[0].x()), static_cast<int>(w.chosen[0].y()));
  cv::Mat patch = img(cv::Rect(c.x - 15, c.y - 15, 31, 31)).clone();
  patch.copyTo(img(cv::Rect(c.x - 15 + 6, c.y - 15, 31, 31)));
  auto tracked = lk.Update(img);
  ASSERT_TRUE(tracked.ok());
  const TrackedFeature& f = (*tracked)[0];
  EXPECT_LT((f.px - w.chosen[0]).norm(), 1.0) << "followed the pasted patch to (" << f.px.transpose() << ")";
}

TEST(LkTrackerTest, ErrorsLeaveNoDoubt) {
  LkTracker lk;
  cv::Mat img(480, 640, CV_8UC1, cv::Scalar(0));
  auto r = lk.Update(img);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("not initialised"), std::string::npos);
  EXPECT_FALSE(lk.Initialize(img, {}).ok());
  EXPECT_FALSE(lk.Initialize(cv::Mat(), {Eigen::Vector2d(1, 1)}).ok());
  ASSERT_TRUE(lk.Initialize(img, {Eigen::Vector2d(100, 100)}).ok());
  r = lk.Update(img, {Eigen::Vector2d(0, 0), Eigen::Vector2d(0, 0)});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("2 ego displacements for 1 features"), std::string::npos);
  r = lk.Update(cv::Mat(240, 320, CV_8UC1, cv::Scalar(0)));
  ASSERT_FALSE(r.ok());
  LkOptions bad;
  bad.window_px = 20;
  EXPECT_FALSE(LkTracker(bad).Initialize(img, {Eigen::Vector2d(100, 100)}).ok());
}

}  // namespace
}  // namespace nrmc
