// Schema messages -> core library structs.
//
// One function per message; each field maps to the core field of the same
// meaning. An optional Vec3 sub-message that is not set keeps the core
// default (the schema cannot give a message field a default), every scalar
// takes the schema's value, whose default equals the core's.
#include <Eigen/Core>

#include "config/config.h"

namespace nrmc::config {

namespace {

Eigen::Vector3d ToEigen(const Vec3& v) { return Eigen::Vector3d(v.x(), v.y(), v.z()); }

}  // namespace

::nrmc::ObjectConfig ToCore(const ObjectConfig& c) {
  ::nrmc::ObjectConfig o;
  o.num_points = c.num_points();
  o.size_m = c.size_m();
  if (c.has_center_w()) o.center_w = ToEigen(c.center_w());
  return o;
}

::nrmc::MotionConfig ToCore(const MotionConfig& c) {
  ::nrmc::MotionConfig m;
  m.kind = c.kind();
  m.seed = c.seed();
  m.frequency_hz = c.frequency_hz();
  m.amplitude_deg = c.amplitude_deg();
  if (c.has_pivot_offset_m()) m.pivot_offset_m = ToEigen(c.pivot_offset_m());
  if (c.has_axis_w()) m.axis_w = ToEigen(c.axis_w());
  m.scale_amplitude = c.scale_amplitude();
  m.snr_db = c.snr_db();
  m.noise_rate_hz = c.noise_rate_hz();
  m.heart_rate_hz = c.heart_rate_hz();
  m.heart_rate_variability = c.heart_rate_variability();
  m.heart_scale_amplitude = c.heart_scale_amplitude();
  m.respiration_hz = c.respiration_hz();
  m.respiration_amplitude_m = c.respiration_amplitude_m();
  m.respiration_modulation = c.respiration_modulation();
  m.heart_twist_deg = c.heart_twist_deg();
  m.wave_amplitude_m = c.wave_amplitude_m();
  m.wave_length_m = c.wave_length_m();
  if (c.has_change()) {
    const MotionChange& ch = c.change();
    m.change.at_s = ch.at_s();
    m.change.transition_s = ch.transition_s();
    m.change.amplitude_scale = ch.amplitude_scale();
    m.change.frequency_scale = ch.frequency_scale();
    m.change.new_mode_amplitude = ch.new_mode_amplitude();
  }
  return m;
}

::nrmc::Intrinsics ToCore(const CameraModel& c) {
  ::nrmc::Intrinsics k;
  k.fx = c.fx();
  k.fy = c.fy();
  k.cx = c.cx();
  k.cy = c.cy();
  k.width = c.width();
  k.height = c.height();
  return k;
}

::nrmc::Pose ToCore(const PoseConfig& c) {
  return ::nrmc::MakePose(ToEigen(c.rotation_rad()), ToEigen(c.translation_m()));
}

::nrmc::RenderOptions ToCore(const RenderConfig& c, const CameraModel& camera) {
  ::nrmc::RenderOptions r;
  r.width = camera.width();
  r.height = camera.height();
  r.blob_radius_px = c.blob_radius_px();
  r.background = c.background();
  r.peak = c.peak();
  r.noise_sigma = c.noise_sigma();
  r.blur_sigma_px = c.blur_sigma_px();
  r.mode = c.mode() == RenderConfig::TEXTURED ? ::nrmc::RenderOptions::Mode::kTextured
                                              : ::nrmc::RenderOptions::Mode::kBlobs;  // UNSPECIFIED: rejected before
  const SurfaceConfig& s = c.surface();
  r.surface.mesh_cells = s.mesh_cells();
  r.surface.texture_px = s.texture_px();
  r.surface.texture_seed = s.texture_seed();
  r.surface.ambient = s.ambient();
  r.surface.diffuse = s.diffuse();
  r.surface.specular = s.specular();
  r.surface.shininess = s.shininess();
  r.surface.light_circle_hz = s.light_circle_hz();
  r.surface.blur_samples = s.blur_samples();
  r.surface.exposure_s = s.exposure_s();
  return r;
}

::nrmc::DetectOptions ToCore(const DetectConfig& c) {
  ::nrmc::DetectOptions d;
  d.background = c.background();
  d.threshold = c.threshold();
  d.min_area_px = c.min_area_px();
  d.max_area_px = c.max_area_px();
  return d;
}

::nrmc::TrackerOptions ToCore(const TrackingConfig& c) {
  ::nrmc::TrackerOptions t;
  t.gate_px = c.gate_px();
  t.init_gate_px = c.init_gate_px();
  t.gate_growth_px = c.gate_growth_px();
  t.max_lost_frames = c.max_lost_frames();
  t.coast_velocity_damping = c.coast_velocity_damping();
  t.velocity_smoothing = c.velocity_smoothing();
  t.covariance_gate = c.gate() != TrackingConfig::FIXED;  // GATE_UNSPECIFIED: rejected before
  t.gate_chi2 = c.gate_chi2();
  t.accel_sigma_px = c.accel_sigma_px();
  t.min_noise_px = c.min_noise_px();
  t.noise_smoothing = c.noise_smoothing();
  t.min_gate_px = c.min_gate_px();
  t.max_gate_px = c.max_gate_px();
  return t;
}

::nrmc::LkOptions ToCore(const LkConfig& c, int max_lost_frames) {
  ::nrmc::LkOptions l;
  l.window_px = c.window_px();
  l.pyramid_levels = c.pyramid_levels();
  l.max_fb_error_px = c.max_fb_error_px();
  l.max_flow_deviation_px = c.max_flow_deviation_px();
  l.neighbours = c.neighbours();
  l.reacquire_gate_px = c.reacquire_gate_px();
  l.max_lost_frames = max_lost_frames;
  return l;
}

::nrmc::LearnOptions ToCore(const PcaConfig& pca, const ManifoldConfig& manifold) {
  ::nrmc::LearnOptions l;
  l.pca.theta = pca.theta();
  l.pca.max_residual_rms = pca.max_residual_rms();
  l.pca.noise_floor_factor = pca.noise_floor_factor();
  l.pca.max_k = pca.max_k();
  l.manifold.knots = manifold.knots();
  l.manifold.smoothing = manifold.smoothing();
  l.manifold.min_period_s = manifold.min_period_s();
  l.manifold.max_period_s = manifold.max_period_s();
  l.manifold.refine_period = manifold.refine_period();
  l.rhythms = manifold.rhythms();
  l.torus.knots_fast = manifold.knots_fast();
  l.torus.knots_slow = manifold.knots_slow();
  l.torus.smoothing = manifold.torus_smoothing();
  return l;
}

::nrmc::PhaseTrackerOptions ToCore(const PhaseTrackerConfig& c) {
  ::nrmc::PhaseTrackerOptions p;
  p.gate_cycles = c.gate_cycles();
  p.rate_noise = c.rate_noise();
  p.phase_noise = c.phase_noise();
  p.min_measurement_sigma = c.min_measurement_sigma();
  p.sigma_smoothing = c.sigma_smoothing();
  p.reacquire_distance = c.reacquire_distance();
  p.reacquire_frames = c.reacquire_frames();
  p.window_frames = c.window_frames();
  p.rate_tolerance = c.rate_tolerance();
  p.huber_delta = c.huber_delta();
  return p;
}

::nrmc::ManifoldDepthOptions ToCore(const ManifoldDepthConfig& c) {
  ::nrmc::ManifoldDepthOptions d;
  d.parallax = c.method() != ManifoldDepthConfig::PAPER;  // METHOD_UNSPECIFIED: rejected before
  d.bins = c.bins();
  d.prior_relative_sigma = c.prior_relative_sigma();
  d.image_sigma = c.image_sigma();
  d.memory = c.memory();
  return d;
}

::nrmc::ControlOptions ToCore(const ControlConfig& c) {
  ::nrmc::ControlOptions o;
  o.mode = ToCore(c.mode());
  o.gain = c.gain();
  o.max_linear_mps = c.max_linear_mps();
  o.max_angular_radps = c.max_angular_radps();
  o.damping = c.damping();
  return o;
}

::nrmc::DepthConfig ToCore(const DepthConfig& c) {
  ::nrmc::DepthConfig d;
  switch (c.source()) {
    case DepthConfig::MODEL: d.source = "model"; break;
    case DepthConfig::SENSOR: d.source = "sensor"; break;
    default: d.source = "unspecified"; break;  // rejected by the core (and by the validators before)
  }
  d.relative_error = c.relative_error();
  d.seed = c.seed();
  return d;
}

::nrmc::ControlMode ToCore(ControlMode mode) {
  switch (mode) {
    case PASSIVE: return ::nrmc::ControlMode::kPassive;
    case FEEDBACK: return ::nrmc::ControlMode::kFeedback;
    case ORACLE: return ::nrmc::ControlMode::kOracle;
    case PREDICTIVE:
    default: return ::nrmc::ControlMode::kPredictive;  // MODE_UNSPECIFIED: rejected by the validators
  }
}

::nrmc::UpdateTriggerOptions ToCore(const UpdateTriggerConfig& c) {
  ::nrmc::UpdateTriggerOptions o;
  o.threshold_px = c.threshold_px();
  o.rearm_px = c.rearm_px();
  o.window_frames = c.window_frames();
  o.request_frames = c.request_frames();
  o.cooldown_s = c.cooldown_s();
  o.relative_threshold = c.relative_threshold();
  return o;
}

::nrmc::ModelUpdateOptions ToCore(const ModelUpdateConfig& c, const PcaConfig& pca, const ManifoldConfig& manifold) {
  const ::nrmc::LearnOptions learn = ToCore(pca, manifold);
  ::nrmc::ModelUpdateOptions o;
  o.pca.forgetting = c.forgetting();
  o.rank = learn.pca;
  o.manifold = learn.manifold;
  o.prior_weight = c.prior_weight();
  o.min_periods = c.min_periods();
  return o;
}

Result<::nrmc::SimulationConfig> ToSimulationConfig(const Compose& compose) {
  const Run& run = compose.run();
  const CameraSimConfig& sim = compose.camera_sim();
  if (compose.servo_controller().control().mode() == MODE_UNSPECIFIED)
    return Status::InvalidArgument("field servo_controller.control.mode: MODE_UNSPECIFIED has no core equivalent");
  if (sim.depth().source() == DepthConfig::SOURCE_UNSPECIFIED)
    return Status::InvalidArgument("field camera_sim.depth.source: SOURCE_UNSPECIFIED has no core equivalent");
  if (compose.feature_tracker().tracking().gate() == TrackingConfig::GATE_UNSPECIFIED)
    return Status::InvalidArgument("field feature_tracker.tracking.gate: GATE_UNSPECIFIED has no core equivalent");
  if (compose.predictor().depth().method() == ManifoldDepthConfig::METHOD_UNSPECIFIED)
    return Status::InvalidArgument("field predictor.depth.method: METHOD_UNSPECIFIED has no core equivalent");
  if (compose.predictor().method() == PredictorConfig::METHOD_UNSPECIFIED)
    return Status::InvalidArgument("field predictor.method: METHOD_UNSPECIFIED has no core equivalent");

  if (sim.render().mode() == RenderConfig::MODE_UNSPECIFIED)
    return Status::InvalidArgument("field camera_sim.render.mode: MODE_UNSPECIFIED has no core equivalent");
  if (compose.feature_tracker().tracking().mode() == TrackingConfig::MODE_UNSPECIFIED)
    return Status::InvalidArgument("field feature_tracker.tracking.mode: MODE_UNSPECIFIED has no core equivalent");
  if (compose.feature_tracker().tracking().lk().window_px() % 2 == 0)
    return Status::InvalidArgument("field feature_tracker.tracking.lk.window_px: " +
                                   std::to_string(compose.feature_tracker().tracking().lk().window_px()) +
                                   " must be odd");
  ::nrmc::SimulationConfig s;
  s.object = ToCore(sim.object());
  s.motion = ToCore(sim.motion());
  s.camera = ToCore(sim.camera());
  s.reference_pose = ToCore(sim.reference_pose());
  s.working_pose = sim.has_working_pose() ? ToCore(sim.working_pose()) : s.reference_pose;
  s.frame_rate_hz = run.rate_hz();
  s.learn_seconds = run.learn_seconds();
  s.cancel_seconds = run.cancel_seconds();
  s.settle_seconds = run.settle_seconds();
  s.seed = run.seed();
  s.render = ToCore(sim.render(), sim.camera());
  for (const Occlusion& o : sim.occlusion())
    s.occlusions.push_back({.point = o.point(), .at_s = o.at_s(), .duration_s = o.duration_s()});
  s.detect = ToCore(compose.feature_tracker().detect());
  s.tracker = ToCore(compose.feature_tracker().tracking());
  s.tracking_mode = compose.feature_tracker().tracking().mode() == TrackingConfig::LK ? ::nrmc::TrackingMode::kLk
                                                                                    : ::nrmc::TrackingMode::kBlobs;
  s.lk = ToCore(compose.feature_tracker().tracking().lk(), s.tracker.max_lost_frames);
  s.learn = ToCore(compose.manifold_learner().pca(), compose.manifold_learner().manifold());
  s.phase = ToCore(compose.predictor().phase());
  s.manifold_depth = ToCore(compose.predictor().depth());
  s.fourier_ekf = compose.predictor().method() == PredictorConfig::FOURIER_EKF;
  {
    const FourierEkfConfig& f = compose.predictor().fourier_ekf();
    s.fourier.fast_harmonics = f.fast_harmonics();
    s.fourier.slow_harmonics = f.slow_harmonics();
    s.fourier.rate_noise = f.rate_noise();
    s.fourier.phase_noise = f.phase_noise();
    s.fourier.coefficient_noise = f.coefficient_noise();
  }
  s.control = ToCore(compose.servo_controller().control());
  s.depth = ToCore(sim.depth());
  s.intrinsics_error = run.intrinsics_error();
  s.horizon_s = run.horizon_s();
  s.delay_frames = run.delay_frames();
  s.late_window_s = sim.late_window_s();
  s.detect_window_px = compose.feature_tracker().detect().window_px();
  // The update needs both ends: the predictor's trigger and the learner's service.
  s.update_enabled = compose.predictor().update().enabled() && compose.manifold_learner().update().enabled();
  s.trigger = ToCore(compose.predictor().update());
  s.model_update = ToCore(compose.manifold_learner().update(), compose.manifold_learner().pca(),
                          compose.manifold_learner().manifold());
  s.min_update_frames = compose.manifold_learner().update().min_frames();
  s.max_update_frames = compose.manifold_learner().update().max_frames();
  s.min_update_interval_s = compose.manifold_learner().update().min_interval_s();
  return s;
}

namespace {
// A compose file holding only `run` and one component's section.
template <typename Section>
Result<::nrmc::SimulationConfig> FromSection(const Section& c, Section* (Compose::*section)()) {
  Compose compose;
  *compose.mutable_run() = c.run();
  *(compose.*section)() = c;
  (compose.*section)()->clear_run();
  return ToSimulationConfig(compose);
}
}  // namespace

Result<::nrmc::SimulationConfig> ToSimulationConfig(const CameraSimConfig& c) {
  return FromSection(c, &Compose::mutable_camera_sim);
}
Result<::nrmc::SimulationConfig> ToSimulationConfig(const FeatureTrackerConfig& c) {
  return FromSection(c, &Compose::mutable_feature_tracker);
}
Result<::nrmc::SimulationConfig> ToSimulationConfig(const ManifoldLearnerConfig& c) {
  return FromSection(c, &Compose::mutable_manifold_learner);
}
Result<::nrmc::SimulationConfig> ToSimulationConfig(const PredictorConfig& c) {
  return FromSection(c, &Compose::mutable_predictor);
}
Result<::nrmc::SimulationConfig> ToSimulationConfig(const ServoControllerConfig& c) {
  return FromSection(c, &Compose::mutable_servo_controller);
}

}  // namespace nrmc::config
