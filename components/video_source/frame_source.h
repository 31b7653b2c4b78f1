// Frames of a video file or a camera (cv::VideoCapture: OpenCV's FFmpeg,
// V4L2 and GStreamer back-ends in Debian) as the mono8 images of the image
// topic, checked against the calibration's size and undistorted with its
// coefficients (the pinhole K stays: docs/design.md, "Real video in").
// Thread-compatible (one object per thread).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include <opencv2/core.hpp>

#include "core/status.h"
#include "video_source/calibration.h"

namespace cv {
class VideoCapture;
}

namespace nrmc::video_source {

class FrameSource {
 public:
  // `source`: a video file, or a camera: "camera:N" or "/dev/videoN" (V4L2).
  // Errors naming the source: a file that does not exist, a file or camera
  // that cannot be opened.
  static Result<FrameSource> Open(const std::string& source, const Calibration& calibration);
  FrameSource(FrameSource&&) noexcept;
  FrameSource& operator=(FrameSource&&) noexcept;
  ~FrameSource();

  // The next frame, mono8 of the calibration's size (undistorted if it has
  // distortion); nullopt once the video has ended (or the camera delivers no
  // more), and so on every call after. Errors naming the source and the frame:
  // a size other than the calibration's.
  Result<std::optional<cv::Mat>> Next();

  // The container's or camera's frame rate (0 when it does not say).
  double fps() const { return fps_; }
  uint64_t frames_read() const { return frames_; }
  const std::string& source() const { return source_; }

 private:
  FrameSource() = default;
  std::unique_ptr<cv::VideoCapture> capture_;
  Calibration calibration_;
  cv::Mat map1_, map2_;  // undistortion maps (empty: none)
  std::string source_;
  double fps_ = 0;
  uint64_t frames_ = 0;
  bool ended_ = false;
};

}  // namespace nrmc::video_source
