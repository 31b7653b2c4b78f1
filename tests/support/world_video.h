// A video for the tests of real video in (docs/design.md, "Real video in"):
// the frames camera-sim renders for a run (core/stages/camera_world.h, the
// same CameraWorld: its object, motion, render mode -- the textured surface
// of core/surface or the blobs -- and per-frame noise seed), all at the
// reference pose (the camera never moves: every frame a learning frame),
// written with cv::VideoWriter -- generated, never downloaded -- and an
// OpenCV calibration file for its camera.
//
// The codec: FFV1 in Matroska (kLosslessFourcc, a .mkv path), lossless (the
// frames read back are the rendered ones, bit for bit) and built into
// Debian's libavcodec, so the video differs from camera-sim's images only by
// the run it is part of; kH264Fourcc (avc1, a .mp4 path) is the lossy one the
// tests measure LK against (tests/video_source). Header-only; link nrmc_core
// and nrmc::opencv_videoio.
#pragma once

#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include "core/camera.h"
#include "core/stages/camera_world.h"
#include "core/stages/run_config.h"

namespace nrmc {

inline const int kLosslessFourcc = cv::VideoWriter::fourcc('F', 'F', 'V', '1');
inline const int kH264Fourcc = cv::VideoWriter::fourcc('a', 'v', 'c', '1');

// Writes `frames` frames of `sim`'s world at its rate; returns the object
// points' true projections, per frame (the judge's truth: on the textured
// surface, the surface points under the reference frame's natural features).
inline std::vector<Eigen::Matrix2Xd> WriteWorldVideo(const std::string& path, SimulationConfig sim, int frames,
                                                     int fourcc = kLosslessFourcc) {
  std::vector<Eigen::Matrix2Xd> truth;
  sim.learn_seconds = frames / sim.frame_rate_hz + 1;  // every frame learning, at the reference pose
  sim.render.width = sim.camera.width;
  sim.render.height = sim.camera.height;
  auto world = CameraWorld::Make(WorldOptionsFor(sim));
  EXPECT_TRUE(world.ok()) << world.status().ToString();
  if (!world.ok()) return truth;
  cv::VideoWriter w(path, cv::CAP_FFMPEG, fourcc, sim.frame_rate_hz, cv::Size(sim.camera.width, sim.camera.height),
                    false);
  EXPECT_TRUE(w.isOpened()) << "cv::VideoWriter cannot write " << path;
  for (int f = 0; f < frames; ++f) {
    auto frame = (*world)->Render();
    EXPECT_TRUE(frame.ok()) << frame.status().ToString();
    if (!frame.ok()) return truth;
    w.write(frame->image);
    truth.push_back(frame->true_px);
    (*world)->Advance(Vector6d::Zero(), false);
  }
  return truth;
}

// The default oscillatory motion's four blobs (camera-sim's default render) for camera k.
inline std::vector<Eigen::Matrix2Xd> WriteBlobVideo(const std::string& path, const Intrinsics& k, int frames,
                                                    double rate_hz, int fourcc = kLosslessFourcc) {
  SimulationConfig sim;
  sim.camera = k;
  sim.frame_rate_hz = rate_hz;
  return WriteWorldVideo(path, sim, frames, fourcc);
}

// An OpenCV calibration file (as its calibration tools write it) for K, no distortion.
inline void WriteCalibration(const std::string& path, const Intrinsics& k) {
  cv::FileStorage fs(path, cv::FileStorage::WRITE);
  fs << "image_width" << k.width << "image_height" << k.height;
  fs << "camera_matrix" << cv::Mat(cv::Matx33d(k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1));
  fs << "distortion_coefficients" << cv::Mat(cv::Matx<double, 1, 5>(0, 0, 0, 0, 0));
}

}  // namespace nrmc
