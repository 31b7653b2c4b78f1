#include "camera_sim/camera_sim_node.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>

#include "config/config.h"
#include "core/random.h"
#include "core/render.h"

namespace nrmc::camera_sim {
namespace {

using runtime::Port;
using runtime::QosParams;
using runtime::QosProfile;
namespace topics = runtime::topics;

// p50, p90, p99 (linear interpolation) and max of latency samples.
struct Quantiles {
  double p50 = 0, p90 = 0, p99 = 0, max = 0;
};
Quantiles Summarize(std::vector<double> v) {
  Quantiles q;
  if (v.empty()) return q;
  std::sort(v.begin(), v.end());
  auto at = [&](double f) {
    const double pos = f * (v.size() - 1);
    const size_t i = static_cast<size_t>(pos);
    return i + 1 < v.size() ? v[i] * (1 - (pos - i)) + v[i + 1] * (pos - i) : v[i];
  };
  q.p50 = at(0.5);
  q.p90 = at(0.9);
  q.p99 = at(0.99);
  q.max = v.back();
  return q;
}

}  // namespace

Ports::Ports(const config::CameraSimConfig& c) {
  const bool lockstep = c.run().clock() != config::REALTIME;
  image = lockstep ? Port{topics::kImage, QosProfile::kStream, QosParams{4}}
                   : Port{topics::kImage, QosProfile::kStreamLatest};
  state = {topics::kCameraState, QosProfile::kState};
  ground_truth = {topics::kGroundTruth, QosProfile::kStream, QosParams{64}};
  object_model = {topics::kObjectModel, QosProfile::kLatched};
  QosParams command;
  if (!lockstep) command.deadline_s = c.run().stale_twist_s();
  twist = {topics::kTwist, QosProfile::kCommand, command};
  model = {topics::kModel, QosProfile::kLatched};
  prediction = {topics::kPrediction, QosProfile::kStream, QosParams{64}};
}

runtime::NodeInfo Info() {
  config::CameraSimConfig lockstep, realtime;
  realtime.mutable_run()->set_clock(config::REALTIME);
  const Ports l(lockstep), r(realtime);
  return {"camera-sim",
          "The simulated world: moves the object, renders the camera image, applies the twists,\n"
          "and judges the run from ground truth (residual, passive residual, rho, latencies).",
          "CameraSimConfig",
          {{"out", topics::kImage, "nrmc::camera::Image",
            "lockstep: " + runtime::DescribeQos(l.image.qos, l.image.params) + "; realtime: " +
                runtime::DescribeQos(r.image.qos, r.image.params)},
           {"out", topics::kCameraState, "nrmc::common::CameraState", runtime::DescribeQos(l.state.qos)},
           {"out", topics::kGroundTruth, "nrmc::camera::GroundTruth",
            runtime::DescribeQos(l.ground_truth.qos, l.ground_truth.params)},
           {"out", topics::kObjectModel, "nrmc::camera::ObjectModel", runtime::DescribeQos(l.object_model.qos)},
           {"in", topics::kTwist, "nrmc::control::Twist",
            "lockstep: " + runtime::DescribeQos(l.twist.qos, l.twist.params) +
                "; realtime: deadline = run.stale_twist_s"},
           {"in", topics::kModel, "nrmc::model::AppearanceModel", runtime::DescribeQos(l.model.qos)},
           {"in", topics::kPrediction, "nrmc::control::Prediction",
            runtime::DescribeQos(l.prediction.qos, l.prediction.params)},
           {"out", topics::kStatus, "nrmc::system::ComponentStatus", runtime::DescribeQos(QosProfile::kStatus)}}};
}

void HopLatencies::Add(const nrmc_common_Stamps& s, int64_t camera_in_ns) {
  auto add = [&](const char* name, int64_t from, int64_t to) {
    if (from > 0 && to > 0) ms[name].push_back((to - from) * 1e-6);
  };
  add("camera_to_tracker", s.capture_ns, s.tracker_in_ns);
  add("tracker", s.tracker_in_ns, s.tracker_out_ns);
  add("tracker_to_predictor", s.tracker_out_ns, s.predictor_in_ns);
  add("predictor", s.predictor_in_ns, s.predictor_out_ns);
  add("predictor_to_servo", s.predictor_out_ns, s.servo_in_ns > s.predictor_out_ns ? s.servo_in_ns : 0);
  add("tracker_to_servo", s.tracker_out_ns, s.servo_in_ns);
  add("servo", s.servo_in_ns, s.servo_out_ns);
  add("servo_to_camera", s.servo_out_ns, camera_in_ns);
  add("capture_to_twist", s.capture_ns, camera_in_ns);
}

CameraSimNode::CameraSimNode(const config::CameraSimConfig& config, const runtime::Participant& participant)
    : config_(config), participant_(participant), ports_(config), loop_(participant) {}

Result<std::unique_ptr<CameraSimNode>> CameraSimNode::Create(const config::CameraSimConfig& config,
                                                             const runtime::Participant& participant) {
  std::unique_ptr<CameraSimNode> node(new CameraSimNode(config, participant));
  NRMC_RETURN_IF_ERROR(node->Init());
  return node;
}

Status CameraSimNode::Init() {
  const config::Run& run = config_.run();
  NRMC_ASSIGN_OR_RETURN(motion_, MakeMotion(config::ToCore(config_.motion()), config::ToCore(config_.object())));
  true_k_ = config::ToCore(config_.camera());
  calibrated_k_ = PerturbedIntrinsics(true_k_, run.intrinsics_error(), run.seed() ^ 0x6b65ull);
  reference_pose_ = config::ToCore(config_.reference_pose());
  working_pose_ = config_.has_working_pose() ? config::ToCore(config_.working_pose()) : reference_pose_;
  T_ = reference_pose_;
  render_ = config::ToCore(config_.render(), config_.camera());
  mean_shape_ = MeanShape(*motion_, 0, run.learn_seconds());
  NRMC_ASSIGN_OR_RETURN(DepthEstimator d, DepthEstimator::Make(config::ToCore(config_.depth()), mean_shape_));
  depth_.emplace(std::move(d));
  learn_frames_ = std::lround(run.learn_seconds() * run.rate_hz());
  in_flight_.assign(static_cast<size_t>(run.delay_frames()), Vector6d::Zero());
  cancel_frames_ = std::lround(run.cancel_seconds() * run.rate_hz());

  NRMC_ASSIGN_OR_RETURN(auto status, runtime::StatusReporter::Create(participant_, "camera-sim"));
  status_.emplace(std::move(status));
  NRMC_ASSIGN_OR_RETURN(image_w_, runtime::Writer<nrmc_camera_Image>::Create(participant_, ports_.image));
  NRMC_ASSIGN_OR_RETURN(state_w_, runtime::Writer<nrmc_common_CameraState>::Create(participant_, ports_.state));
  NRMC_ASSIGN_OR_RETURN(truth_w_, runtime::Writer<nrmc_camera_GroundTruth>::Create(participant_, ports_.ground_truth));
  NRMC_ASSIGN_OR_RETURN(object_w_, runtime::Writer<nrmc_camera_ObjectModel>::Create(participant_, ports_.object_model));
  NRMC_ASSIGN_OR_RETURN(twist_r_, runtime::Reader<nrmc_control_Twist>::Create(participant_, ports_.twist));
  NRMC_ASSIGN_OR_RETURN(model_r_, runtime::Reader<nrmc_model_AppearanceModel>::Create(participant_, ports_.model));
  NRMC_ASSIGN_OR_RETURN(prediction_r_, runtime::Reader<nrmc_control_Prediction>::Create(participant_, ports_.prediction));
  NRMC_ASSIGN_OR_RETURN(status_r_, runtime::Reader<nrmc_system_ComponentStatus>::Create(participant_, runtime::StatusPort()));
  NRMC_RETURN_IF_ERROR(loop_.Watch(twist_r_.get(), [this] { return OnTwist(); }));
  NRMC_RETURN_IF_ERROR(loop_.Watch(model_r_.get(), [this] { return OnModel(); }));
  NRMC_RETURN_IF_ERROR(loop_.Watch(prediction_r_.get(), [this] { return OnPrediction(); }));

  // The partial 3-D model, latched for the tracker.
  std::vector<double> points(mean_shape_.data(), mean_shape_.data() + mean_shape_.size());
  nrmc_camera_ObjectModel om{};
  runtime::Borrow(&om.points_w, points);
  NRMC_RETURN_IF_ERROR(object_w_.Write(om));
  return Status::Ok();
}

nrmc_common_RunPhase CameraSimNode::PhaseOf(int64_t k) const {
  if (first_cancel_ >= 0 && k >= first_cancel_) return nrmc_common_PHASE_CANCELLING;
  return k < learn_frames_ ? nrmc_common_PHASE_LEARNING : nrmc_common_PHASE_WAITING;
}

Status CameraSimNode::PublishFrame() {
  const double dt = Dt(), t = k_ * dt;
  const nrmc_common_RunPhase phase = PhaseOf(k_);
  auto where = [this] { return "frame " + std::to_string(k_); };  // only built on an error
  const bool first_send = k_ != last_published_frame_;  // a lockstep resend is not counted twice
  const Eigen::Matrix3Xd p_w = motion_->Points(t);
  auto px_true = ProjectPixels(true_k_, T_, p_w);
  if (!px_true.ok()) return px_true.status().WithContext(where());
  std::vector<Eigen::Vector2d> centres(px_true->cols());
  for (Eigen::Index i = 0; i < px_true->cols(); ++i) centres[i] = px_true->col(i);
  NRMC_ASSIGN_OR_RETURN(cv::Mat image, RenderBlobs(centres, render_, Mix64(config_.run().seed()) ^ Mix64(k_)));
  auto depth = depth_->Depths(T_, p_w, static_cast<uint64_t>(k_));
  if (!depth.ok()) return depth.status().WithContext(where());

  runtime::CameraFrame frame;
  frame.frame = static_cast<uint64_t>(k_);
  frame.t = t;
  frame.phase = phase;
  frame.pose_jump = k_ == first_cancel_ && !working_pose_.isApprox(reference_pose_, 1e-12);
  frame.cancel_start = first_cancel_;
  frame.pose = T_;
  frame.intrinsics = calibrated_k_;
  frame.depth = *depth;
  runtime::CameraStateMsg state(frame);

  // Ground truth: the residual against s_d (the true projections when cancelling began).
  nrmc_camera_GroundTruth truth{};
  truth.frame = frame.frame;
  truth.t = t;
  truth.phase = phase;
  std::vector<double> oracle, oracle_lead;
  if (phase == nrmc_common_PHASE_CANCELLING) {
    if (k_ == first_cancel_) px_desired_true_ = *px_true;
    auto px_passive = ProjectPixels(true_k_, T_start_, p_w);
    if (!px_passive.ok()) return px_passive.status().WithContext(where());
    truth.residual_px = RmsDistance(*px_true, px_desired_true_);
    truth.passive_px = RmsDistance(*px_passive, px_desired_true_);
    result_.max_residual_px = std::max(result_.max_residual_px, truth.residual_px);
    if (first_send && t - first_cancel_ * dt >= config_.run().settle_seconds()) {
      sum_r2_ += truth.residual_px * truth.residual_px;
      sum_p2_ += truth.passive_px * truth.passive_px;
      ++metric_frames_;
      if (!windows_) {
        const double start = first_cancel_ * dt + config_.run().settle_seconds();
        const double end = (first_cancel_ + cancel_frames_) * dt;
        windows_.emplace(start, end, config_.late_window_s(), config::ToCore(config_.motion()).change);
      }
      windows_->Add(t, truth.residual_px, truth.passive_px);
    }
    if (config_.publish_oracle()) {
      // The exact object feed-forward over the interval the twist acts on, ending at t + h.
      const double h = config::Horizon(config_.run());
      const double t1 = t + h, t0 = t1 - dt;
      if (t0 > t + 0.5 * dt) oracle_lead = runtime::ToVector(TrueFeatureVelocity(*motion_, T_, t, t0, dt) * (t0 - t));
      oracle = runtime::ToVector(TrueFeatureVelocity(*motion_, T_, t0, t1, dt));
    }
  }
  runtime::Borrow(&truth.oracle_feedforward, oracle);
  runtime::Borrow(&truth.oracle_lead, oracle_lead);

  nrmc_camera_Image img{};
  img.stamps.capture_ns = dds_time();
  img.state = state.msg;
  img.width = static_cast<uint32_t>(image.cols);
  img.height = static_cast<uint32_t>(image.rows);
  img.pixels._buffer = image.data;
  img.pixels._length = img.pixels._maximum = static_cast<uint32_t>(image.total());
  img.pixels._release = false;
  // Ground truth first: the servo (oracle) and the judge need it no later than the image.
  NRMC_RETURN_IF_ERROR(truth_w_.Write(truth));
  NRMC_RETURN_IF_ERROR(state_w_.Write(state.msg));
  NRMC_RETURN_IF_ERROR(image_w_.Write(img));
  last_send_ns_ = img.stamps.capture_ns;
  if (!first_send) return Status::Ok();
  published_ns_ = img.stamps.capture_ns;
  last_published_frame_ = k_;
  return status_->CountFrame();
}

Status CameraSimNode::OnTwist() {
  const int64_t now = dds_time();
  NRMC_ASSIGN_OR_RETURN(std::vector<nrmc_control_Twist> twists,
                        runtime::TakeChecked(twist_r_, *status_, "twist", [](const nrmc_control_Twist& t) {
                          bool finite = std::isfinite(t.t);
                          for (double v : t.velocity) finite = finite && std::isfinite(v);
                          if (!finite)
                            return Result<nrmc_control_Twist>(Status::InvalidArgument(
                                "frame " + std::to_string(t.frame) + ": non-finite value"));
                          return Result<nrmc_control_Twist>(t);
                        }));
  for (const nrmc_control_Twist& t : twists) {
    const int64_t f = static_cast<int64_t>(t.frame);
    if (f <= last_twist_frame_) continue;  // a resend's duplicate, or out of order
    last_twist_frame_ = f;
    ++twists_received_;
    result_.limited_frames = static_cast<int>(t.limited_frames);
    result_.feedforward_skipped = static_cast<int>(t.feedforward_skipped);
    result_.lost_feature_frames = static_cast<int>(t.lost_feature_frames);
    if (t.mode != 0) mode_ = runtime::TwistModeName(t.mode);
    if (PhaseOf(f) == nrmc_common_PHASE_CANCELLING) {
      latency_.Add(t.stamps, now);
      ++cancel_twists_;
    }
    if (!Lockstep()) {
      latest_twist_ = t;
      latest_twist_rx_ns_ = now;
    } else if (f == k_ && !waiting_for_model_ && !done_) {
      Vector6d v;
      for (int i = 0; i < 6; ++i) v[i] = t.velocity[i];
      NRMC_RETURN_IF_ERROR(Advance(v));
    }
  }
  return Status::Ok();
}

Status CameraSimNode::OnModel() {
  NRMC_ASSIGN_OR_RETURN(std::vector<runtime::ModelSample> models,
                        runtime::TakeChecked(model_r_, *status_, "model", runtime::FromModelMsg));
  if (models.empty()) return Status::Ok();
  if (models.back().version <= model_version_) return Status::Ok();
  if (model_version_ > 0) ++model_updates_;
  model_version_ = models.back().version;
  model_t_ = k_ * Dt();
  const AppearanceModel* model = &models.back().model;
  const Subspace& s = model->subspace;
  result_.k = s.k();
  result_.energy_kept = s.EnergyFraction(s.k());
  result_.cumulative_energy.clear();
  for (int i = 1; i <= std::min<int>(5, static_cast<int>(s.eigenvalues.size())); ++i)
    result_.cumulative_energy.push_back(s.EnergyFraction(i));
  result_.period_estimated_s = model->manifold.period();
  result_.manifold_fit_rms = model->manifold.fit_rms();
  std::printf("model v%u received at t = %.2f s: k = %d, period %.4f s\n", model_version_, model_t_, s.k(),
              model->manifold.period());
  std::fflush(stdout);
  have_model_ = true;
  if (waiting_for_model_ && Lockstep()) {
    waiting_for_model_ = false;
    first_cancel_ = k_;
    T_ = working_pose_;
    T_start_ = T_;
    NRMC_RETURN_IF_ERROR(status_->Set(nrmc_system_STATE_RUNNING, "cancelling"));
    return PublishFrame();
  }
  return Status::Ok();
}

Status CameraSimNode::OnPrediction() {
  const int n = motion_->size();
  using Predicted = std::pair<int64_t, Eigen::VectorXd>;  // frame, reference appearance (empty: none yet)
  NRMC_ASSIGN_OR_RETURN(std::vector<Predicted> preds,
                        runtime::TakeChecked(prediction_r_, *status_, "prediction",
                                             [&](const nrmc_control_Prediction& p) -> Result<Predicted> {
                                               if (p.predicted_reference._length == 0) return Predicted{};
                                               NRMC_ASSIGN_OR_RETURN(Eigen::VectorXd a,
                                                                     runtime::FromSequence(p.predicted_reference, 2 * n,
                                                                                           "predicted_reference"));
                                               result_.rejected_observations = static_cast<int>(p.rejected_observations);
                                               result_.reacquisitions = static_cast<int>(p.reacquisitions);
                                               return Predicted{static_cast<int64_t>(p.frame), std::move(a)};
                                             }));
  const double dt = Dt();
  for (const auto& [f, a] : preds) {
    if (a.size() == 0) continue;
    if (first_cancel_ < 0 || f < first_cancel_ || (f - first_cancel_) * dt < config_.run().settle_seconds()) continue;
    auto truth_next = ProjectPixels(true_k_, reference_pose_, motion_->Points((f + 1) * dt));
    if (!truth_next.ok()) continue;
    const double e = RmsDistance(NormalizedToPixels(true_k_, Unflatten(a)), *truth_next);
    sum_e2_ += e * e;
    ++predicted_frames_;
  }
  return Status::Ok();
}

Status CameraSimNode::Advance(const Vector6d& twist) {
  if (PhaseOf(k_) == nrmc_common_PHASE_CANCELLING) {
    // An actuation delay: the twist acts delay_frames frames later (zeros first, see Init).
    in_flight_.push_back(twist);
    const Vector6d applied = in_flight_.front();
    in_flight_.pop_front();
    T_ = IntegrateTwist(T_, applied, Dt());
  }
  ++k_;
  if (first_cancel_ >= 0 && k_ >= first_cancel_ + cancel_frames_) return Finish();
  if (first_cancel_ < 0 && k_ >= learn_frames_) {
    if (Lockstep()) {
      if (!have_model_) {
        waiting_for_model_ = true;
        waiting_since_ns_ = dds_time();
        return status_->Set(nrmc_system_STATE_RUNNING, "learning done; waiting for the model");
      }
      first_cancel_ = k_;
    } else if (have_model_) {
      first_cancel_ = k_;
    } else if (waiting_since_ns_ == 0) {
      waiting_since_ns_ = dds_time();
      NRMC_RETURN_IF_ERROR(status_->Set(nrmc_system_STATE_RUNNING, "learning done; waiting for the model"));
    } else if ((dds_time() - waiting_since_ns_) * 1e-9 > config_.run().model_timeout_s()) {
      return Status::FailedPrecondition("no model on " + std::string(runtime::topics::kModel) + " after " +
                                        std::to_string(config_.run().model_timeout_s()) + " s");
    }
    if (first_cancel_ == k_) {
      T_ = working_pose_;
      T_start_ = T_;
      NRMC_RETURN_IF_ERROR(status_->Set(nrmc_system_STATE_RUNNING, "cancelling"));
    }
  }
  return PublishFrame();
}

Status CameraSimNode::OnResend() {
  if (done_) return Status::Ok();
  const double since = (dds_time() - published_ns_) * 1e-9;  // since the frame's first send
  const double since_last = (dds_time() - last_send_ns_) * 1e-9;
  if (!waiting_for_model_ && last_twist_frame_ < k_) {
    if (since > config_.run().lockstep_timeout_s())
      return Status::FailedPrecondition("lockstep: no twist for frame " + std::to_string(k_) + " after " +
                                        std::to_string(config_.run().lockstep_timeout_s()) + " s");
    if (since_last > config_.run().lockstep_resend_s()) {
      ++resends_;
      std::printf("lockstep: no twist for frame %lld after %.1f s; sending it again\n", static_cast<long long>(k_),
                  since);
      std::fflush(stdout);
      NRMC_RETURN_IF_ERROR(PublishFrame());
    }
  }
  if (waiting_for_model_ && (dds_time() - waiting_since_ns_) * 1e-9 > config_.run().model_timeout_s())
    return Status::FailedPrecondition("no model on " + std::string(runtime::topics::kModel) + " after " +
                                      std::to_string(config_.run().model_timeout_s()) + " s");
  loop_.SetTimer(dds_time() + static_cast<dds_duration_t>(0.25e9), [this] { return OnResend(); });
  return Status::Ok();
}

Status CameraSimNode::OnTick() {
  if (done_) return Status::Ok();
  const int64_t now = dds_time();
  Vector6d v = Vector6d::Zero();
  if (latest_twist_ && (now - latest_twist_rx_ns_) * 1e-9 <= config_.run().stale_twist_s()) {
    for (int i = 0; i < 6; ++i) v[i] = latest_twist_->velocity[i];
    if (PhaseOf(k_) == nrmc_common_PHASE_CANCELLING)
      max_applied_age_ms_ = std::max(max_applied_age_ms_, (now - latest_twist_rx_ns_) * 1e-6);
    if (stopped_since_k_ >= 0) {
      std::printf("camera-sim: twists again at frame %lld after %lld stopped frames: camera moving\n",
                  static_cast<long long>(k_), static_cast<long long>(k_ - stopped_since_k_));
      std::fflush(stdout);
      stopped_since_k_ = -1;
    }
  } else if (PhaseOf(k_) == nrmc_common_PHASE_CANCELLING) {
    ++stale_stops_;  // no fresh command: the camera stops
    if (stopped_since_k_ < 0) {
      // Said once per episode (a servo restart, a lost host), not per tick.
      std::printf("camera-sim: no twist younger than %.0f ms at frame %lld: camera stopped\n",
                  config_.run().stale_twist_s() * 1e3, static_cast<long long>(k_));
      std::fflush(stdout);
      stopped_since_k_ = k_;
    }
  }
  if (PhaseOf(k_) == nrmc_common_PHASE_CANCELLING && last_twist_frame_ < k_) ++frames_without_twist_;
  NRMC_RETURN_IF_ERROR(Advance(v));
  if (done_) return Status::Ok();
  // A fixed-rate schedule (tick i at frame 0's time + i dt), not "last capture + dt": the
  // wake-up and render time would add up every frame (3-5 % slow at 100 Hz). After a stall of
  // more than a frame the schedule restarts from now rather than bursting to catch up.
  const dds_time_t dt_ns = static_cast<dds_duration_t>(Dt() * 1e9);
  next_tick_ns_ += dt_ns;
  const dds_time_t after = dds_time();
  if (next_tick_ns_ < after - dt_ns) next_tick_ns_ = after;
  loop_.SetTimer(std::max<dds_time_t>(next_tick_ns_, after), [this] { return OnTick(); });
  return Status::Ok();
}

Status CameraSimNode::Finish() {
  done_ = true;
  if (metric_frames_ == 0) return Status::InvalidArgument("no cancelling frames after settle_seconds");
  // The last predictions may trail the twists (different writers): keep the
  // loop serving them for a moment, then write the summary.
  loop_.SetTimer(dds_time() + DDS_MSECS(200), [this] { return WriteSummary(); });
  return Status::Ok();
}

Status CameraSimNode::WriteSummary() {
  SimulationResult& r = result_;
  r.motion = motion_->kind();
  r.mode = mode_;
  r.learn_frames = static_cast<int>(learn_frames_);
  r.cancel_frames = static_cast<int>(cancel_frames_);
  r.frames = static_cast<int>(k_);
  r.points = motion_->size();
  r.period_true_s = motion_->NominalPeriod();
  r.residual_rms_px = std::sqrt(sum_r2_ / metric_frames_);
  r.passive_rms_px = std::sqrt(sum_p2_ / metric_frames_);
  r.prediction_rms_px = predicted_frames_ ? std::sqrt(sum_e2_ / predicted_frames_) : 0.0;
  r.ratio = r.passive_rms_px > 0 ? r.residual_rms_px / r.passive_rms_px : 0.0;
  r.ratio_db = 20 * std::log10(std::max(r.ratio, 1e-12));

  if (windows_) windows_->Fill(&r);
  JsonObject j = SummaryJson(r);
  j.Add("model_version", static_cast<double>(model_version_)).Add("model_updates", model_updates_);
  j.Add("model_received_t_s", model_t_);
  j.Add("clock", Lockstep() ? "lockstep" : "realtime").Add("rate_hz", config_.run().rate_hz());
  j.Add("seed", static_cast<double>(config_.run().seed()));
  j.Add("twists_received", static_cast<double>(twists_received_));
  j.Add("frames_without_twist", static_cast<double>(frames_without_twist_));
  j.Add("frames_dropped", static_cast<double>(cancel_frames_ - cancel_twists_));
  j.Add("stale_twist_stops", static_cast<double>(stale_stops_));
  j.Add("max_applied_command_age_ms", max_applied_age_ms_);
  j.Add("stale_twist_s", config_.run().stale_twist_s());
  j.Add("lockstep_resends", static_cast<double>(resends_));
  j.Add("deadline_missed", static_cast<double>(twist_r_.DeadlinesMissed()));
  j.Add("dropped_samples", static_cast<double>(status_->dropped()));
  JsonObject lat;
  std::string lat_text;
  for (const auto& [hop, v] : latency_.ms) {
    const Quantiles q = Summarize(v);
    JsonObject h;
    h.Add("count", static_cast<int>(v.size())).Add("p50", q.p50).Add("p90", q.p90).Add("p99", q.p99).Add("max", q.max);
    lat.Add(hop, h);
    char line[160];
    std::snprintf(line, sizeof(line), "    %-22s p50 %8.3f  p99 %8.3f  max %8.3f ms\n", hop.c_str(), q.p50, q.p99, q.max);
    lat_text += line;
  }
  j.Add("latency_ms", lat);
  char extra[320];
  std::snprintf(extra, sizeof(extra),
                "  clock %s at %g Hz: %lld twists; cancelling frames: %lld dropped (no twist ever), %lld ticks before"
                " their twist, %lld stale-command stops; %lld resends\n  latency per hop (cancelling frames):\n",
                Lockstep() ? "lockstep" : "realtime", config_.run().rate_hz(), static_cast<long long>(twists_received_),
                static_cast<long long>(cancel_frames_ - cancel_twists_), static_cast<long long>(frames_without_twist_),
                static_cast<long long>(stale_stops_), static_cast<long long>(resends_));
  const std::string text = SummaryText(r) + extra + lat_text;
  std::fputs(text.c_str(), stdout);
  std::fflush(stdout);
  if (!config_.summary_path().empty()) {
    const std::string json_path = config_.summary_path();
    std::string txt_path = json_path;
    const size_t dot = txt_path.rfind(".json");
    txt_path = (dot != std::string::npos ? txt_path.substr(0, dot) : txt_path) + ".txt";
    std::ofstream(json_path) << j.ToString() << "\n";
    std::ofstream(txt_path) << text;
    std::ifstream check(json_path);
    if (!check) return Status::Io("cannot write the summary to " + json_path);
  }
  // Tell the graph the run is over.
  runtime::CameraFrame frame;
  frame.frame = static_cast<uint64_t>(k_);
  frame.t = k_ * Dt();
  frame.phase = nrmc_common_PHASE_DONE;
  frame.pose = T_;
  frame.intrinsics = calibrated_k_;
  runtime::CameraStateMsg state(frame);
  NRMC_RETURN_IF_ERROR(state_w_.Write(state.msg));
  NRMC_RETURN_IF_ERROR(status_->Set(nrmc_system_STATE_STOPPING, "run complete"));
  summarized_ = true;
  loop_.Stop();
  return Status::Ok();
}

bool CameraSimNode::GraphReady() {
  (void)status_r_.Take([&](const nrmc_system_ComponentStatus& s, const dds_sample_info_t&) {
    if (s.component != nullptr) peers_[s.component] = s.state;
  });
  for (const std::string& name : config_.await_components()) {
    auto it = peers_.find(name);
    if (it == peers_.end() || it->second == nrmc_system_STATE_STARTING || it->second == nrmc_system_STATE_FAILED)
      return false;
  }
  return image_w_.Matched() > 0 && twist_r_.Matched() > 0;
}

Status CameraSimNode::Start() {
  NRMC_RETURN_IF_ERROR(status_->Set(nrmc_system_STATE_RUNNING, "learning", 0));
  std::printf("camera-sim: graph ready; learning for %lld frames at %g Hz (%s)\n",
              static_cast<long long>(learn_frames_), config_.run().rate_hz(), Lockstep() ? "lockstep" : "realtime");
  std::fflush(stdout);
  NRMC_RETURN_IF_ERROR(PublishFrame());
  if (Lockstep()) {
    loop_.SetTimer(dds_time() + static_cast<dds_duration_t>(0.25e9), [this] { return OnResend(); });
  } else {
    next_tick_ns_ = published_ns_ + static_cast<dds_duration_t>(Dt() * 1e9);
    loop_.SetTimer(next_tick_ns_, [this] { return OnTick(); });
  }
  return Status::Ok();
}

Status CameraSimNode::Run() {
  NRMC_RETURN_IF_ERROR(status_->Set(nrmc_system_STATE_READY, "waiting for the graph"));
  runtime::WhenReady(
      &loop_, [this] { return GraphReady(); },
      [this] {
        loop_.SetTimer(dds_time() + static_cast<dds_duration_t>(config_.start_settle_s() * 1e9),
                       [this] { return Start(); });
        return Status::Ok();
      });
  NRMC_RETURN_IF_ERROR(loop_.Run());
  if (!done_ && runtime::ShutdownSignal() != 0) std::printf("camera-sim: stopped by signal before the run ended\n");
  return summarized_ ? Status::Ok() : Status::FailedPrecondition("stopped before the run ended");
}

}  // namespace nrmc::camera_sim
