#include "camera_sim/camera_sim_node.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <iterator>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "config/config.h"
#include "core/control.h"
#include "core/stages/predictor_stage.h"
#include "runtime/run_source.h"

namespace nrmc::camera_sim {
namespace {

namespace topics = runtime::topics;

}  // namespace

runtime::NodeInfo CameraSimNode::Info() {
  return {"camera-sim",
          "The simulated world: moves the object, renders the camera image, applies the twists,\n"
          "and judges the run from ground truth (residual, passive residual, rho, latencies).",
          "CameraSimConfig",
          {{"out", topics::kImage},
           {"out", topics::kCameraState},
           {"out", topics::kGroundTruth},
           {"out", topics::kObjectModel},
           {"in", topics::kTwist},
           {"in", topics::kModel},
           {"in", topics::kPrediction},
           {"in", topics::kDesiredFeatures, "(s_d's frame: the judge's reference)"},
           {"in", topics::kStatus, "(start gate)"},
           {"out", topics::kStatus}}};
}

void HopLatencies::Add(const nrmc_common_Stamps& s, int64_t camera_in_ns) {
  auto add = [&](const char* name, int64_t from, int64_t to) {
    if (from > 0 && to > 0) ms[name].Add((to - from) * 1e-6);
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

CameraSimNode::CameraSimNode(const Config& config, const runtime::Participant& participant,
                             std::unique_ptr<CameraWorld> world)
    : Component(participant, "camera-sim", runtime::RunQosOf(config.run())), config_(config),
      start_timer_(loop_.NewTimer()), resend_timer_(loop_.NewTimer()), tick_timer_(loop_.NewTimer()),
      summary_timer_(loop_.NewTimer()), world_(std::move(world)) {}

Status CameraSimNode::Validate(const Config& c, const std::string& source) {
  NRMC_RETURN_IF_ERROR(config::ValidateCameraSim(c, source));
  return runtime::CheckImageCapacity(c.camera().width(), c.camera().height(), c.object().num_points(),
                                     source + ": camera.width x camera.height", source + ": object.num_points");
}

Result<std::unique_ptr<CameraSimNode>> CameraSimNode::Create(const Config& config,
                                                             const runtime::Participant& participant) {
  // The in-process driver's mapping (core/stages/run_config.h); the oracle is this node's own switch.
  NRMC_ASSIGN_OR_RETURN(SimulationConfig sim, config::ToSimulationConfig(config));
  WorldOptions options = WorldOptionsFor(sim);
  options.oracle = config.publish_oracle();
  NRMC_ASSIGN_OR_RETURN(std::unique_ptr<CameraWorld> world, CameraWorld::Make(options));
  return Make<CameraSimNode>(config, participant, std::move(world));
}

Status CameraSimNode::Init() {
  if (const std::string& path = config_.frame_trace_path(); !path.empty()) {
    // An unwritable path fails now, naming it, not after the run.
    std::FILE* probe = std::fopen(path.c_str(), "w");
    if (probe == nullptr)
      return Status::InvalidArgument("frame_trace_path: cannot write " + path + ": " + std::strerror(errno));
    std::fclose(probe);
    // Reserved up front: a growing trace must not copy megabytes inside a 1 ms frame.
    trace_.reserve(static_cast<size_t>(world_->learn_frames() + world_->cancel_frames()) +
                   static_cast<size_t>(30 * config_.run().rate_hz()));
  }
  NRMC_RETURN_IF_ERROR(Out(&image_w_, topics::kImage));
  NRMC_RETURN_IF_ERROR(Out(&state_w_, topics::kCameraState));
  NRMC_RETURN_IF_ERROR(Out(&truth_w_, topics::kGroundTruth));
  NRMC_RETURN_IF_ERROR(Out(&object_w_, topics::kObjectModel));
  NRMC_RETURN_IF_ERROR(In(&twist_r_, topics::kTwist, [this] { return OnTwist(); }));
  NRMC_RETURN_IF_ERROR(In(&model_r_, topics::kModel, [this] { return OnModel(); }));
  NRMC_RETURN_IF_ERROR(In(&prediction_r_, topics::kPrediction, [this] { return OnPrediction(); }));
  NRMC_RETURN_IF_ERROR(In(&desired_r_, topics::kDesiredFeatures, [this] { return OnDesired(); }));
  // The start gate's, and every component's counts for the summary: taken as they come, so a
  // burst of refused samples cannot push a component's latest status out of the history.
  NRMC_RETURN_IF_ERROR(In(&status_r_, topics::kStatus, [this] {
    TakeStatuses();
    return Status::Ok();
  }));

  // The partial 3-D model, latched for the tracker.
  const Eigen::Matrix3Xd& shape = world_->object_model();
  std::vector<double> points(shape.data(), shape.data() + shape.size());
  nrmc_camera_ObjectModel om{};
  runtime::Borrow(&om.points_w, points);
  NRMC_RETURN_IF_ERROR(object_w_.Write(om));
  return Status::Ok();
}

Status CameraSimNode::PublishFrame() {
  NRMC_ASSIGN_OR_RETURN(WorldFrame f, world_->Render());
  runtime::CameraStateMsg state(f.camera);
  const cv::Mat& image = f.image;
  // Ground truth: the residual against s_d (the true projections when cancelling began).
  nrmc_camera_GroundTruth truth{};
  truth.frame = f.camera.frame;
  truth.t = f.camera.t;
  truth.phase = static_cast<nrmc_common_RunPhase>(f.camera.phase);
  truth.residual_px = f.residual_px;
  truth.passive_px = f.passive_px;
  std::vector<double> oracle = runtime::ToVector(f.oracle_feedforward), oracle_lead = runtime::ToVector(f.oracle_lead);
  runtime::Borrow(&truth.oracle_feedforward, oracle);
  runtime::Borrow(&truth.oracle_lead, oracle_lead);

  // Ground truth first: the servo (oracle) and the judge need it no later than the image.
  NRMC_RETURN_IF_ERROR(truth_w_.Write(truth));
  NRMC_RETURN_IF_ERROR(state_w_.Write(state.msg));
  // Written through a loan: over shared memory the image is copied into an iceoryx chunk and
  // crosses without serialisation (docs/design.md, "Shared memory").
  NRMC_ASSIGN_OR_RETURN(nrmc_camera_Image * img, image_w_.Loan());
  if (Status st = runtime::FillImage(f.camera, image, img); !st.ok()) {
    image_w_.Release(img);
    return st;
  }
  img->stamps.capture_ns = dds_time();
  last_send_ns_ = img->stamps.capture_ns;
  if (!config_.frame_trace_path().empty() && f.first_render) {
    const auto k = static_cast<size_t>(f.camera.frame);
    if (trace_.size() <= k) trace_.resize(k + 1);
    TraceRow& row = trace_[k];
    row.due_ns = due_ns_;
    row.capture_ns = img->stamps.capture_ns;
    row.residual_px = f.residual_px;
    row.passive_px = f.passive_px;
    row.applied_frame = applied_frame_;
    row.applied_age_ns = applied_age_ns_;
  }
  if (f.first_render) published_ns_ = img->stamps.capture_ns;
  return Emit(image_w_, *img, !f.first_render);  // a lockstep resend is not counted twice
}

std::optional<CameraSimNode::TwistRefusal> CameraSimNode::CheckTwist(const nrmc_control_Twist& t, int64_t f) const {
  using runtime::Refusal;
  Vector6d v;
  for (int i = 0; i < 6; ++i) v[i] = t.velocity[i];
  const Status envelope =
      CheckTwistEnvelope(v, config_.twist_limits().max_linear_mps(), config_.twist_limits().max_angular_radps());
  if (!envelope.ok()) return TwistRefusal{Refusal::kEnvelope, envelope.message()};
  if (f == last_twist_frame_) return std::nullopt;  // a resend's duplicate (the caller skips it)
  const int64_t k = world_->frame();
  // No twist can answer a frame that was not published yet (a flood from frame 1e9 once locked
  // the servo out: its twists all looked older).
  if (f > k)
    return TwistRefusal{Refusal::kFrame,
                        "a twist for a frame not yet published (the camera is at frame " + std::to_string(k) + ")"};
  if (f < last_twist_frame_)
    return TwistRefusal{Refusal::kFrame, "older than the last twist's frame " + std::to_string(last_twist_frame_) +
                                             " (replayed or out of order)"};
  // Realtime: a command for a frame twice stale_twist_s behind is stale by construction.
  const int64_t max_lag = std::max<int64_t>(
      2, 2 * static_cast<int64_t>(std::ceil(config_.run().stale_twist_s() * config_.run().rate_hz())));
  if (!Lockstep() && f < k - max_lag)
    return TwistRefusal{Refusal::kFrame, "more than " + std::to_string(max_lag) + " frames behind the camera's " +
                                             std::to_string(k)};
  return std::nullopt;
}

Status CameraSimNode::OnTwist() {
  const int64_t now = dds_time();
  NRMC_ASSIGN_OR_RETURN(std::vector<nrmc_control_Twist> twists,
                        runtime::TakeChecked(twist_r_, status(), "twist", [](const nrmc_control_Twist& t) {
                          bool finite = std::isfinite(t.t);
                          for (double v : t.velocity) finite = finite && std::isfinite(v);
                          if (!finite)
                            return Result<nrmc_control_Twist>(Status::InvalidArgument(
                                "frame " + std::to_string(t.frame) + ": non-finite value"));
                          return Result<nrmc_control_Twist>(t);
                        }));
  for (const nrmc_control_Twist& t : twists) {
    const int64_t f = static_cast<int64_t>(std::min<uint64_t>(t.frame, INT64_MAX));
    // The safety envelope (docs/design.md, "Safety envelope"): refused and counted, never applied.
    if (const std::optional<TwistRefusal> refused = CheckTwist(t, f)) {
      (void)status().Refuse(refused->reason, topics::kTwist, "twist: frame " + std::to_string(t.frame) + ": " + refused->why);
      continue;
    }
    if (f == last_twist_frame_) continue;  // a resend's duplicate
    last_twist_frame_ = f;
    ++twists_received_;
    counters_.limited_frames = static_cast<int>(t.limited_frames);
    counters_.feedforward_skipped = static_cast<int>(t.feedforward_skipped);
    counters_.lost_feature_frames = static_cast<int>(t.lost_feature_frames);
    if (t.mode != 0) mode_ = runtime::TwistModeName(t.mode);
    if (!config_.frame_trace_path().empty() && static_cast<size_t>(f) < trace_.size()) {
      trace_[static_cast<size_t>(f)].twist_rx_ns = now;
      trace_[static_cast<size_t>(f)].stamps = t.stamps;
    }
    if (world_->PhaseOf(f) == RunPhase::kCancelling) {
      latency_.Add(t.stamps, now);
      ++cancel_twists_;
    }
    if (!Lockstep()) {
      latest_twist_ = t;
      latest_twist_rx_ns_ = now;
    } else if (f == world_->frame() && !waiting_for_model_ && !done_) {
      Vector6d v;
      for (int i = 0; i < 6; ++i) v[i] = t.velocity[i];
      NRMC_RETURN_IF_ERROR(Advance(v));
    }
  }
  return Status::Ok();
}

Status CameraSimNode::OnModel() {
  NRMC_ASSIGN_OR_RETURN(std::vector<runtime::ModelSample> models,
                        runtime::TakeChecked(model_r_, status(), "model", runtime::FromModelMsg));
  if (models.empty()) return Status::Ok();
  Judge& judge = world_->judge();
  const uint32_t before = judge.model_version();
  const AppearanceModel& model = models.back().model;
  judge.SetModel(model, models.back().version, world_->t());
  if (judge.model_version() == before) return Status::Ok();  // not newer
  std::printf("model v%u received at t = %.2f s: k = %d, period %.4f s\n", judge.model_version(),
              judge.model_received_t(), model.subspace.k(), model.manifold.period());
  std::fflush(stdout);
  have_model_ = true;
  if (waiting_for_model_ && Lockstep()) {
    waiting_for_model_ = false;
    world_->StartCancelling();
    NRMC_RETURN_IF_ERROR(status().Set(nrmc_system_STATE_RUNNING, "cancelling"));
    return PublishFrame();
  }
  return Status::Ok();
}

Status CameraSimNode::OnPrediction() {
  const int n = world_->motion().size();
  // Frame, reference appearance (empty: none yet), the appearances ahead (2N x horizons; empty: none sent).
  using Predicted = std::tuple<int64_t, Eigen::VectorXd, Eigen::MatrixXd>;
  NRMC_ASSIGN_OR_RETURN(std::vector<Predicted> preds,
                        runtime::TakeChecked(prediction_r_, status(), "prediction",
                                             [&](const nrmc_control_Prediction& p) -> Result<Predicted> {
                                               if (p.predicted_reference._length == 0) return Predicted{};
                                               NRMC_ASSIGN_OR_RETURN(Eigen::VectorXd a,
                                                                     runtime::FromSequence(p.predicted_reference, 2 * n,
                                                                                           "predicted_reference"));
                                               Eigen::MatrixXd ahead;
                                               if (p.predicted_ahead._length != 0) {
                                                 NRMC_ASSIGN_OR_RETURN(
                                                     Eigen::VectorXd all,
                                                     runtime::FromSequence(p.predicted_ahead,
                                                                           2 * n * static_cast<int>(std::size(kAheadHorizonsS)),
                                                                           "predicted_ahead"));
                                                 ahead = Eigen::Map<const Eigen::MatrixXd>(
                                                     all.data(), 2 * n, static_cast<Eigen::Index>(std::size(kAheadHorizonsS)));
                                               }
                                               counters_.rejected_observations = static_cast<int>(p.rejected_observations);
                                               counters_.reacquisitions = static_cast<int>(p.reacquisitions);
                                               return Predicted{static_cast<int64_t>(p.frame), std::move(a), std::move(ahead)};
                                             }));
  for (const auto& [f, a, ahead] : preds) world_->judge().AddPrediction(f, world_->first_cancel(), a, ahead);
  return Status::Ok();
}

// s_d is the tracker's latched reference: the first cancelling frame it saw. In
// realtime that need not be the first cancelling frame (its image came while the
// tracker was busy), and the servo then holds the picture of a later frame: the
// judge measures from the same frame, or it would count the object's motion
// between the two as a residual for the whole run (docs/design.md, "Metric").
// Lockstep: the tracker sees every frame, so s_d is always the first cancelling
// frame and nothing else is taken. Realtime: the first well-formed s_d only (as the
// servo keeps the first it gets).
Status CameraSimNode::OnDesired() {
  const int n = world_->motion().size();
  NRMC_ASSIGN_OR_RETURN(std::vector<uint64_t> frames,
                        runtime::TakeChecked(desired_r_, status(), "desired features",
                                             [n](const nrmc_vision_Features& m) -> Result<uint64_t> {
                                               NRMC_RETURN_IF_ERROR(runtime::FromMsg(m, n).status().WithContext(
                                                   "frame " + std::to_string(m.state.frame)));
                                               return static_cast<uint64_t>(m.state.frame);
                                             }));
  for (uint64_t f : frames) {
    const int64_t frame = static_cast<int64_t>(std::min<uint64_t>(f, INT64_MAX));
    const int64_t before = world_->reference_frame();
    const char* refused = nullptr;
    if (reference_taken_ && frame != before) refused = "s_d was taken already";
    if (Lockstep() && frame != world_->first_cancel()) refused = "lockstep: s_d is the first cancelling frame";
    if (refused != nullptr) {
      (void)status().Refuse(runtime::Refusal::kFrame, topics::kDesiredFeatures,
                            "desired features: frame " + std::to_string(frame) + ": " + refused + " (frame " +
                                std::to_string(before) + ")");
      continue;
    }
    if (Status s = world_->UseReferenceFrame(frame); !s.ok()) {
      (void)status().Refuse(runtime::Refusal::kFrame, topics::kDesiredFeatures, "desired features: " + s.message());
      continue;
    }
    reference_taken_ = true;
    if (world_->reference_frame() != before)
      Say("camera-sim: s_d is frame " + std::to_string(frame) + " (the tracker's latched reference; cancelling began at frame " +
          std::to_string(world_->first_cancel()) + "): the judge measures from it");
  }
  return Status::Ok();
}

Status CameraSimNode::Advance(const Vector6d& twist) {
  switch (world_->Advance(twist, have_model_)) {
    case CameraWorld::Step::kDone:
      return Finish();
    case CameraWorld::Step::kWaitForModel:
      // Lockstep: no frames until the model (OnModel starts cancelling). Realtime:
      // WAITING frames at the rate; the stage is asked again on the next tick.
      if (Lockstep()) {
        waiting_for_model_ = true;
        waiting_since_ns_ = dds_time();
        return status().Set(nrmc_system_STATE_RUNNING, "learning done; waiting for the model");
      }
      if (waiting_since_ns_ == 0) {
        waiting_since_ns_ = dds_time();
        NRMC_RETURN_IF_ERROR(status().Set(nrmc_system_STATE_RUNNING, "learning done; waiting for the model"));
      } else if ((dds_time() - waiting_since_ns_) * 1e-9 > config_.run().model_timeout_s()) {
        return runtime::NoModelWithin(config_.run().model_timeout_s());
      }
      break;
    case CameraWorld::Step::kFrame:
      if (world_->started_cancelling_now())
        NRMC_RETURN_IF_ERROR(status().Set(nrmc_system_STATE_RUNNING, "cancelling"));
      break;
  }
  return PublishFrame();
}

Status CameraSimNode::OnResend() {
  if (done_) return Status::Ok();
  const double since = (dds_time() - published_ns_) * 1e-9;  // since the frame's first send
  const double since_last = (dds_time() - last_send_ns_) * 1e-9;
  const int64_t k = world_->frame();
  if (!waiting_for_model_ && last_twist_frame_ < k) {
    if (since > config_.run().lockstep_timeout_s()) {
      // Who waited for what, and what the others said last (docs/design.md, "Clocks").
      TakeStatuses();
      std::string peers;
      for (const auto& [name, state] : peers_) peers += (peers.empty() ? "" : ", ") + name + " " + runtime::StateName(state);
      char what[320];
      std::snprintf(what, sizeof(what),
                    "lockstep: camera-sim waited %.1f s (lockstep_timeout_s) for the twist of frame %lld from %s "
                    "(the frame was sent %lld more times; last twist: frame %lld); components: ",
                    since, static_cast<long long>(k), runtime::FindTopic(topics::kTwist)->written_by,
                    static_cast<long long>(resends_for_frame_), static_cast<long long>(last_twist_frame_));
      return Status::FailedPrecondition(what + (peers.empty() ? std::string("none reported") : peers));
    }
    if (since_last > config_.run().lockstep_resend_s()) {
      ++resends_;
      resends_for_frame_ = published_ns_ == resent_of_ns_ ? resends_for_frame_ + 1 : 1;
      resent_of_ns_ = published_ns_;
      std::printf("lockstep: no twist for frame %lld after %.1f s; sending it again\n", static_cast<long long>(k),
                  since);
      std::fflush(stdout);
      NRMC_RETURN_IF_ERROR(PublishFrame());
    }
  }
  if (waiting_for_model_ && (dds_time() - waiting_since_ns_) * 1e-9 > config_.run().model_timeout_s())
    return runtime::NoModelWithin(config_.run().model_timeout_s());
  resend_timer_.Set(dds_time() + static_cast<dds_duration_t>(0.25e9), [this] { return OnResend(); });
  return Status::Ok();
}

Status CameraSimNode::OnTick() {
  if (done_) return Status::Ok();
  const int64_t now = dds_time();
  const int64_t k = world_->frame();
  const bool cancelling = world_->phase() == RunPhase::kCancelling;
  Vector6d v = Vector6d::Zero();
  due_ns_ = next_tick_ns_;
  applied_frame_ = applied_age_ns_ = -1;
  if (latest_twist_ && (now - latest_twist_rx_ns_) * 1e-9 <= config_.run().stale_twist_s()) {
    for (int i = 0; i < 6; ++i) v[i] = latest_twist_->velocity[i];
    applied_frame_ = static_cast<int64_t>(std::min<uint64_t>(latest_twist_->frame, INT64_MAX));
    applied_age_ns_ = now - latest_twist_rx_ns_;
    if (cancelling) max_applied_age_ms_ = std::max(max_applied_age_ms_, (now - latest_twist_rx_ns_) * 1e-6);
    if (stopped_since_k_ >= 0) {
      std::printf("camera-sim: twists again at frame %lld after %lld stopped frames: camera moving\n",
                  static_cast<long long>(k), static_cast<long long>(k - stopped_since_k_));
      std::fflush(stdout);
      stopped_since_k_ = -1;
    }
  } else if (cancelling) {
    ++stale_stops_;  // no fresh command: the camera stops
    if (stopped_since_k_ < 0) {
      // Said once per episode (a servo restart, a lost host), not per tick.
      std::printf("camera-sim: no twist younger than %.0f ms at frame %lld: camera stopped\n",
                  config_.run().stale_twist_s() * 1e3, static_cast<long long>(k));
      std::fflush(stdout);
      stopped_since_k_ = k;
    }
  }
  if (cancelling && last_twist_frame_ < k) ++frames_without_twist_;
  NRMC_RETURN_IF_ERROR(Advance(v));
  if (done_) return Status::Ok();
  // A fixed-rate schedule (tick i at frame 0's time + i dt), not "last capture + dt": the
  // wake-up and render time would add up every frame (3-5 % slow at 100 Hz). After a stall of
  // more than a frame the schedule restarts from now rather than bursting to catch up.
  const dds_time_t dt_ns = static_cast<dds_duration_t>(Dt() * 1e9);
  next_tick_ns_ += dt_ns;
  const dds_time_t after = dds_time();
  const bool slipped = next_tick_ns_ < after - dt_ns;
  if (slipped) next_tick_ns_ = after;
  if (auto line = rate_watch_.Tick(slipped, after - now, k)) {
    std::printf("%s\n", line->c_str());
    std::fflush(stdout);
  }
  tick_timer_.Set(std::max<dds_time_t>(next_tick_ns_, after), [this] { return OnTick(); });
  return Status::Ok();
}

Status CameraSimNode::Finish() {
  done_ = true;
  resend_timer_.Cancel();  // nothing but the summary fires after the last frame
  tick_timer_.Cancel();
  if (world_->judge().metric_frames() == 0) return Status::InvalidArgument("no cancelling frames after settle_seconds");
  // The last predictions may trail the twists (different writers): keep the
  // loop serving them for a moment, then write the summary.
  summary_timer_.Set(dds_time() + DDS_MSECS(200), [this] { return WriteSummary(); });
  return Status::Ok();
}

Status CameraSimNode::WriteSummary() {
  const Judge& judge = world_->judge();
  NRMC_ASSIGN_OR_RETURN(SimulationResult r, judge.Summary(mode_, world_->frame(), world_->learn_frames(),
                                                          world_->cancel_frames(), counters_));
  JsonObject j = SummaryJson(r);
  j.Add("model_version", static_cast<double>(judge.model_version()));
  j.Add("model_received_t_s", judge.model_received_t());
  j.Add("clock", Lockstep() ? "lockstep" : "realtime").Add("rate_hz", config_.run().rate_hz());
  j.Add("seed", static_cast<double>(config_.run().seed()));
  j.Add("twists_received", static_cast<double>(twists_received_));
  j.Add("frames_without_twist", static_cast<double>(frames_without_twist_));
  const int64_t dropped = world_->cancel_frames() - cancel_twists_;
  j.Add("frames_dropped", static_cast<double>(dropped));
  j.Add("stale_twist_stops", static_cast<double>(stale_stops_));
  j.Add("max_applied_command_age_ms", max_applied_age_ms_);
  j.Add("stale_twist_s", config_.run().stale_twist_s());
  j.Add("lockstep_resends", static_cast<double>(resends_));
  j.Add("schedule_slips", static_cast<double>(rate_watch_.slips()));  // realtime ticks more than a frame late
  j.Add("deadline_missed", static_cast<double>(twist_r_.DeadlinesMissed()));
  // Every component's drops, from its latest status (docs/design.md, "Metric").
  TakeStatuses();
  std::vector<runtime::ComponentDrops> drops = {runtime::DropsOf(status())};
  for (const auto& [peer, d] : peer_drops_) drops.push_back(d);
  std::string drops_text;
  runtime::AddDropsToSummary(drops, &j, &drops_text);
  JsonObject lat;
  std::string lat_text;
  for (const auto& [hop, q] : latency_.ms) {
    JsonObject h;
    h.Add("count", static_cast<int>(q.count())).Add("p50", q.Quantile(0.5)).Add("p90", q.Quantile(0.9));
    h.Add("p99", q.Quantile(0.99)).Add("max", q.max());
    lat.Add(hop, h);
    char line[160];
    std::snprintf(line, sizeof(line), "    %-22s p50 %8.3f  p99 %8.3f  max %8.3f ms\n", hop.c_str(), q.Quantile(0.5),
                  q.Quantile(0.99), q.max());
    lat_text += line;
  }
  j.Add("latency_ms", lat);
  char extra[320];
  std::snprintf(extra, sizeof(extra),
                "  clock %s at %g Hz: %lld twists; cancelling frames: %lld dropped (no twist ever), %lld ticks before"
                " their twist, %lld stale-command stops; %lld resends; %lld ticks more than a frame late\n"
                "  latency per hop (cancelling frames):\n",
                Lockstep() ? "lockstep" : "realtime", config_.run().rate_hz(), static_cast<long long>(twists_received_),
                static_cast<long long>(dropped), static_cast<long long>(frames_without_twist_),
                static_cast<long long>(stale_stops_), static_cast<long long>(resends_),
                static_cast<long long>(rate_watch_.slips()));
  const std::string text = SummaryText(r) + extra + lat_text + drops_text;
  NRMC_RETURN_IF_ERROR(runtime::WriteRunSummary(config_.summary_path(), j, text));
  NRMC_RETURN_IF_ERROR(WriteTrace());
  // Tell the graph the run is over.
  runtime::CameraFrame frame;
  frame.frame = static_cast<uint64_t>(world_->frame());
  frame.t = world_->t();
  frame.pose = world_->pose();
  frame.intrinsics = world_->calibrated_camera();
  NRMC_RETURN_IF_ERROR(runtime::AnnounceRunDone(frame, state_w_, status(), "run complete"));
  summarized_ = true;
  loop_.Stop();
  return Status::Ok();
}

Status CameraSimNode::WriteTrace() const {
  const std::string& path = config_.frame_trace_path();
  if (path.empty()) return Status::Ok();
  std::FILE* out = std::fopen(path.c_str(), "w");
  if (out == nullptr) return Status::Io("cannot write the frame trace to " + path + ": " + std::strerror(errno));
  // Times in ns on this host's CLOCK_REALTIME; 0: never (a frame whose twist never came).
  std::fprintf(out,
               "frame,phase,due_ns,capture_ns,residual_px,passive_px,applied_frame,applied_age_ns,twist_rx_ns,"
               "tracker_in_ns,tracker_out_ns,predictor_in_ns,predictor_out_ns,servo_in_ns,servo_out_ns\n");
  for (size_t k = 0; k < trace_.size(); ++k) {
    const TraceRow& r = trace_[k];
    if (r.capture_ns == 0) continue;  // never rendered
    const nrmc_common_Stamps& s = r.stamps;
    std::fprintf(out, "%zu,%s,%lld,%lld,%.6f,%.6f,%lld,%lld,%lld,%lld,%lld,%lld,%lld,%lld,%lld\n", k,
                 RunPhaseName(world_->PhaseOf(static_cast<int64_t>(k))), static_cast<long long>(r.due_ns),
                 static_cast<long long>(r.capture_ns), r.residual_px, r.passive_px,
                 static_cast<long long>(r.applied_frame), static_cast<long long>(r.applied_age_ns),
                 static_cast<long long>(r.twist_rx_ns), static_cast<long long>(s.tracker_in_ns),
                 static_cast<long long>(s.tracker_out_ns), static_cast<long long>(s.predictor_in_ns),
                 static_cast<long long>(s.predictor_out_ns), static_cast<long long>(s.servo_in_ns),
                 static_cast<long long>(s.servo_out_ns));
  }
  const bool ok = std::fflush(out) == 0 && !std::ferror(out);
  if (std::fclose(out) != 0 || !ok) return Status::Io("cannot write the frame trace to " + path);
  return Status::Ok();
}

void CameraSimNode::TakeStatuses() {
  (void)status_r_.Take([&](const nrmc_system_ComponentStatus& s, const dds_sample_info_t&) {
    if (s.component == nullptr) return;
    peers_[s.component] = s.state;
    if (s.component != name()) peer_drops_[s.component] = runtime::DropsOf(s);
  });
}

bool CameraSimNode::GraphReady() {
  TakeStatuses();
  return runtime::PeersReady(peers_, config_.await_components()) && image_w_.Matched() > 0 && twist_r_.Matched() > 0;
}

Status CameraSimNode::StartRun() {
  NRMC_RETURN_IF_ERROR(status().Set(nrmc_system_STATE_RUNNING, "learning", 0));
  std::printf("camera-sim: graph ready; learning for %lld frames at %g Hz (%s)\n",
              static_cast<long long>(world_->learn_frames()), config_.run().rate_hz(), Lockstep() ? "lockstep" : "realtime");
  std::fflush(stdout);
  NRMC_RETURN_IF_ERROR(PublishFrame());
  if (Lockstep()) {
    resend_timer_.Set(dds_time() + static_cast<dds_duration_t>(0.25e9), [this] { return OnResend(); });
  } else {
    next_tick_ns_ = published_ns_ + static_cast<dds_duration_t>(Dt() * 1e9);
    tick_timer_.Set(next_tick_ns_, [this] { return OnTick(); });
  }
  return Status::Ok();
}

Status CameraSimNode::OnReady() {
  runtime::StartWhenGraphReady(
      &loop_, &start_timer_, [this] { return GraphReady(); }, config_.start_settle_s(), [this] { return StartRun(); });
  return Status::Ok();
}

Status CameraSimNode::AfterLoop(Status loop_status) {
  return runtime::RunSourceLoopEnd(std::move(loop_status), summarized_, "camera-sim");
}

}  // namespace nrmc::camera_sim
