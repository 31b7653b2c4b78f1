// camera-sim: the simulated world and the judge of the run, over DDS.
//
// A thin adapter on the camera-world stage (core/stages/camera_world.h: the
// object, the render, the phases, the actuation delay, the judge's sums;
// docs/design.md, "Stages"): publishes each frame's image + camera state +
// ground truth (+ the partial 3-D model, latched), hands the stage the twists,
// the model and the predictions it receives, and keeps what only a process
// has: the clocks, the readiness gate, twist bookkeeping, per-hop latencies,
// status and the run summary (the in-process driver's keys plus these).
//
// Phases: LEARNING at the reference pose for learn_seconds; WAITING (at the
// reference pose) until the model is on the model topic; CANCELLING from the
// working pose for cancel_seconds; then DONE and exit.
// Clocks: lockstep (frame k+1 after twist k; a frame without twist is sent
// again) or realtime (a timer at rate_hz; the latest twist younger than
// stale_twist_s is applied, an older one stops the camera).
// Single-threaded (one Loop).
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "config.pb.h"
#include "config/config.h"
#include "core/camera.h"
#include "core/quantile_sketch.h"
#include "core/stages/camera_world.h"
#include "core/stages/judge.h"
#include "runtime/component.h"
#include "runtime/messages.h"
#include "runtime/rate_watch.h"
#include "runtime/status_reporter.h"

namespace nrmc::camera_sim {

// Per-hop latencies (ms) of the cancelling frames, in bounded memory: a
// quantile sketch per hop (core/quantile_sketch.h: p50/p90/p99 within 0.5 %,
// count and max exact; docs/design.md, "Long runs").
struct HopLatencies {
  std::map<std::string, QuantileSketch> ms;
  void Add(const nrmc_common_Stamps& s, int64_t camera_in_ns);
};

class CameraSimNode : public runtime::Component {
 public:
  using Config = config::CameraSimConfig;
  static runtime::NodeInfo Info();
  // The configuration's rules, then what the image type carries (runtime::CheckImageCapacity).
  static Status Validate(const Config& c, const std::string& source);
  static Result<std::unique_ptr<CameraSimNode>> Create(const Config& config, const runtime::Participant& participant);

 private:
  friend class runtime::Component;
  CameraSimNode(const Config& config, const runtime::Participant& participant, std::unique_ptr<CameraWorld> world);
  Status Init() override;
  // READY at once; the run starts once GraphReady() holds (OnReady), after start_settle_s.
  bool Ready() override { return true; }
  std::string ReadyDetail() const override { return "waiting for the graph"; }
  Status OnReady() override;
  // OK once the run was summarized; an error when it was stopped before.
  Status AfterLoop(Status loop_status) override;
  Status PublishFrame();        // renders and publishes frame k_
  Status OnTwist();
  // Why twist `t` (for frame f) is refused (docs/design.md, "Safety envelope"): kEnvelope
  // (any frame), then, unless it repeats the last twist's frame, kFrame (a future frame,
  // older than the last, realtime: too far behind); none: applied (or a repeat).
  struct TwistRefusal {
    runtime::Refusal reason;
    std::string why;
  };
  std::optional<TwistRefusal> CheckTwist(const nrmc_control_Twist& t, int64_t f) const;
  Status OnModel();
  Status OnPrediction();
  Status OnDesired();
  Status OnTick();              // realtime timer
  Status OnResend();            // lockstep timer
  Status Advance(const Vector6d& twist);  // the stage moves to the next frame (or waits / finishes)
  Status Finish();               // the last frame is done: wait for stragglers, then WriteSummary
  Status WriteSummary();
  double Dt() const { return 1.0 / config_.run().rate_hz(); }
  bool Lockstep() const { return config_.run().clock() != config::REALTIME; }

  Config config_;
  runtime::Writer<nrmc_camera_Image> image_w_;
  runtime::Writer<nrmc_common_CameraState> state_w_;
  runtime::Writer<nrmc_camera_GroundTruth> truth_w_;
  runtime::Writer<nrmc_camera_ObjectModel> object_w_;
  runtime::Reader<nrmc_control_Twist> twist_r_;
  runtime::Reader<nrmc_model_AppearanceModel> model_r_;
  runtime::Reader<nrmc_control_Prediction> prediction_r_;
  runtime::Reader<nrmc_vision_Features> desired_r_;  // s_d's frame: the judge's reference (OnDesired)
  bool reference_taken_ = false;
  runtime::Reader<nrmc_system_ComponentStatus> status_r_;  // the start gate's, the summary's counts
  std::map<std::string, nrmc_system_ComponentState> peers_;
  std::map<std::string, runtime::ComponentDrops> peer_drops_;  // the other components' latest counts
  void TakeStatuses();  // into peers_ and peer_drops_
  bool GraphReady();
  Status StartRun();  // the first frame, then the resend or tick timer
  runtime::Loop::Timer start_timer_, resend_timer_, tick_timer_, summary_timer_;

  std::unique_ptr<CameraWorld> world_;  // the world, the render, the judge
  bool waiting_for_model_ = false, have_model_ = false, done_ = false, summarized_ = false;
  int64_t published_ns_ = 0, last_send_ns_ = 0, waiting_since_ns_ = 0;  // first and latest send of the frame
  // Latest twist (realtime).
  std::optional<nrmc_control_Twist> latest_twist_;
  int64_t latest_twist_rx_ns_ = 0;
  LoopCounters counters_;      // the other stages' counters, as their samples carry them
  int64_t cancel_twists_ = 0;  // distinct cancelling frames whose twist arrived
  int64_t twists_received_ = 0,
          frames_without_twist_ = 0,  // realtime: ticks at which the twist for the frame had not come yet
          stale_stops_ = 0, resends_ = 0;
  int64_t resends_for_frame_ = 0, resent_of_ns_ = 0;  // lockstep: resends of the frame first sent at resent_of_ns_
  int64_t next_tick_ns_ = 0;      // realtime: when the next frame is due (fixed-rate schedule)
  runtime::RateWatch rate_watch_{"camera-sim", config_.run().rate_hz()};  // realtime: whether the ticks keep the rate
  int64_t stopped_since_k_ = -1;  // realtime: the camera has been stopped (stale twist) since this frame, or -1
  int64_t last_twist_frame_ = -1;
  double max_applied_age_ms_ = 0;  // realtime: the oldest command ever applied
  HopLatencies latency_;
  std::string mode_ = "unknown";
  // The per-frame trace (camera_sim.frame_trace_path): one row per rendered frame.
  struct TraceRow {
    int64_t due_ns = 0, capture_ns = 0;  // the tick's schedule (realtime) and the image's stamp
    double residual_px = 0, passive_px = 0;
    int64_t applied_frame = -1, applied_age_ns = -1;  // the twist applied when this frame was rendered
    int64_t twist_rx_ns = 0;                          // this frame's own twist: when it came, its stamps
    nrmc_common_Stamps stamps{};
  };
  std::vector<TraceRow> trace_;
  int64_t due_ns_ = 0, applied_frame_ = -1, applied_age_ns_ = -1;  // of the tick being rendered
  Status WriteTrace() const;
};

}  // namespace nrmc::camera_sim
