// ComposeWarnings (see config.h): the checks a valid compose file may fail.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "config/config.h"
#include "core/camera.h"
#include "core/motion.h"

namespace nrmc::config {
namespace {

std::string Fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

// The first time (at the frame times of learning) a point of the motion is
// outside the true camera's image at the reference pose, if any. The camera
// stays at the reference pose while learning, so what leaves the image there
// is lost for good and the run fails (docs/design.md, "Failing fast").
std::optional<std::string> LeavesTheImage(const Compose& compose) {
  const CameraSimConfig& sim = compose.camera_sim();
  // A textured surface's points are picked on the reference frame's image, in
  // its central half (docs/design.md, "Natural features"), not the object's
  // grid; only the run knows them, and its tracker reports a loss.
  if (sim.render().mode() == RenderConfig::TEXTURED) return std::nullopt;
  const ::nrmc::ObjectConfig object = ToCore(sim.object());
  auto motion = ::nrmc::MakeMotion(ToCore(sim.motion()), object);
  if (!motion.ok()) return std::nullopt;  // an error of validation, not a warning
  const ::nrmc::Intrinsics k = ToCore(sim.camera());
  const ::nrmc::Pose T_cw = ToCore(sim.reference_pose());
  const double rate = compose.run().rate_hz(), learn = compose.run().learn_seconds();
  // Every frame of learning, or (a long run, many points) at most max_samples
  // evenly spaced: a few million projections at most, milliseconds.
  const double max_samples = std::clamp(2e7 / (*motion)->size(), 2000.0, 1e5);
  const double frames = std::round(learn * rate);  // the learner's count
  const double step = frames <= max_samples ? 1.0 / rate : learn / max_samples;
  const long samples = static_cast<long>(std::min(frames, max_samples));
  for (long s = 0; s < samples; ++s) {
    const double t = static_cast<double>(s) * step;
    const Eigen::Matrix3Xd points_c = ::nrmc::ToCamera(T_cw, (*motion)->Points(t));
    std::optional<std::string> first;
    int others = 0;
    for (Eigen::Index i = 0; i < points_c.cols(); ++i) {
      std::string where;
      const Eigen::Vector3d p = points_c.col(i);
      if (!(p.z() > 1e-6)) {
        where = "goes behind the camera at t = " + Fixed(t, 2) + " s (depth " + Fixed(p.z(), 3) + " m)";
      } else {
        const double u = k.fx * p.x() / p.z() + k.cx, v = k.fy * p.y() / p.z() + k.cy;
        if (!(u >= 0 && u < k.width)) {
          where = "leaves the image at t = " + Fixed(t, 2) + " s (u = " + Fixed(u, 1) + " px, width " +
                  std::to_string(k.width) + ")";
        } else if (!(v >= 0 && v < k.height)) {
          where = "leaves the image at t = " + Fixed(t, 2) + " s (v = " + Fixed(v, 1) + " px, height " +
                  std::to_string(k.height) + ")";
        }
      }
      if (where.empty()) continue;
      if (first) {
        ++others;
      } else {
        first = "camera_sim.motion: point " + std::to_string(i) + " " + where;
      }
    }
    if (!first) continue;
    if (others > 0) *first += " with " + std::to_string(others) + (others == 1 ? " other point" : " other points");
    return *first + " seen from the reference pose; the tracker will lose it and the run fail";
  }
  return std::nullopt;
}

}  // namespace

std::vector<std::string> ComposeWarnings(const Compose& compose) {
  std::vector<std::string> warnings;
  if (std::optional<std::string> w = LeavesTheImage(compose)) warnings.push_back(std::move(*w));
  return warnings;
}

}  // namespace nrmc::config
