#include "video_source/calibration.h"

#include <cmath>
#include <exception>
#include <filesystem>

#include <opencv2/core.hpp>

namespace nrmc::video_source {
namespace {

Status Bad(const std::string& path, const std::string& what) {
  return Status::InvalidArgument("calibration " + path + ": " + what);
}

}  // namespace

Result<Calibration> LoadCalibration(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return Bad(path, "no such file");
  Calibration c;
  c.path = path;
  try {
    cv::FileStorage fs(path, cv::FileStorage::READ);
    if (!fs.isOpened()) return Bad(path, "cannot be read as OpenCV YAML, XML or JSON");
    const auto integer = [&](const char* key, int* out) -> Status {
      const cv::FileNode n = fs[key];
      if (n.empty()) return Bad(path, std::string("no ") + key);
      if (!n.isInt()) return Bad(path, std::string(key) + " is not an integer");
      *out = static_cast<int>(n);
      if (*out <= 0) return Bad(path, std::string(key) + " " + std::to_string(*out) + " is not positive");
      return Status::Ok();
    };
    NRMC_RETURN_IF_ERROR(integer("image_width", &c.intrinsics.width));
    NRMC_RETURN_IF_ERROR(integer("image_height", &c.intrinsics.height));
    const cv::FileNode km = fs["camera_matrix"];
    if (km.empty()) return Bad(path, "no camera_matrix");
    cv::Mat K;
    km >> K;
    if (K.rows != 3 || K.cols != 3)
      return Bad(path, "camera_matrix is " + std::to_string(K.rows) + " x " + std::to_string(K.cols) + ", not 3 x 3");
    K.convertTo(K, CV_64F);
    const double fx = K.at<double>(0, 0), fy = K.at<double>(1, 1), cx = K.at<double>(0, 2), cy = K.at<double>(1, 2);
    if (!(std::isfinite(fx) && fx > 0 && std::isfinite(fy) && fy > 0))
      return Bad(path, "camera_matrix: fx and fy must be finite and positive");
    if (!std::isfinite(cx) || !std::isfinite(cy)) return Bad(path, "camera_matrix: cx and cy must be finite");
    if (K.at<double>(2, 0) != 0 || K.at<double>(2, 1) != 0 || K.at<double>(2, 2) != 1)
      return Bad(path, "camera_matrix: the last row must be 0 0 1");
    if (K.at<double>(0, 1) != 0) return Bad(path, "camera_matrix: a skew (row 1, column 2) is not supported");
    c.intrinsics.fx = fx;
    c.intrinsics.fy = fy;
    c.intrinsics.cx = cx;
    c.intrinsics.cy = cy;
    const cv::FileNode dn = fs["distortion_coefficients"];
    if (!dn.empty()) {
      cv::Mat d;
      dn >> d;
      const int n = static_cast<int>(d.total());
      if (d.empty() || (d.rows != 1 && d.cols != 1) || (n != 4 && n != 5 && n != 8 && n != 12 && n != 14))
        return Bad(path, "distortion_coefficients has " + std::to_string(n) + " values (4, 5, 8, 12 or 14)");
      d.convertTo(d, CV_64F);
      bool any = false;
      for (int i = 0; i < n; ++i) {
        const double v = d.ptr<double>()[i];
        if (!std::isfinite(v)) return Bad(path, "distortion_coefficients[" + std::to_string(i) + "] is not finite");
        any = any || v != 0;
        c.distortion.push_back(v);
      }
      if (!any) c.distortion.clear();  // all zero: none
    }
  } catch (const cv::Exception& e) {
    return Bad(path, std::string("does not parse: ") + e.what());
  } catch (const std::exception& e) {
    return Bad(path, std::string("does not parse: ") + e.what());
  }
  if (Status s = c.intrinsics.Validate(); !s.ok()) return Bad(path, s.message());
  return c;
}

}  // namespace nrmc::video_source
