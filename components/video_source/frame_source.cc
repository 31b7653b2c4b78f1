#include "video_source/frame_source.h"

#include <exception>
#include <filesystem>
#include <regex>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

namespace nrmc::video_source {

FrameSource::FrameSource(FrameSource&&) noexcept = default;
FrameSource& FrameSource::operator=(FrameSource&&) noexcept = default;
FrameSource::~FrameSource() = default;

Result<FrameSource> FrameSource::Open(const std::string& source, const Calibration& calibration) {
  FrameSource s;
  s.source_ = source;
  s.calibration_ = calibration;
  s.capture_ = std::make_unique<cv::VideoCapture>();
  std::smatch m;
  static const std::regex camera("^(?:camera:|/dev/video)([0-9]+)$");
  const bool is_camera = std::regex_match(source, m, camera);
  try {
    if (is_camera) {
      if (!s.capture_->open(std::stoi(m[1].str()), cv::CAP_V4L2) && !s.capture_->open(std::stoi(m[1].str()), cv::CAP_ANY))
        return Status::Io("video source " + source + ": the camera cannot be opened (no such device, or busy)");
      s.capture_->set(cv::CAP_PROP_FRAME_WIDTH, calibration.intrinsics.width);
      s.capture_->set(cv::CAP_PROP_FRAME_HEIGHT, calibration.intrinsics.height);
    } else {
      std::error_code ec;
      if (!std::filesystem::is_regular_file(source, ec)) return Status::Io("video source " + source + ": no such file");
      if (!s.capture_->open(source, cv::CAP_FFMPEG))
        return Status::Io("video source " + source + ": cannot be opened as a video (OpenCV's FFmpeg back-end)");
    }
    s.fps_ = s.capture_->get(cv::CAP_PROP_FPS);
  } catch (const std::exception& e) {
    return Status::Io("video source " + source + ": cannot be opened: " + e.what());
  }
  if (!(s.fps_ > 0 && s.fps_ < 1e4)) s.fps_ = 0;
  if (!calibration.distortion.empty()) {
    const Intrinsics& k = calibration.intrinsics;
    const cv::Matx33d K(k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
    cv::initUndistortRectifyMap(K, calibration.distortion, cv::noArray(), K, cv::Size(k.width, k.height), CV_16SC2,
                                s.map1_, s.map2_);
  }
  return s;
}

Result<std::optional<cv::Mat>> FrameSource::Next() {
  if (ended_) return std::optional<cv::Mat>();
  cv::Mat frame, gray;
  try {
    if (!capture_->read(frame) || frame.empty()) {
      ended_ = true;
      return std::optional<cv::Mat>();
    }
    const Intrinsics& k = calibration_.intrinsics;
    if (frame.cols != k.width || frame.rows != k.height)
      return Status::InvalidArgument("video source " + source_ + ": frame " + std::to_string(frames_) + " is " +
                                     std::to_string(frame.cols) + " x " + std::to_string(frame.rows) + ", the calibration " +
                                     calibration_.path + " says " + std::to_string(k.width) + " x " + std::to_string(k.height));
    if (frame.channels() == 3) {
      cv::cvtColor(frame, gray, cv::COLOR_BGR2GRAY);
    } else if (frame.channels() == 4) {
      cv::cvtColor(frame, gray, cv::COLOR_BGRA2GRAY);
    } else {
      gray = frame;
    }
    if (gray.depth() != CV_8U) gray.convertTo(gray, CV_8U);
    if (!map1_.empty()) {
      cv::Mat undistorted;
      cv::remap(gray, undistorted, map1_, map2_, cv::INTER_LINEAR);
      gray = undistorted;
    }
  } catch (const std::exception& e) {
    return Status::Internal("video source " + source_ + ": frame " + std::to_string(frames_) + ": " + e.what());
  }
  ++frames_;
  return std::optional<cv::Mat>(gray.isContinuous() ? gray : gray.clone());
}

}  // namespace nrmc::video_source
