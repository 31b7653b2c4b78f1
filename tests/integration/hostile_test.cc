// Hostile participants on a running graph (docs/design.md, "Writer identity",
// "Safety envelope", "Clocks"): the test's own participant joins the domain
// of an nrmc-launch run and publishes on every topic a node reads — once
// without an identity (refused by the writer check) and once with the
// identity of the topic's real writer, so the content, frame and envelope
// checks are what is tested: malformed lengths, NaN, a 100000 x 100000 image
// header on 16 bytes, replayed old frames, frames that cannot be the next
// (a twist for k + 100 or features for k + 1 once stalled lockstep for
// ever), a twist outside the servo's limits, a foreign twist answering every
// frame (it was applied: rho 0.13). The forged future frames are k + 50 and
// more, k being the camera's frame when the intruder looks: the graph moves a
// frame every few ms, so k + 1 or k + 3 may be the next by the time they
// arrive, and a well-formed next frame with the real writer's identity is
// what only DDS Security can refuse (docs/design.md, "Safety envelope"). Every process keeps running, counts what
// it refused (status topic, the summary's dropped_by_component), and the
// lockstep run gives the in-process rho digit for digit; in realtime a flood
// of twists numbered from 1e9 does not lock the servo out.
//
// DDS domains (one per test; every integration test has its own):
//   211 LockstepRunRefusesHostileSamplesAndMatchesInProcess
//   212 RealtimeFloodFromFrame1e9DoesNotLockTheServoOut
//   213 LockstepTimeoutNamesWhoWaitedForWhat
#include <signal.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <optional>
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "config/config.h"
#include "core/closed_loop.h"
#include "process_util.h"
#include "runtime/messages.h"
#include "runtime/participant.h"
#include "runtime/status_reporter.h"
#include "runtime/topic_table.h"
#include "runtime/types.h"

namespace nrmc::itest {
namespace {

constexpr unsigned kDomainLockstep = 211;
constexpr unsigned kDomainRealtime = 212;
constexpr unsigned kDomainTimeout = 213;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

namespace topics = runtime::topics;
using runtime::Writer;

// A writer of a table topic with the table's QoS, speaking for `as` ("": the
// intruder's own name, no identity a node admits).
template <typename T>
Writer<T> WriterAs(const runtime::Participant& p, const char* topic, bool realtime, const std::string& as) {
  runtime::RunQos run;
  run.realtime = realtime;
  auto port = runtime::PortFor(topic, run);
  EXPECT_TRUE(port.ok());
  auto w = Writer<T>::Create(p, *port, as);
  EXPECT_TRUE(w.ok()) << topic << ": " << w.status().message();
  return std::move(w).value();
}

// A deep copy of a received camera state (its depth sequence owned here).
struct StateCopy {
  nrmc_common_CameraState msg{};
  std::vector<double> depth;
  void From(const nrmc_common_CameraState& s) {
    msg = s;
    depth.assign(s.depth._buffer, s.depth._buffer + s.depth._length);
  }
  nrmc_common_CameraState& Msg() {
    runtime::Borrow(&msg.depth, depth);
    return msg;
  }
};

// A deep copy of a received features sample.
struct FeaturesCopy {
  nrmc_vision_Features msg{};
  StateCopy state;
  std::vector<nrmc_vision_Feature> points;
  void From(const nrmc_vision_Features& f) {
    msg = f;
    state.From(f.state);
    points.assign(f.points._buffer, f.points._buffer + f.points._length);
  }
  nrmc_vision_Features& Msg() {
    msg.state = state.Msg();
    runtime::Borrow(&msg.points, points);
    return msg;
  }
};

// The intruder's tool readers: the camera state (which frame the camera is
// at) and the real features (copied to forge well-formed ones).
struct Watch {
  explicit Watch(const runtime::Participant& p, bool realtime) {
    runtime::RunQos run;
    run.realtime = realtime;
    state_r = std::move(runtime::Reader<nrmc_common_CameraState>::Create(p, *runtime::PortFor(topics::kCameraState, run)))
                  .value();
    features_r =
        std::move(runtime::Reader<nrmc_vision_Features>::Create(p, *runtime::PortFor(topics::kFeatures, run))).value();
  }
  // The newest camera state and features since the last call (frame -1: none new).
  int64_t Poll() {
    int64_t newest = -1;
    (void)state_r.Take([&](const nrmc_common_CameraState& s, const dds_sample_info_t&) {
      if (!std::isfinite(s.t)) return;  // the intruder's own forged state
      if (static_cast<int64_t>(s.frame) > newest) {
        newest = static_cast<int64_t>(s.frame);
        state.From(s);
      }
    });
    (void)features_r.Take([&](const nrmc_vision_Features& f, const dds_sample_info_t&) {
      if (f.points._length > 0) {
        features.From(f);
        have_features = true;
      }
    });
    return newest;
  }
  runtime::Reader<nrmc_common_CameraState> state_r;
  runtime::Reader<nrmc_vision_Features> features_r;
  StateCopy state;
  FeaturesCopy features;
  bool have_features = false;
};

nrmc_control_Twist Twist(int64_t frame, double vx) {
  nrmc_control_Twist t{};
  t.frame = static_cast<uint64_t>(frame);
  t.t = frame * 0.01;
  t.phase = nrmc_common_PHASE_CANCELLING;
  t.mode = 3;
  t.velocity[0] = vx;
  return t;
}

// The count the summary gives `component` for `key` ("<topic> <reason>"), or -1.
double Refused(const std::string& summary, const std::string& component, const std::string& key) {
  const size_t by = summary.find("\"dropped_by_component\"");
  if (by == std::string::npos) return -1;
  return JsonNested(summary.substr(by), component, key).value_or(-1);
}

// The in-process summary of a compose file (what lockstep must reproduce).
Result<SimulationResult> InProcess(const std::string& compose_path) {
  NRMC_ASSIGN_OR_RETURN(const config::Compose compose, config::LoadCompose(compose_path));
  NRMC_ASSIGN_OR_RETURN(const SimulationConfig sim, config::ToSimulationConfig(compose));
  return RunSimulation(sim);
}

TEST(HostileTest, LockstepRunRefusesHostileSamplesAndMatchesInProcess) {
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  const std::string compose = DataFile("lockstep-short.pbtxt");
  std::string error;
  std::unique_ptr<Process> launch = Process::Start({LaunchBinary(), compose, "--domain", std::to_string(kDomainLockstep),
                                                    "--out", tmp / "out", "--timeout", "150"},
                                                   &error);
  ASSERT_NE(launch, nullptr) << error;

  auto p = runtime::Participant::Create(kDomainLockstep, "intruder");
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  Watch watch(*p, false);
  // Without an identity (the probe's foreign participant) ...
  auto foreign_twist = WriterAs<nrmc_control_Twist>(*p, topics::kTwist, false, "");
  auto foreign_features = WriterAs<nrmc_vision_Features>(*p, topics::kFeatures, false, "");
  auto foreign_status = WriterAs<nrmc_system_ComponentStatus>(*p, topics::kStatus, false, "");
  // ... and with each topic's real writer's identity.
  auto twist = WriterAs<nrmc_control_Twist>(*p, topics::kTwist, false, "servo-controller");
  auto features = WriterAs<nrmc_vision_Features>(*p, topics::kFeatures, false, "feature-tracker");
  auto desired = WriterAs<nrmc_vision_Features>(*p, topics::kDesiredFeatures, false, "feature-tracker");
  auto image = WriterAs<nrmc_camera_Image>(*p, topics::kImage, false, "camera-sim");
  auto object = WriterAs<nrmc_camera_ObjectModel>(*p, topics::kObjectModel, false, "camera-sim");
  auto state = WriterAs<nrmc_common_CameraState>(*p, topics::kCameraState, false, "camera-sim");
  auto truth = WriterAs<nrmc_camera_GroundTruth>(*p, topics::kGroundTruth, false, "camera-sim");
  auto prediction = WriterAs<nrmc_control_Prediction>(*p, topics::kPrediction, false, "predictor");

  ASSERT_TRUE(launch->WaitForLine("servo-controller: s_d captured", 90).has_value()) << Tail(launch->lines());
  std::vector<double> seven(7, 0.5), nan6 = {0.1, 0.2, kNaN, 0.3, 0.4, 1.0}, three = {0.1, 0.2, 0.3};
  int rounds = 0;
  const auto start = Clock::now();
  while (rounds < 40 && SecondsSince(start) < 60 && launch->Running()) {
    launch->Pump(0.005);
    const int64_t k = watch.Poll();
    if (k < 0 || !watch.have_features || watch.state.msg.phase != nrmc_common_PHASE_CANCELLING) continue;
    ++rounds;
    // Twists: a foreign one answering the frame (it was applied); as the servo:
    // k + 100 (it stalled lockstep), a replayed old frame, and one outside the limits.
    ASSERT_TRUE(foreign_twist.Write(Twist(k, 0.3)).ok());
    ASSERT_TRUE(twist.Write(Twist(k + 100, 0.0)).ok());
    ASSERT_TRUE(twist.Write(Twist(k - 30, 0.0)).ok());
    ASSERT_TRUE(twist.Write(Twist(k + 1, 5.0)).ok());  // |v| 5 m/s > 2 m/s
    // Features as the tracker: well-formed for k + 50 (k + 1 stalled lockstep), an old
    // frame replayed, a NaN pixel, one point too many; and foreign ones.
    FeaturesCopy f = watch.features;
    f.state.msg.frame = static_cast<uint64_t>(k + 50);
    ASSERT_TRUE(features.Write(f.Msg()).ok());
    f.state.msg.frame = static_cast<uint64_t>(std::max<int64_t>(0, k - 40));
    ASSERT_TRUE(features.Write(f.Msg()).ok());
    f.state.msg.frame = static_cast<uint64_t>(k);
    ASSERT_TRUE(foreign_features.Write(f.Msg()).ok());
    f.points[0].u = kNaN;
    ASSERT_TRUE(features.Write(f.Msg()).ok());
    ASSERT_TRUE(desired.Write(f.Msg()).ok());
    f.points[0].u = 320;
    f.points.push_back(f.points.back());
    f.points.back().id = static_cast<int32_t>(f.points.size() - 1);
    f.state.depth.push_back(1.0);
    ASSERT_TRUE(features.Write(f.Msg()).ok());
    // Images as camera-sim: a 100000 x 100000 header on 16 bytes, and a
    // well-formed one for a frame that cannot be the next.
    auto img = std::make_unique<nrmc_camera_Image>();  // 315 kB: not on the stack
    StateCopy s = watch.state;
    ASSERT_TRUE(runtime::ToImageState(s.Msg(), &img->state).ok());
    img->width = img->height = 100000;
    ASSERT_TRUE(image.Write(*img).ok());
    s.msg.frame = static_cast<uint64_t>(k + 60);
    ASSERT_TRUE(runtime::ToImageState(s.Msg(), &img->state).ok());
    img->width = 640;
    img->height = 480;
    ASSERT_TRUE(image.Write(*img).ok());
    // The object model: not 3N, then NaN.
    nrmc_camera_ObjectModel om{};
    runtime::Borrow(&om.points_w, seven);
    ASSERT_TRUE(object.Write(om).ok());
    runtime::Borrow(&om.points_w, nan6);
    ASSERT_TRUE(object.Write(om).ok());
    // A prediction of the wrong length (servo and camera-sim read it).
    nrmc_control_Prediction pr{};
    pr.frame = static_cast<uint64_t>(k);
    pr.usable = true;
    runtime::Borrow(&pr.feedforward, three);
    runtime::Borrow(&pr.predicted_reference, three);
    ASSERT_TRUE(prediction.Write(pr).ok());
    // Camera state and ground truth with NaN (only tools read them).
    s.msg.t = kNaN;
    ASSERT_TRUE(state.Write(s.Msg()).ok());
    nrmc_camera_GroundTruth gt{};
    gt.frame = static_cast<uint64_t>(k);
    gt.residual_px = kNaN;
    ASSERT_TRUE(truth.Write(gt).ok());
    // A foreign status claiming the servo failed.
    nrmc_system_ComponentStatus st{};
    st.component = const_cast<char*>("servo-controller");
    st.host = const_cast<char*>("intruder");
    st.detail = st.last_warning = const_cast<char*>("");
    st.state = nrmc_system_STATE_FAILED;
    ASSERT_TRUE(foreign_status.Write(st).ok());
  }
  std::printf("[integration] hostile lockstep: %d rounds of hostile samples in %.1f s\n", rounds, SecondsSince(start));
  EXPECT_EQ(rounds, 40) << Tail(launch->lines());

  ASSERT_TRUE(launch->Wait(150)) << "nrmc-launch still running (a lockstep stall?)\n" << Tail(launch->lines());
  const std::vector<std::string>& lines = launch->lines();
  ASSERT_EQ(launch->exit_code(), 0) << Tail(lines, 80);
  for (const Started& s : StartedPids(lines)) EXPECT_TRUE(ProcessGone(s.pid)) << s.name << " left behind";
  EXPECT_EQ(CountLines(lines, "restarting"), 0) << "a process fell over\n" << Tail(lines, 80);
  const std::string summary = ReadFile(tmp / "out/summary.json");
  ASSERT_FALSE(summary.empty()) << Tail(lines, 80);

  // rho digit for digit: nothing hostile reached the loop.
  const Result<SimulationResult> ref = InProcess(compose);
  ASSERT_TRUE(ref.ok()) << ref.status().ToString();
  const std::string ref_json = SummaryJson(*ref).ToString();
  std::smatch m;
  ASSERT_TRUE(std::regex_search(ref_json, m, std::regex("\"ratio\": [^,\\n]+")));
  EXPECT_NE(summary.find(m[0].str()), std::string::npos) << "in-process " << m[0].str() << "\n" << summary;
  std::printf("[integration] hostile lockstep: %s (in process %.11g), graph %.11g, %.0f resends\n", m[0].str().c_str(),
              ref->ratio, JsonNumber(summary, "ratio").value_or(-1),
              JsonNumber(summary, "lockstep_resends").value_or(-1));

  // Counted where each was refused, by reason and topic, and summed.
  struct Want {
    const char* component;
    std::string key;
  };
  const std::vector<Want> wants = {
      {"camera-sim", "nrmc/control/twist writer"},
      {"camera-sim", "nrmc/control/twist frame"},
      {"camera-sim", "nrmc/control/twist envelope"},
      {"camera-sim", "nrmc/control/prediction malformed"},
      {"camera-sim", "nrmc/system/status writer"},
      {"feature-tracker", "nrmc/camera/image malformed"},
      {"feature-tracker", "nrmc/camera/image frame"},
      {"feature-tracker", "nrmc/camera/object_model malformed"},
      {"servo-controller", "nrmc/vision/features writer"},
      {"servo-controller", "nrmc/vision/features frame"},
      {"servo-controller", "nrmc/vision/features malformed"},
      {"servo-controller", "nrmc/vision/desired_features malformed"},
      {"servo-controller", "nrmc/control/prediction malformed"},
      {"predictor", "nrmc/vision/features writer"},
      {"predictor", "nrmc/vision/features frame"},
      {"predictor", "nrmc/vision/features malformed"},
      {"manifold-learner", "nrmc/vision/features writer"},
      {"manifold-learner", "nrmc/vision/features malformed"},
  };
  double sum = 0;
  for (const char* c : {"camera-sim", "feature-tracker", "manifold-learner", "predictor", "servo-controller"}) {
    const double d = JsonNested(summary.substr(summary.find("\"dropped_by_component\"")), c, "dropped").value_or(-1);
    std::printf("[integration]   %s dropped %.0f\n", c, d);
    sum += d;
  }
  for (const Want& w : wants) {
    const double n = Refused(summary, w.component, w.key);
    std::printf("[integration]   %s: %s %.0f\n", w.component, w.key.c_str(), n);
    EXPECT_GE(n, 1) << w.component << " " << w.key << "\n" << summary;
  }
  EXPECT_EQ(JsonNumber(summary, "dropped_samples").value_or(-1), sum);
  EXPECT_GE(sum, 40 * 10);
  // The summary text names who dropped what; each new writer was named once.
  EXPECT_GE(FindLine(lines, "dropped samples: "), 0) << Tail(lines, 80);
  EXPECT_GE(FindLine(lines, "nrmc/control/twist: refused a sample from writer "), 0) << Tail(lines, 80);
}

// Realtime: a flood of twists with the servo's identity numbered from 1e9
// locked the real servo out (rho 1.76, 1392 stale-command stops): all are
// future frames now, refused and counted, and the real twists keep coming.
TEST(HostileTest, RealtimeFloodFromFrame1e9DoesNotLockTheServoOut) {
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  std::string error;
  std::unique_ptr<Process> launch =
      Process::Start({LaunchBinary(), DataFile("realtime-short.pbtxt"), "--domain", std::to_string(kDomainRealtime),
                      "--out", tmp / "out", "--timeout", "90"},
                     &error);
  ASSERT_NE(launch, nullptr) << error;
  auto p = runtime::Participant::Create(kDomainRealtime, "intruder");
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  auto twist = WriterAs<nrmc_control_Twist>(*p, topics::kTwist, true, "servo-controller");
  auto foreign = WriterAs<nrmc_control_Twist>(*p, topics::kTwist, true, "");
  ASSERT_TRUE(launch->WaitForLine("servo-controller: s_d captured", 60).has_value()) << Tail(launch->lines());
  const auto start = Clock::now();
  int64_t sent = 0;
  while (SecondsSince(start) < 4 && launch->Running()) {
    ASSERT_TRUE(twist.Write(Twist(1000000000 + sent, 0.0)).ok());
    ASSERT_TRUE(foreign.Write(Twist(1000000000 + sent, 0.3)).ok());
    ++sent;
    launch->Pump(0.002);
  }
  std::printf("[integration] realtime flood: %lld twists from frame 1e9 in %.1f s (x2 writers)\n",
              static_cast<long long>(sent), SecondsSince(start));
  ASSERT_TRUE(launch->Wait(90)) << Tail(launch->lines());
  const std::vector<std::string>& lines = launch->lines();
  ASSERT_EQ(launch->exit_code(), 0) << Tail(lines, 80);
  const std::string summary = ReadFile(tmp / "out/summary.json");
  ASSERT_FALSE(summary.empty()) << Tail(lines, 80);
  const double stops = JsonNumber(summary, "stale_twist_stops").value_or(-1);
  const double ratio = JsonNumber(summary, "ratio").value_or(-1);
  const double frame_refusals = Refused(summary, "camera-sim", "nrmc/control/twist frame");
  const double writer_refusals = Refused(summary, "camera-sim", "nrmc/control/twist writer");
  std::printf("[integration] realtime flood: rho %.4f, %.0f stale-command stops, refused %.0f (frame) %.0f (writer)\n",
              ratio, stops, frame_refusals, writer_refusals);
  EXPECT_GE(frame_refusals, sent / 2);  // the reader keeps the last 16 per take
  EXPECT_GE(writer_refusals, sent / 2);
  EXPECT_LT(stops, 100) << "the real servo was locked out";
  EXPECT_LT(ratio, 0.3);  // the band of the realtime-short runs (tests/integration/restart_test.cc)
}

// A lockstep wait that cannot end: the servo stopped (SIGSTOP) and a short
// lockstep_timeout_s. The run fails within seconds, naming who waited for what.
TEST(HostileTest, LockstepTimeoutNamesWhoWaitedForWhat) {
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  std::string compose = ReadFile(DataFile("lockstep-short.pbtxt"));
  compose = std::regex_replace(compose, std::regex("seed: 1\n"), "seed: 1\n  lockstep_resend_s: 0.5\n  lockstep_timeout_s: 3\n");
  WriteFile(tmp / "timeout.pbtxt", compose);
  std::string error;
  std::unique_ptr<Process> launch = Process::Start(
      {LaunchBinary(), tmp / "timeout.pbtxt", "--domain", std::to_string(kDomainTimeout), "--out", tmp / "out",
       "--timeout", "90"},
      &error);
  ASSERT_NE(launch, nullptr) << error;
  const std::optional<std::string> started = launch->WaitForLine("launcher: started servo-controller (pid", 30);
  ASSERT_TRUE(started.has_value()) << Tail(launch->lines());
  std::smatch m;
  ASSERT_TRUE(std::regex_search(*started, m, std::regex("\\(pid ([0-9]+)\\)"))) << *started;
  const pid_t servo = static_cast<pid_t>(std::stol(m[1].str()));
  ASSERT_TRUE(launch->WaitForLine("servo-controller: s_d captured", 60).has_value()) << Tail(launch->lines());
  ASSERT_EQ(kill(servo, SIGSTOP), 0);
  const auto stopped = Clock::now();
  ASSERT_TRUE(launch->Wait(60)) << Tail(launch->lines());
  kill(servo, SIGCONT);
  const std::vector<std::string>& lines = launch->lines();
  std::printf("[integration] lockstep timeout: nrmc-launch exit %d %.1f s after the servo stopped\n",
              launch->exit_code(), SecondsSince(stopped));
  EXPECT_EQ(launch->exit_code(), 1) << Tail(lines, 80);
  const long at = FindLine(lines, "camera-sim waited ");
  ASSERT_GE(at, 0) << Tail(lines, 80);
  const std::string& line = lines[static_cast<size_t>(at)];
  for (const char* part : {"lockstep_timeout_s", "for the twist of frame", "from servo-controller", "sent ",
                           "components: ", "feature-tracker "})
    EXPECT_NE(line.find(part), std::string::npos) << line;
  EXPECT_GE(FindLine(lines, "sending it again"), 0) << Tail(lines, 80);
  for (const Started& s : StartedPids(lines)) {
    if (s.pid == servo) continue;
    EXPECT_TRUE(ProcessGone(s.pid)) << s.name << " left behind";
  }
}

}  // namespace
}  // namespace nrmc::itest
