// When to ask for a model update (docs/design.md, "Model update"), as a pure state machine
// the predictor feeds once per frame.
//
// Each frame brings its reference-view appearance, its time and the error of
// the prediction made for it one frame earlier (pixels). The trigger keeps the
// RMS of the last `window_frames` errors.
//
// The threshold is relative to the loop's own error level: what the
// predictor sees while cancelling goes through the view mapping (eq. 2) with
// model depths, whose bias alone gives a few pixels of persistent error with
// a perfectly good model (measured: ~2-5 px in the default run). The first
// full window is the baseline b (lowered, never raised, when the trigger
// re-arms after an update); an episode needs the windowed RMS above
//   T = max(threshold_px, relative_threshold * b),
// and ends below T * rearm_px / threshold_px (hysteresis). States:
//   armed       -> the windowed RMS rises above T (a full window): an episode
//                  opens; the window's frames start the batch.
//   collecting  -> every frame joins the batch; the RMS falling below the
//                  rearm level closes the episode with nothing sent (between
//                  the two the episode goes on);
//                  `request_frames` frames: Event::kRequest, the batch is ready.
//   in flight   -> until the caller reports the reply or the timeout.
//   cooling     -> no episode before cooldown_s after the request went out
//                  (whatever its outcome): a change that one update did not
//                  fix is retried, but never as a storm.
// Every decision is described by last_decision() for the log and the status
// topic. Not thread-safe.
#pragma once

#include <deque>
#include <string>
#include <utility>

#include <Eigen/Core>

#include "core/status.h"

namespace nrmc {

struct UpdateTriggerOptions {
  double threshold_px = 3.0;        // absolute floor of the error that opens an episode
  double rearm_px = 1.5;            // ... and of the one that closes it (< threshold_px)
  double relative_threshold = 2.5;  // x the baseline error (0: absolute thresholds only)
  int window_frames = 50;
  int request_frames = 600;   // frames per request (>= window_frames)
  double cooldown_s = 5;      // minimum time between two requests
};

Status ValidateUpdateTriggerOptions(const UpdateTriggerOptions& o);

class UpdateTrigger {
 public:
  enum class State { kArmed, kCollecting, kInFlight, kCooling };
  enum class Event { kNone, kBaseline, kOpened, kClosed, kRequest, kRearmed };

  explicit UpdateTrigger(UpdateTriggerOptions options);

  // Feeds one frame. error_px < 0: no prediction was made for it (the
  // window is restarted: errors are only compared over consecutive frames).
  Event Observe(const Eigen::VectorXd& appearance, double t, double error_px);
  // After kRequest (the trigger is then in flight): the batch to send (D x m,
  // times m); kept until the next request.
  const Eigen::MatrixXd& batch() const { return batch_; }
  const Eigen::VectorXd& batch_times() const { return batch_times_; }
  // The outcome of the request in flight: its reply (ok or not), a timeout or
  // a failure to send. Starts the cool-down (counted from the request).
  void Completed(bool ok, const std::string& what);

  State state() const { return state_; }
  static const char* StateName(State s);
  double windowed_error_px() const;  // RMS over the current window (0 if empty)
  double baseline_px() const { return baseline_; }  // < 0 until measured
  double open_threshold_px() const;   // T
  double close_threshold_px() const;  // T * rearm_px / threshold_px
  const std::string& last_decision() const { return decision_; }
  int requests() const { return requests_; }
  int episodes() const { return episodes_; }

 private:
  UpdateTriggerOptions options_;
  State state_ = State::kArmed;
  std::deque<double> errors_;
  double sum_e2_ = 0;
  std::deque<std::pair<Eigen::VectorXd, double>> recent_;  // the window's frames
  std::deque<std::pair<Eigen::VectorXd, double>> collected_;
  Eigen::MatrixXd batch_;
  Eigen::VectorXd batch_times_;
  double last_request_t_ = -1e300;
  double baseline_ = -1;
  double last_t_ = 0;
  int requests_ = 0, episodes_ = 0;
  std::string decision_;
};

}  // namespace nrmc
