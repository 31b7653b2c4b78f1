// A received sample is hostile until proven otherwise: predictor and
// servo-controller drop malformed features samples with a counted warning
// (status topic: dropped, last_warning; stderr: one line per drop) and keep
// running. The test is the publisher: its own participant writes
// nrmc/vision/features with the nodes' QoS and the tracker's writer identity.
//
// DDS domains (one per test; every integration test has its own, 100..229):
//   150 MalformedSamplesAreDroppedAndCounted
//   151 WrongPointCountInTheFirstBatchIsDropped
#include <signal.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "process_util.h"
#include "runtime/messages.h"
#include "runtime/participant.h"
#include "runtime/qos.h"
#include "runtime/status_reporter.h"
#include "runtime/types.h"

namespace nrmc::itest {
namespace {

constexpr unsigned kDomainMalformed = 150;
constexpr unsigned kDomainFirstBatch = 151;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

namespace topics = runtime::topics;

// A features sample and the buffers its sequences borrow.
struct FeaturesSample {
  FeaturesSample(uint64_t frame, int points, int depths) {
    for (int i = 0; i < points; ++i) {
      nrmc_vision_Feature f{};
      f.id = i;
      f.u = 300 + 10 * i;
      f.v = 220 + 5 * i;
      f.measured = true;
      f.valid = true;
      features.push_back(f);
    }
    for (int i = 0; i < depths; ++i) depth.push_back(1.0 + 0.01 * i);
    msg.camera_id = 0;
    msg.stamps.capture_ns = dds_time();
    msg.state.frame = frame;
    msg.state.t = frame * 0.01;
    msg.state.phase = nrmc_common_PHASE_LEARNING;
    msg.state.pose_jump = false;
    for (int r = 0; r < 3; ++r) msg.state.pose.rotation[4 * r] = 1.0;  // identity (row-major 0, 4, 8)
    msg.state.intrinsics = {800, 800, 320, 240, 640, 480};
  }
  const nrmc_vision_Features& Msg() {
    runtime::Borrow(&msg.points, features);
    runtime::Borrow(&msg.state.depth, depth);
    return msg;
  }
  std::vector<nrmc_vision_Feature> features;
  std::vector<double> depth;
  nrmc_vision_Features msg{};
};

struct Seen {
  int64_t pid = 0;
  nrmc_system_ComponentState state = nrmc_system_STATE_STARTING;
  uint64_t dropped = 0;
  std::string last_warning;
};

// predictor and servo-controller (default configurations: lockstep,
// PREDICTIVE) on their own domain, and the test's participant with a features
// writer, a status reader and a twist reader, all matched.
class MalformedSampleTest : public testing::Test {
 protected:
  void StartNodes(unsigned domain_id) {
    const std::string domain = std::to_string(domain_id);
    std::string error;
    predictor = Process::Start({ComponentBinary("predictor"), "--domain", domain}, &error);
    ASSERT_NE(predictor, nullptr) << error;
    servo = Process::Start({ComponentBinary("servo-controller"), "--domain", domain}, &error);
    ASSERT_NE(servo, nullptr) << error;

    auto p = runtime::Participant::Create(domain_id, "malformed-sample-test");
    ASSERT_TRUE(p.ok()) << p.status().ToString();
    participant.emplace(std::move(p).value());
    // With the tracker's writer identity: the content checks are what is tested
    // (docs/design.md, "Writer identity").
    auto w = runtime::Writer<nrmc_vision_Features>::Create(
        *participant, {topics::kFeatures, runtime::QosProfile::kStream, runtime::QosParams{256}}, "feature-tracker");
    ASSERT_TRUE(w.ok()) << w.status().ToString();
    writer = std::move(w).value();
    auto s = runtime::Reader<nrmc_system_ComponentStatus>::Create(*participant, runtime::StatusPort());
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    status = std::move(s).value();
    auto t = runtime::Reader<nrmc_control_Twist>::Create(
        *participant, {topics::kTwist, runtime::QosProfile::kCommand, runtime::QosParams{}});
    ASSERT_TRUE(t.ok()) << t.status().ToString();
    twists = std::move(t).value();

    // Both nodes' features readers matched (and the servo's twist writer).
    const auto start = Clock::now();
    while ((writer.Matched() < 2 || twists.Matched() < 1) && SecondsSince(start) < 20) Pump(0.02);
    ASSERT_EQ(twists.Matched(), 1) << servo->output();
    ASSERT_EQ(writer.Matched(), 2) << "predictor:\n" << predictor->output() << "servo:\n" << servo->output();
    std::printf("[integration] features writer matched 2 readers after %.2f s\n", SecondsSince(start));
  }

  // Reads the nodes' output and the status topic, then sleeps.
  void Pump(double seconds) {
    predictor->Pump(0);
    servo->Pump(0);
    usleep(static_cast<useconds_t>(seconds * 1e6));
    (void)status.Take([&](const nrmc_system_ComponentStatus& s, const dds_sample_info_t&) {
      if (s.component == nullptr) return;
      Seen& x = seen[s.component];
      x.pid = s.pid;
      x.state = s.state;
      x.dropped = s.dropped;
      x.last_warning = s.last_warning ? s.last_warning : "";
    });
  }

  // Waits until both nodes report `dropped` >= n (at most timeout_s), then 0.5 s more.
  void WaitForDrops(uint64_t n, double timeout_s) {
    const auto start = Clock::now();
    while ((seen["predictor"].dropped < n || seen["servo-controller"].dropped < n) && SecondsSince(start) < timeout_s)
      Pump(0.05);
    Pump(0.5);  // anything more would be an over-count
  }

  std::unique_ptr<Process> predictor, servo;
  std::optional<runtime::Participant> participant;
  runtime::Writer<nrmc_vision_Features> writer;
  runtime::Reader<nrmc_system_ComponentStatus> status;
  runtime::Reader<nrmc_control_Twist> twists;
  std::map<std::string, Seen> seen;
};

TEST_F(MalformedSampleTest, MalformedSamplesAreDroppedAndCounted) {
  StartNodes(kDomainMalformed);
  if (HasFatalFailure()) return;
  auto start = Clock::now();
  auto pump = [&](double seconds) { Pump(seconds); };

  // (a) one valid LEARNING frame; the servo answers it with a twist, so it was accepted.
  FeaturesSample valid(0, 4, 4);
  ASSERT_TRUE(writer.Write(valid.Msg()).ok());
  bool answered = false;
  start = Clock::now();
  while (!answered && SecondsSince(start) < 10) {
    (void)twists.Take([&](const nrmc_control_Twist& t, const dds_sample_info_t&) { answered |= t.frame == 0; });
    pump(0.02);
  }
  EXPECT_TRUE(answered) << "no twist for the valid frame\n" << servo->output();
  pump(0.3);  // let the predictor take it too (it answers learning frames with nothing)

  // (b) 3 points (the first sample fixed 4), with a consistent depth of 3;
  // (c) a NaN pixel; (d) 4 points but 3 depths; (e) a NaN in the rotation.
  FeaturesSample three(1, 3, 3);
  FeaturesSample nan_u(2, 4, 4);
  nan_u.features[1].u = kNaN;
  FeaturesSample short_depth(3, 4, 3);
  FeaturesSample nan_rotation(4, 4, 4);
  nan_rotation.msg.state.pose.rotation[3] = kNaN;
  for (FeaturesSample* s : {&three, &nan_u, &short_depth, &nan_rotation}) ASSERT_TRUE(writer.Write(s->Msg()).ok());

  WaitForDrops(4, 10);
  for (const std::string name : {"predictor", "servo-controller"}) {
    SCOPED_TRACE(name);
    const Seen& s = seen[name];
    std::printf("[integration] %s: dropped %llu, last warning \"%s\"\n", name.c_str(),
                static_cast<unsigned long long>(s.dropped), s.last_warning.c_str());
    EXPECT_EQ(s.dropped, 4u);
    EXPECT_NE(s.last_warning.find("frame 4"), std::string::npos) << s.last_warning;
    EXPECT_NE(s.last_warning.find("pose"), std::string::npos) << s.last_warning;
    EXPECT_NE(s.last_warning.find("non-finite"), std::string::npos) << s.last_warning;
  }
  EXPECT_EQ(seen["predictor"].pid, predictor->pid());
  EXPECT_EQ(seen["servo-controller"].pid, servo->pid());

  // Still running after all that.
  EXPECT_TRUE(predictor->Running()) << predictor->output();
  EXPECT_TRUE(servo->Running()) << servo->output();

  // No twist for a malformed frame.
  bool answered_bad = false;
  (void)twists.Take([&](const nrmc_control_Twist& t, const dds_sample_info_t&) { answered_bad |= t.frame > 0; });
  EXPECT_FALSE(answered_bad);

  // SIGTERM: a clean exit (status 0), and every drop was logged with its reason.
  ASSERT_EQ(predictor->Signal(SIGTERM), 0);
  ASSERT_EQ(servo->Signal(SIGTERM), 0);
  ASSERT_TRUE(predictor->Wait(15)) << predictor->output();
  ASSERT_TRUE(servo->Wait(15)) << servo->output();
  EXPECT_EQ(predictor->exit_code(), 0) << predictor->output();
  EXPECT_EQ(servo->exit_code(), 0) << servo->output();
  // "warning: dropped sample #N: ..." names the frame and the reason.
  const std::vector<std::vector<std::string>> reasons = {
      {"frame 1", "3 points, expected 4"},
      {"frame 2", "point 1", "not finite"},
      {"frame 3", "depth", "length 3, expected 4"},
      {"frame 4", "pose", "non-finite"},
  };
  for (Process* p : {predictor.get(), servo.get()}) {
    const std::string out = p->output();
    for (size_t i = 0; i < reasons.size(); ++i) {
      const long at = FindLine(p->lines(), "dropped sample #" + std::to_string(i + 1) + ":");
      ASSERT_GE(at, 0) << "no warning for drop #" << i + 1 << "\n" << out;
      const std::string& line = p->lines()[static_cast<size_t>(at)];
      for (const std::string& part : reasons[i]) EXPECT_NE(line.find(part), std::string::npos) << line;
    }
    EXPECT_EQ(out.find("dropped sample #5"), std::string::npos) << out;
  }
}

// The point count is fixed by the first valid sample, and the rest of the same
// take batch is already held to it (it once was checked against the count as
// it was before the batch, and a wrong-length sample arriving together with
// the first valid one was accepted).
TEST_F(MalformedSampleTest, WrongPointCountInTheFirstBatchIsDropped) {
  StartNodes(kDomainFirstBatch);
  if (HasFatalFailure()) return;
  FeaturesSample valid(0, 4, 4), three(1, 3, 3);
  ASSERT_TRUE(writer.Write(valid.Msg()).ok());
  ASSERT_TRUE(writer.Write(three.Msg()).ok());  // back to back: usually one batch
  WaitForDrops(1, 5);
  EXPECT_EQ(seen["predictor"].dropped, 1u) << predictor->output();
  EXPECT_EQ(seen["servo-controller"].dropped, 1u) << servo->output();
  EXPECT_TRUE(predictor->Running());
  EXPECT_TRUE(servo->Running());
}

}  // namespace
}  // namespace nrmc::itest
