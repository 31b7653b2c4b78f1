// video_source: the calibration file (OpenCV's YAML) and the frames of a video
// (docs/design.md, "Real video in"). The video is one the test makes: the
// oscillatory motion's blobs rendered by core/render.h at the reference pose
// and written with cv::VideoWriter (H.264, avc1), never a download. Read back,
// every frame's blobs are where they were rendered (to the codec's loss, the
// figure printed), the video ends with nullopt, and each bad input -- a
// missing or malformed calibration, a size that differs, a file or camera that
// cannot be opened -- is an error naming it. No DDS.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/camera.h"
#include "core/detect.h"
#include "blob_video.h"
#include "temp_dir.h"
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

// The test's video: the default oscillatory motion's blobs at the reference pose.
struct Truth {
  std::vector<std::vector<Eigen::Vector2d>> centres;  // per frame
};
Truth MakeVideo(const std::string& path, const Intrinsics& k, int frames, double rate_hz) {
  return {WriteBlobVideo(path, k, frames, rate_hz)};
}

TEST(FrameSourceTest, ReadsTheGeneratedVideoBackToTheEnd) {
  TempDir tmp("nrmc-video-source");
  auto calibration = LoadCalibration(Write(tmp, "cam.yaml", Replace(kGood, "410.", "400.")));
  ASSERT_TRUE(calibration.ok());
  const std::string video = tmp / "oscillatory.mp4";
  const Truth truth = MakeVideo(video, calibration->intrinsics, 150, 100);
  auto source = FrameSource::Open(video, *calibration);
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  EXPECT_EQ(source->fps(), 100);
  double sum2 = 0, worst = 0;
  int n = 0;
  for (size_t f = 0; f < truth.centres.size(); ++f) {
    auto frame = source->Next();
    ASSERT_TRUE(frame.ok()) << frame.status().ToString();
    ASSERT_TRUE(frame->has_value()) << "the video ended at frame " << f;
    ASSERT_EQ((*frame)->type(), CV_8UC1);
    ASSERT_EQ((*frame)->cols, 320);
    auto blobs = DetectBlobs(**frame, DetectOptions{});
    ASSERT_TRUE(blobs.ok());
    ASSERT_EQ(blobs->size(), 4u) << "frame " << f;
    for (const Eigen::Vector2d& c : truth.centres[f]) {
      double best = 1e9;
      for (const Detection& d : *blobs) best = std::min(best, (d.center_px - c).norm());
      sum2 += best * best;
      worst = std::max(worst, best);
      ++n;
    }
  }
  const double rms = std::sqrt(sum2 / n);
  std::printf("[video-source] 150 frames back from H.264: blob centres %.3f px RMS, %.3f px at worst\n", rms, worst);
  EXPECT_LT(rms, 0.25);
  EXPECT_LT(worst, 1.0);
  for (int i = 0; i < 2; ++i) {  // ended, and stays so
    auto end = source->Next();
    ASSERT_TRUE(end.ok());
    EXPECT_FALSE(end->has_value());
  }
  EXPECT_EQ(source->frames_read(), 150u);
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
  MakeVideo(tmp / "small.mp4", big, 5, 100);
  auto small = FrameSource::Open(tmp / "small.mp4", *calibration);
  ASSERT_TRUE(small.ok()) << small.status().ToString();
  auto f = small->Next();
  ASSERT_FALSE(f.ok());
  EXPECT_NE(f.status().message().find("frame 0 is 160 x 120, the calibration " + calibration->path + " says 320 x 240"),
            std::string::npos)
      << f.status().message();
}

}  // namespace
}  // namespace nrmc::video_source
