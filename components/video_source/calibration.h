// A camera's calibration from OpenCV's YAML (or XML/JSON) format, as
// OpenCV's calibration tools write it (cv::FileStorage): image_width,
// image_height, camera_matrix (3 x 3: fx 0 cx; 0 fy cy; 0 0 1) and
// distortion_coefficients (4, 5, 8, 12 or 14 values, k1 k2 p1 p2 [k3 ...];
// optional: none means no distortion). For real video in place of camera-sim
// (docs/design.md, "Real video in"): the intrinsics every algorithm uses.
// Pure functions.
#pragma once

#include <string>
#include <vector>

#include "core/camera.h"
#include "core/status.h"

namespace nrmc::video_source {

struct Calibration {
  Intrinsics intrinsics;              // fx, fy, cx, cy, width, height
  std::vector<double> distortion;     // empty: none
  std::string path;                   // where it came from, for messages
};

// Errors (InvalidArgument, naming the file and the field): a missing or
// unreadable file, one that does not parse, a missing field, a camera_matrix
// that is not 3 x 3 with positive finite fx, fy, finite cx, cy and the last
// row 0 0 1, a size not positive, a distortion of another length or not finite.
Result<Calibration> LoadCalibration(const std::string& path);

}  // namespace nrmc::video_source
