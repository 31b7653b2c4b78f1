// The update trigger's state machine: opens only on a persistent error over a
// full window, collects the window plus the following frames, closes with
// hysteresis, one request in flight, cool-down between requests, no storms.
#include "core/update_trigger.h"

#include <gtest/gtest.h>

namespace nrmc {
namespace {

using Event = UpdateTrigger::Event;
using State = UpdateTrigger::State;

UpdateTriggerOptions Options() {
  UpdateTriggerOptions o;
  o.threshold_px = 1.0;
  o.rearm_px = 0.5;
  o.window_frames = 10;
  o.request_frames = 30;
  o.cooldown_s = 1.0;
  o.relative_threshold = 0;  // absolute thresholds (the relative one has its own test)
  return o;
}

Eigen::VectorXd A(double v) { return Eigen::VectorXd::Constant(2, v); }

TEST(UpdateTriggerTest, ValidatesOptions) {
  EXPECT_TRUE(ValidateUpdateTriggerOptions(Options()).ok());
  UpdateTriggerOptions o = Options();
  o.rearm_px = 1.0;
  EXPECT_FALSE(ValidateUpdateTriggerOptions(o).ok());
  o = Options();
  o.request_frames = 5;
  EXPECT_FALSE(ValidateUpdateTriggerOptions(o).ok());
}

TEST(UpdateTriggerTest, ShortSpikesDoNotOpenAnEpisode) {
  UpdateTrigger trig(Options());
  // One big error in a window of small ones: RMS sqrt((9 * 0.01 + 9) / 10) ~ 0.95 < 1.
  for (int k = 0; k < 200; ++k) {
    const double e = k % 10 == 0 ? 3.0 : 0.1;
    EXPECT_EQ(trig.Observe(A(k), k * 0.01, e), Event::kNone) << k;
  }
  EXPECT_EQ(trig.state(), State::kArmed);
  EXPECT_EQ(trig.episodes(), 0);
}

TEST(UpdateTriggerTest, NeedsAFullWindow) {
  UpdateTrigger trig(Options());
  for (int k = 0; k < 9; ++k) EXPECT_EQ(trig.Observe(A(k), k * 0.01, 5.0), Event::kNone);
  EXPECT_EQ(trig.Observe(A(9), 0.09, 5.0), Event::kOpened);
  // A frame without a prediction restarts the window.
  UpdateTrigger trig2(Options());
  for (int k = 0; k < 30; ++k) EXPECT_EQ(trig2.Observe(A(k), k * 0.01, k % 5 == 4 ? -1.0 : 5.0), Event::kNone);
}

TEST(UpdateTriggerTest, CollectsTheWindowAndTheFramesAfterIt) {
  UpdateTrigger trig(Options());
  int k = 0;
  for (; k < 20; ++k) trig.Observe(A(k), k * 0.01, 0.1);
  Event e = Event::kNone;
  for (; e != Event::kOpened; ++k) e = trig.Observe(A(k), k * 0.01, 5.0);
  const int opened_at = k - 1;
  // 5.0 px errors: the RMS crosses 1 px once 1 of 10... with 9 small and the rest big it needs
  // e^2 sum > 10: the first frame with the new error already (sqrt((9 * 0.01 + 25) / 10) = 1.58).
  EXPECT_EQ(opened_at, 20);
  EXPECT_TRUE(trig.last_decision().find("collecting") != std::string::npos) << trig.last_decision();
  for (; e != Event::kRequest; ++k) e = trig.Observe(A(k), k * 0.01, 5.0);
  ASSERT_EQ(trig.batch().cols(), 30);
  // The batch starts with the window that opened the episode (frames 11..20) and runs on.
  EXPECT_DOUBLE_EQ(trig.batch()(0, 0), 11.0);
  EXPECT_DOUBLE_EQ(trig.batch()(0, 29), 40.0);
  EXPECT_DOUBLE_EQ(trig.batch_times()(0), 0.11);
  EXPECT_EQ(trig.state(), State::kInFlight);
  EXPECT_EQ(trig.requests(), 1);
}

TEST(UpdateTriggerTest, HysteresisClosesAnEpisodeOnlyBelowRearm) {
  UpdateTriggerOptions o = Options();
  o.request_frames = 100;
  UpdateTrigger trig(o);
  int k = 0;
  Event e = Event::kNone;
  for (; e != Event::kOpened; ++k) e = trig.Observe(A(k), k * 0.01, 2.0);
  // Between rearm (0.5) and threshold (1.0): the episode goes on.
  for (int j = 0; j < 15; ++j, ++k) EXPECT_EQ(trig.Observe(A(k), k * 0.01, 0.8), Event::kNone);
  EXPECT_EQ(trig.state(), State::kCollecting);
  // Below rearm over the window: closed, nothing sent.
  for (; e != Event::kClosed; ++k) {
    e = trig.Observe(A(k), k * 0.01, 0.1);
    ASSERT_NE(e, Event::kRequest);
  }
  EXPECT_EQ(trig.state(), State::kArmed);
  EXPECT_EQ(trig.requests(), 0);
}

TEST(UpdateTriggerTest, OneInFlightThenCooldownNoStorm) {
  UpdateTrigger trig(Options());
  int k = 0, requests = 0;
  double first_request_t = -1, second_request_t = -1;
  // A persistent large error for 10 s at 100 Hz; the reply comes 5 frames after each request.
  int reply_at = -1;
  for (; k < 1000; ++k) {
    const double t = k * 0.01;
    const Event e = trig.Observe(A(k), t, 5.0);
    if (e == Event::kRequest) {
      ++requests;
      (requests == 1 ? first_request_t : second_request_t) = t;
      reply_at = k + 5;
      EXPECT_EQ(trig.state(), State::kInFlight);
    }
    if (k == reply_at) trig.Completed(true, "model v2");
    if (requests == 2) break;
  }
  ASSERT_EQ(requests, 2);
  // The second request: cool-down (1 s from the first) + a new window is already full + 30 frames.
  EXPECT_GE(second_request_t - first_request_t, 1.0);
  EXPECT_LE(second_request_t - first_request_t, 1.0 + 0.31);
  // While in flight nothing is sent, however long the reply takes.
  UpdateTrigger slow(Options());
  int sent = 0;
  for (int j = 0; j < 2000; ++j)
    if (slow.Observe(A(j), j * 0.01, 5.0) == Event::kRequest) ++sent;
  EXPECT_EQ(sent, 1);
  EXPECT_EQ(slow.state(), State::kInFlight);
  slow.Completed(false, "timeout after 10 s");
  EXPECT_TRUE(slow.last_decision().find("update failed: timeout") != std::string::npos) << slow.last_decision();
  EXPECT_EQ(slow.state(), State::kCooling);
}

TEST(UpdateTriggerTest, ThresholdIsRelativeToTheBaselineError) {
  UpdateTriggerOptions o = Options();
  o.relative_threshold = 2.5;
  UpdateTrigger trig(o);
  // A stationary 2 px error (the view mapping's bias): the baseline; nothing opens.
  int k = 0;
  for (; k < 9; ++k) EXPECT_EQ(trig.Observe(A(k), k * 0.01, 2.0), Event::kNone);
  EXPECT_EQ(trig.Observe(A(k), k * 0.01, 2.0), Event::kBaseline);
  ++k;
  EXPECT_DOUBLE_EQ(trig.baseline_px(), 2.0);
  EXPECT_DOUBLE_EQ(trig.open_threshold_px(), 5.0);   // max(1, 2.5 * 2)
  EXPECT_DOUBLE_EQ(trig.close_threshold_px(), 2.5);  // 5 * 0.5 / 1
  EXPECT_TRUE(trig.last_decision().find("baseline prediction error 2.000 px") != std::string::npos);
  for (; k < 500; ++k) ASSERT_EQ(trig.Observe(A(k), k * 0.01, 4.5), Event::kNone) << "4.5 px < 5 px opened";
  // Twice the threshold for long enough opens.
  Event e = Event::kNone;
  for (; e == Event::kNone && k < 600; ++k) e = trig.Observe(A(k), k * 0.01, 8.0);
  EXPECT_EQ(e, Event::kOpened);
  // Back to the baseline closes (below 2.5 px), nothing sent.
  for (e = Event::kNone; e == Event::kNone && k < 700; ++k) e = trig.Observe(A(k), k * 0.01, 2.0);
  EXPECT_EQ(e, Event::kClosed);
  EXPECT_EQ(trig.requests(), 0);
}

}  // namespace
}  // namespace nrmc
