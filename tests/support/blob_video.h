// A video for the tests of real video in (docs/design.md, "Real video in"):
// the blobs of a motion (core/motion.h) seen from the reference pose (the
// identity), rendered by core/render.h as camera-sim renders them and written
// with cv::VideoWriter (H.264, avc1) -- generated, never downloaded -- and an
// OpenCV calibration file for its camera. Header-only; link nrmc_core and
// nrmc::opencv_videoio.
#pragma once

#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include "core/camera.h"
#include "core/motion.h"
#include "core/render.h"

namespace nrmc {

// The rendered centres, per frame.
inline std::vector<std::vector<Eigen::Vector2d>> WriteBlobVideo(const std::string& path, const Intrinsics& k, int frames,
                                                                double rate_hz, const MotionConfig& motion_config = {},
                                                                const ObjectConfig& object = {}) {
  std::vector<std::vector<Eigen::Vector2d>> truth;
  auto motion = MakeMotion(motion_config, object);
  EXPECT_TRUE(motion.ok());
  if (!motion.ok()) return truth;
  cv::VideoWriter w(path, cv::VideoWriter::fourcc('a', 'v', 'c', '1'), rate_hz, cv::Size(k.width, k.height), false);
  EXPECT_TRUE(w.isOpened()) << "cv::VideoWriter cannot write " << path << " with avc1";
  RenderOptions ro;
  ro.width = k.width;
  ro.height = k.height;
  for (int f = 0; f < frames; ++f) {
    auto px = ProjectPixels(k, Pose::Identity(), (*motion)->Points(f / rate_hz));
    EXPECT_TRUE(px.ok());
    if (!px.ok()) return truth;
    std::vector<Eigen::Vector2d> c;
    for (int i = 0; i < px->cols(); ++i) c.push_back(px->col(i));
    auto img = RenderBlobs(c, ro, 1);
    EXPECT_TRUE(img.ok());
    if (!img.ok()) return truth;
    w.write(*img);
    truth.push_back(std::move(c));
  }
  return truth;
}

// An OpenCV calibration file (as its calibration tools write it) for K, no distortion.
inline void WriteCalibration(const std::string& path, const Intrinsics& k) {
  cv::FileStorage fs(path, cv::FileStorage::WRITE);
  fs << "image_width" << k.width << "image_height" << k.height;
  fs << "camera_matrix" << cv::Mat(cv::Matx33d(k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1));
  fs << "distortion_coefficients" << cv::Mat(cv::Matx<double, 1, 5>(0, 0, 0, 0, 0));
}

}  // namespace nrmc
