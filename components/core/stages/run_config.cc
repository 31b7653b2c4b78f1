#include "core/stages/run_config.h"

#include <cmath>
#include <string>

namespace nrmc {

WorldOptions WorldOptionsFor(const SimulationConfig& c) {
  WorldOptions w;
  w.object = c.object;
  w.motion = c.motion;
  w.camera = c.camera;
  w.reference_pose = c.reference_pose;
  w.working_pose = c.working_pose;
  w.rate_hz = c.frame_rate_hz;
  w.learn_seconds = c.learn_seconds;
  w.cancel_seconds = c.cancel_seconds;
  w.settle_seconds = c.settle_seconds;
  w.late_window_s = c.late_window_s;
  w.seed = c.seed;
  w.render = c.render;
  w.occlusions = c.occlusions;
  w.depth = c.depth;
  w.intrinsics_error = c.intrinsics_error;
  w.delay_frames = c.delay_frames;
  w.horizon_s = c.horizon_s;
  w.oracle = c.control.mode == ControlMode::kOracle;
  return w;
}

TrackerStageOptions TrackerOptionsFor(const SimulationConfig& c) {
  TrackerStageOptions t;
  t.tracking = c.tracker;
  t.mode = c.tracking_mode;
  t.lk = c.lk;
  t.detect = c.detect;
  t.window_px = c.detect_window_px;
  t.rate_hz = c.frame_rate_hz;
  return t;
}

LearnerStageOptions LearnerOptionsFor(const SimulationConfig& c) {
  LearnerStageOptions l;
  l.learn_frames = std::lround(c.learn_seconds * c.frame_rate_hz);
  l.rate_hz = c.frame_rate_hz;
  l.learn = c.learn;
  l.update = c.model_update;
  l.update.rank = c.learn.pca;  // the update cuts its subspace with the learning rank rule
  l.update.manifold = c.learn.manifold;
  l.min_update_frames = c.min_update_frames;
  l.max_update_frames = c.max_update_frames;
  l.min_update_interval_s = c.min_update_interval_s;
  return l;
}

PredictorStageOptions PredictorOptionsFor(const SimulationConfig& c, bool hold_for_update) {
  PredictorStageOptions p;
  p.rate_hz = c.frame_rate_hz;
  p.horizon_s = StageHorizon(c.horizon_s, c.delay_frames, c.frame_rate_hz);
  p.settle_s = c.settle_seconds;
  p.phase = c.phase;
  p.depth = c.manifold_depth;
  p.fourier_ekf = c.fourier_ekf;
  p.fourier = c.fourier;
  p.fourier.periods.min_period_s = c.learn.manifold.min_period_s;
  p.fourier.periods.max_period_s = c.learn.manifold.max_period_s;
  p.update_enabled = c.update_enabled;
  p.trigger = c.trigger;
  p.hold_for_update = hold_for_update;
  return p;
}

ServoStageOptions ServoOptionsFor(const SimulationConfig& c) {
  ServoStageOptions s;
  s.control = c.control;
  s.rate_hz = c.frame_rate_hz;
  s.delay_frames = c.delay_frames;
  return s;
}

Status ValidateSimulationConfig(const SimulationConfig& c) {
  NRMC_RETURN_IF_ERROR(c.camera.Validate());
  auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  if (!positive(c.frame_rate_hz) || c.frame_rate_hz > 10000)
    return Status::InvalidArgument("frame_rate_hz = " + std::to_string(c.frame_rate_hz) + " is out of range (0, 10000]");
  if (!positive(c.learn_seconds)) return Status::InvalidArgument("learn_seconds must be > 0");
  if (!positive(c.cancel_seconds)) return Status::InvalidArgument("cancel_seconds must be > 0");
  const double learn_frames = std::round(c.learn_seconds * c.frame_rate_hz);
  if (learn_frames < 2.0 * c.learn.manifold.knots)
    return Status::InvalidArgument("learn_seconds = " + std::to_string(c.learn_seconds) + " at " +
                                   std::to_string(c.frame_rate_hz) + " Hz gives " + std::to_string(int(learn_frames)) +
                                   " frames, too few for a " + std::to_string(c.learn.manifold.knots) +
                                   "-knot manifold (need >= 2 per knot)");
  if (!(c.settle_seconds >= 0 && c.settle_seconds < c.cancel_seconds))
    return Status::InvalidArgument("settle_seconds must be in [0, cancel_seconds)");
  if (c.delay_frames < 0 || c.delay_frames > 10000) return Status::InvalidArgument("delay_frames must be in [0, 10000]");
  if (!(c.horizon_s >= 0) || !std::isfinite(c.horizon_s)) return Status::InvalidArgument("horizon_s must be >= 0");
  if (!(c.intrinsics_error >= 0 && c.intrinsics_error < 0.5))
    return Status::InvalidArgument("intrinsics_error must be in [0, 0.5)");
  if (c.render.width != c.camera.width || c.render.height != c.camera.height)
    return Status::InvalidArgument("render size must equal the camera's image size");
  NRMC_RETURN_IF_ERROR(CheckFinite(c.reference_pose.matrix(), "reference_pose"));
  NRMC_RETURN_IF_ERROR(CheckFinite(c.working_pose.matrix(), "working_pose"));
  NRMC_RETURN_IF_ERROR(ValidateManifoldDepthOptions(c.manifold_depth));
  if (c.detect_window_px < 0) return Status::InvalidArgument("detect_window_px must be >= 0");
  for (size_t i = 0; i < c.occlusions.size(); ++i) {
    const Occlusion& o = c.occlusions[i];
    const std::string what = "occlusion[" + std::to_string(i) + "]";
    if (o.point < 0 || o.point >= c.object.num_points)
      return Status::InvalidArgument(what + ".point = " + std::to_string(o.point) + " is not an object point (0.." +
                                     std::to_string(c.object.num_points - 1) + ")");
    if (!(o.at_s >= 0 && std::isfinite(o.at_s)) || !(o.duration_s > 0 && std::isfinite(o.duration_s)))
      return Status::InvalidArgument(what + ": at_s must be >= 0 and duration_s > 0");
  }

  // Natural features need the textured surface and the other way round (docs/design.md, "Natural features").
  if ((c.render.mode == RenderOptions::Mode::kTextured) != (c.tracking_mode == TrackingMode::kLk))
    return Status::InvalidArgument(
        "camera_sim.render.mode TEXTURED goes with feature_tracker.tracking.mode LK, BLOBS with BLOBS");
  if (c.update_enabled) {
    UpdateTriggerOptions trigger = c.trigger;
    if (trigger.window_frames == 0) trigger.window_frames = 1;  // one period, set with the first model
    NRMC_RETURN_IF_ERROR(ValidateUpdateTriggerOptions(trigger));
    if (c.min_update_frames < 1 || c.max_update_frames < c.min_update_frames)
      return Status::InvalidArgument("update frames: need 1 <= min_update_frames <= max_update_frames");
    if (!(c.min_update_interval_s >= 0 && std::isfinite(c.min_update_interval_s)))
      return Status::InvalidArgument("min_update_interval_s must be finite and >= 0");
  }
  return ValidateControlOptions(c.control);
}

}  // namespace nrmc
