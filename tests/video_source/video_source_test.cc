// video_source: the calibration file (OpenCV's YAML) and the frames of a video
// (docs/design.md, "Real video in"). The video is one the test makes:
// compose/textured.pbtxt's textured surface rendered as camera-sim renders it
// at the reference pose and written with cv::VideoWriter (FFV1, lossless),
// never a download. Read back, frame 0's natural features are camera-sim's,
// LK tracks every frame's features where the surface points are (the figure
// printed; the same frames as H.264 beside it), the video ends with nullopt,
// and each bad input -- a
// missing or malformed calibration, a size that differs, a file or camera that
// cannot be opened -- is an error naming it. No DDS.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/camera.h"
#include "core/lk_tracker.h"
#include "temp_dir.h"
#include "world_video.h"
#include "video_source/calibration.h"
#include "video_source/frame_source.h"

namespace nrmc::video_source {
namespace {


constexpr char kGood[] = R"(%YAML:1.0
---
image_width: 320
image_height: 240
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 400., 0., 160., 0., 410., 120., 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
)";

std::string Write(const TempDir& tmp, const std::string& name, const std::string& text) {
  const std::string path = tmp / name;
  std::ofstream(path) << text;
  return path;
}

std::string Replace(std::string s, const std::string& from, const std::string& to) {
  const size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

TEST(CalibrationTest, ReadsOpenCvYaml) {
  TempDir tmp("nrmc-calibration");
  auto c = LoadCalibration(Write(tmp, "cam.yaml", kGood));
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->intrinsics.fx, 400);
  EXPECT_EQ(c->intrinsics.fy, 410);
  EXPECT_EQ(c->intrinsics.cx, 160);
  EXPECT_EQ(c->intrinsics.cy, 120);
  EXPECT_EQ(c->intrinsics.width, 320);
  EXPECT_EQ(c->intrinsics.height, 240);
  EXPECT_TRUE(c->distortion.empty());  // all zero: none
  // As cv::FileStorage writes it (OpenCV's calibration sample does the same), with distortion.
  {
    cv::FileStorage fs(tmp / "written.yaml", cv::FileStorage::WRITE);
    fs << "image_width" << 640 << "image_height" << 480;
    fs << "camera_matrix" << cv::Mat(cv::Matx33d(800, 0, 320, 0, 800, 240, 0, 0, 1));
    fs << "distortion_coefficients" << cv::Mat(cv::Matx<double, 1, 5>(-0.1, 0.01, 0, 0, 0));
  }
  auto w = LoadCalibration(tmp / "written.yaml");
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  EXPECT_EQ(w->intrinsics.width, 640);
  ASSERT_EQ(w->distortion.size(), 5u);
  EXPECT_EQ(w->distortion[0], -0.1);
}

TEST(CalibrationTest, MissingOrMalformedFilesAreNamed) {
  TempDir tmp("nrmc-calibration");
  const auto fails = [&](const std::string& name, const std::string& text, const std::string& says) {
    const std::string path = text.empty() ? tmp / name : Write(tmp, name, text);
    auto c = LoadCalibration(path);
    ASSERT_FALSE(c.ok()) << name;
    EXPECT_EQ(c.status().message().rfind("calibration " + path + ": ", 0), 0u) << c.status().message();
    EXPECT_NE(c.status().message().find(says), std::string::npos) << c.status().message();
  };
  fails("missing.yaml", "", "no such file");
  fails("garbage.yaml", "%YAML:1.0\ncamera_matrix: [ 1, 2\n", "does not parse");
  fails("no-width.yaml", Replace(kGood, "image_width: 320\n", ""), "no image_width");
  fails("zero-height.yaml", Replace(kGood, "image_height: 240", "image_height: 0"), "image_height 0 is not positive");
  fails("no-matrix.yaml", std::string(kGood).substr(0, std::string(kGood).find("camera_matrix")), "no camera_matrix");
  fails("2x3.yaml", Replace(Replace(kGood, "rows: 3", "rows: 2"), "[ 400., 0., 160., 0., 410., 120., 0., 0., 1. ]",
                            "[ 400., 0., 160., 0., 410., 120. ]"),
        "camera_matrix is 2 x 3, not 3 x 3");
  fails("negative-f.yaml", Replace(kGood, "[ 400.,", "[ -400.,"), "fx and fy must be finite and positive");
  fails("last-row.yaml", Replace(kGood, "0., 0., 1. ]", "0., 1., 1. ]"), "the last row must be 0 0 1");
  fails("distortion-3.yaml", Replace(Replace(kGood, "rows: 5", "rows: 3"), "[ 0., 0., 0., 0., 0. ]", "[ 0.1, 0., 0. ]"),
        "distortion_coefficients has 3 values");
}

// The test's video: compose/textured.pbtxt's world (the oscillatory sway of a
// textured surface, N = 50 natural features) at 320 x 240, as camera-sim renders it.
SimulationConfig TexturedWorld(const Intrinsics& k) {
  SimulationConfig sim;
  sim.camera = k;
  sim.object.num_points = 50;
  sim.object.size_m = 1.6;
  sim.render.mode = RenderOptions::Mode::kTextured;
  sim.render.surface.texture_px = 1536;
  return sim;
}

// LK (core/lk_tracker) over a video read back, from `start` in frame 0: each
// frame's tracked features against the truth (px RMS over features and frames, worst).
struct LkAgainstTruth {
  double rms = 0, worst = 0;
  int frames = 0;
};
LkAgainstTruth TrackBack(FrameSource* source, const std::vector<Eigen::Matrix2Xd>& truth,
                         const std::vector<Eigen::Vector2d>& start, const cv::Mat& first) {
  LkAgainstTruth r;
  LkTracker lk;
  EXPECT_TRUE(lk.Initialize(first, start).ok());
  double sum2 = 0;
  int n = 0;
  for (size_t f = 0; f < truth.size(); ++f) {
    cv::Mat image = first;
    if (f > 0) {
      auto frame = source->Next();
      EXPECT_TRUE(frame.ok()) << frame.status().ToString();
      if (!frame.ok() || !frame->has_value()) break;
      image = **frame;
    }
    auto tracked = lk.Update(image);
    EXPECT_TRUE(tracked.ok()) << tracked.status().ToString();
    if (!tracked.ok()) break;
    for (const TrackedFeature& t : *tracked) {
      EXPECT_TRUE(t.valid) << "frame " << f << " feature " << t.id;
      const double d = (t.px - truth[f].col(t.id)).norm();
      sum2 += d * d;
      r.worst = std::max(r.worst, d);
      ++n;
    }
    ++r.frames;
  }
  r.rms = n > 0 ? std::sqrt(sum2 / n) : NAN;
  return r;
}

TEST(FrameSourceTest, ReadsTheGeneratedTexturedVideoBackToTheEndAndLkTracksIt) {
  TempDir tmp("nrmc-video-source");
  auto calibration = LoadCalibration(Write(tmp, "cam.yaml", Replace(kGood, "410.", "400.")));
  ASSERT_TRUE(calibration.ok());
  const SimulationConfig sim = TexturedWorld(calibration->intrinsics);
  const std::string video = tmp / "textured.mkv";
  const std::vector<Eigen::Matrix2Xd> truth = WriteWorldVideo(video, sim, 150);
  ASSERT_EQ(truth.size(), 150u);
  auto source = FrameSource::Open(video, *calibration);
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  EXPECT_EQ(source->fps(), 100);
  auto first = source->Next();
  ASSERT_TRUE(first.ok() && first->has_value());
  ASSERT_EQ((*first)->type(), CV_8UC1);
  ASSERT_EQ((*first)->cols, 320);
  // Lossless: frame 0's natural features are the ones camera-sim chose on its render (the truth's frame 0).
  auto chosen = SelectSurfaceFeatures(**first, 50);
  ASSERT_TRUE(chosen.ok()) << chosen.status().ToString();
  for (int i = 0; i < 50; ++i) EXPECT_LT(((*chosen)[i] - truth[0].col(i)).norm(), 1e-9) << "feature " << i;
  const LkAgainstTruth lossless = TrackBack(&*source, truth, *chosen, **first);
  EXPECT_EQ(lossless.frames, 150);
  for (int i = 0; i < 2; ++i) {  // ended, and stays so
    auto end = source->Next();
    ASSERT_TRUE(end.ok());
    EXPECT_FALSE(end->has_value());
  }
  EXPECT_EQ(source->frames_read(), 150u);

  // The same frames as H.264 (lossy): LK from the same start, against the same truth.
  const std::string lossy = tmp / "textured.mp4";
  WriteWorldVideo(lossy, sim, 150, kH264Fourcc);
  auto h264 = FrameSource::Open(lossy, *calibration);
  ASSERT_TRUE(h264.ok()) << h264.status().ToString();
  auto first_h264 = h264->Next();
  ASSERT_TRUE(first_h264.ok() && first_h264->has_value());
  const LkAgainstTruth lossy_lk = TrackBack(&*h264, truth, *chosen, **first_h264);
  std::printf("[video-source] 150 textured frames, 50 LK features against the truth: FFV1 %.3f px RMS (%.3f worst), "
              "H.264 %.3f px RMS (%.3f worst)\n",
              lossless.rms, lossless.worst, lossy_lk.rms, lossy_lk.worst);
  EXPECT_LT(lossless.rms, 0.25);
  EXPECT_LT(lossless.worst, 1.0);
  EXPECT_EQ(lossy_lk.frames, 150);
  EXPECT_LT(lossy_lk.rms, 0.25);  // LK survives H.264 too (a camera's own videos are lossy)
}

TEST(FrameSourceTest, BadSourcesAreNamed) {
  TempDir tmp("nrmc-video-source");
  auto calibration = LoadCalibration(Write(tmp, "cam.yaml", kGood));
  ASSERT_TRUE(calibration.ok());
  auto missing = FrameSource::Open(tmp / "none.mp4", *calibration);
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("video source " + tmp / "none.mp4" + ": no such file"), std::string::npos);
  auto not_video = FrameSource::Open(calibration->path, *calibration);
  ASSERT_FALSE(not_video.ok());
  EXPECT_NE(not_video.status().message().find("cannot be opened as a video"), std::string::npos) << not_video.status().message();
  auto camera = FrameSource::Open("camera:97", *calibration);
  ASSERT_FALSE(camera.ok());
  EXPECT_NE(camera.status().message().find("video source camera:97: the camera cannot be opened"), std::string::npos)
      << camera.status().message();
  // A video of another size than the calibration's: the first frame says so.
  Intrinsics big = calibration->intrinsics;
  big.width = 160;
  big.height = 120;
  big.cx = 80;
  big.cy = 60;
  WriteBlobVideo(tmp / "small.mkv", big, 5, 100);
  auto small = FrameSource::Open(tmp / "small.mkv", *calibration);
  ASSERT_TRUE(small.ok()) << small.status().ToString();
  auto f = small->Next();
  ASSERT_FALSE(f.ok());
  EXPECT_NE(f.status().message().find("frame 0 is 160 x 120, the calibration " + calibration->path + " says 320 x 240"),
            std::string::npos)
      << f.status().message();
}

}  // namespace
}  // namespace nrmc::video_source
