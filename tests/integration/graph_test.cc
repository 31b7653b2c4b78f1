// The five-process graph through nrmc-launch against the in-process driver
// on the same compose file: both run the same stage objects
// (docs/design.md, "Stages"), so every key of the in-process summary must be
// in the graph's summary with the same digits. One parametrised test; each
// case is a compose file chosen for a path the graph adds over DDS: the
// predictive default, a working pose (re-registration, eq. 2), the oracle's
// feed-forward on the ground-truth topic, an actuation delay, windowed
// detection, and the model update over the request/reply service. What the
// numbers of each scenario must be is asserted on the in-process runs
// (tests/scenarios), which this test ties to the graph.
//
// The default run once more with DDS Security on (docs/design.md,
// "Security"): authenticated, access-controlled and encrypted, the same
// digits.
//
// DDS domains (one per case; every integration test has its own, 100..229):
//   101 oscillatory  103 working-pose  104 oscillatory-oracle
//   107 oscillatory-delay  106 oscillatory-windowed  170 oscillatory-change
//   200 oscillatory with --security (the security tests' range)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <functional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "in_process.h"
#include "process_util.h"

namespace nrmc::itest {
namespace {

struct Case {
  const char* name;     // the test's name
  std::string compose;  // path
  unsigned domain;
  double timeout_s;
  // What only the graph shows (logs, files), checked after the comparison.
  std::function<void(const LaunchResult&, const TempDir&)> also = nullptr;
  std::vector<std::string> extra = {};  // more nrmc-launch arguments
};

// Security on: the credentials were generated for the run and checked, and
// each process's configuration names its own identity's files, no other's.
void Secured(const LaunchResult& r, const TempDir& tmp) {
  EXPECT_GE(FindLine(r.lines, "launcher: security: on, credentials " + tmp / "out/security"), 0) << Tail(r.lines);
  for (const std::string& c : ComponentNames()) {
    const std::string xml = ReadFile(tmp / ("out/cyclonedds-local-" + c + ".xml"));
    EXPECT_NE(xml.find("<Security>"), std::string::npos) << c << ": " << xml;
    EXPECT_NE(xml.find("/" + c + ".key.pem</PrivateKey>"), std::string::npos) << c << ": " << xml;
    for (const std::string& other : ComponentNames()) {
      if (other != c) {
        EXPECT_EQ(xml.find("/" + other + "."), std::string::npos) << c << " names " << other << ": " << xml;
      }
    }
  }
}

// The update over DDS: the predictor's log shows the request, the learner's
// the new version, the model store holds every published version, and the
// new model reached camera-sim before the late window (t = 36 s).
void UpdatedOverDds(const LaunchResult& r, const TempDir& tmp) {
  const double updates = JsonNumber(r.summary, "model_updates").value_or(-1);
  EXPECT_GE(updates, 1);
  EXPECT_LT(JsonNumber(r.summary, "model_received_t_s").value_or(1e9), 36.0);
  const std::string predictor_log = ReadFile(tmp / "out/predictor.log");
  const std::string learner_log = ReadFile(tmp / "out/manifold-learner.log");
  EXPECT_NE(predictor_log.find("update trigger: requesting an update"), std::string::npos) << predictor_log;
  EXPECT_NE(learner_log.find("model v2 published (update 1 from predictor-"), std::string::npos) << learner_log;
  for (int v = 1; v <= 1 + static_cast<int>(updates); ++v) {
    char name[64];
    std::snprintf(name, sizeof(name), "out/models/model-%010d.nrmcm", v);
    EXPECT_TRUE(fs::exists(tmp / name)) << name;
  }
}

// The two-rhythm model crossed DDS whole: the learner's log names the torus
// and the predictor tracked both phases (the summary's digits are compared above).
void TwoRhythmsOverDds(const LaunchResult& r, const TempDir& tmp) {
  (void)r;
  const std::string learner_log = ReadFile(tmp / "out/manifold-learner.log");
  EXPECT_NE(learner_log.find("two rhythms"), std::string::npos) << learner_log;
}

// camera_sim.frame_trace_path: one row per frame; in lockstep every cancelling
// frame's twist came back with every stage's stamp in order, and the residuals
// of the metric window (after settle_seconds) are the summary's RMS.
void FrameTraceIsTheRun(const LaunchResult& r, const TempDir& tmp) {
  std::ifstream in(tmp / "out/frames.csv");
  ASSERT_TRUE(in) << "no frames.csv";
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header,
            "frame,phase,due_ns,capture_ns,residual_px,passive_px,applied_frame,applied_age_ns,twist_rx_ns,"
            "tracker_in_ns,tracker_out_ns,predictor_in_ns,predictor_out_ns,servo_in_ns,servo_out_ns");
  int rows = 0, cancelling = 0;
  long long first_cancel = -1;
  double sum_r2 = 0;
  int metric = 0;
  const double rate = 100, settle_s = 2;
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string v; std::getline(ss, v, ',');) f.push_back(v);
    ASSERT_EQ(f.size(), 15u) << line;
    EXPECT_EQ(std::stoll(f[0]), rows) << line;  // every frame, in order
    ++rows;
    if (f[1] != "cancelling") continue;
    ++cancelling;
    const long long k = std::stoll(f[0]);
    if (first_cancel < 0) first_cancel = k;
    std::vector<long long> t;  // capture, twist, tracker in/out, predictor in/out, servo in/out
    for (int i : {3, 8, 9, 10, 11, 12, 13, 14}) t.push_back(std::stoll(f[static_cast<size_t>(i)]));
    EXPECT_GT(t[1], 0) << "no twist for frame " << k;
    EXPECT_TRUE(t[0] <= t[2] && t[2] <= t[3] && t[3] <= t[4] && t[4] <= t[5] && t[6] <= t[7] && t[7] <= t[1]) << line;
    if ((k - first_cancel) / rate >= settle_s) {
      sum_r2 += std::stod(f[4]) * std::stod(f[4]);
      ++metric;
    }
  }
  EXPECT_EQ(rows, static_cast<int>(JsonNumber(r.summary, "frames").value_or(-1)));
  EXPECT_EQ(cancelling, static_cast<int>(JsonNumber(r.summary, "cancel_frames").value_or(-1)));
  ASSERT_GT(metric, 0);
  EXPECT_NEAR(std::sqrt(sum_r2 / metric), JsonNumber(r.summary, "residual_rms_px").value_or(-1), 1e-5);
}

std::ostream& operator<<(std::ostream& os, const Case& c) { return os << c.name; }

class GraphEqualsInProcessTest : public testing::TestWithParam<Case> {};

TEST_P(GraphEqualsInProcessTest, EveryKeyOfTheSummaryIsIdentical) {
  const Case& c = GetParam();
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  const auto start = Clock::now();
  std::vector<std::string> args = {"--quiet"};
  args.insert(args.end(), c.extra.begin(), c.extra.end());
  const LaunchResult r = Launch(c.compose, c.domain, tmp / "out", c.timeout_s, args);
  std::printf("[integration] %s: nrmc-launch exit %d after %.1f s\n", c.name, r.run.exit_code, SecondsSince(start));
  ASSERT_FALSE(r.run.timed_out) << Tail(r.lines);
  ASSERT_EQ(r.run.exit_code, 0) << Tail(r.lines);
  ASSERT_FALSE(r.summary.empty()) << "no summary.json in " << tmp.path();
  const std::vector<Started> started = StartedPids(r.lines);
  EXPECT_EQ(started.size(), 5u) << Tail(r.lines);
  for (const Started& s : started) EXPECT_TRUE(ProcessGone(s.pid)) << s.name << " (pid " << s.pid << ") is left";

  const Result<SimulationResult> ref = InProcess(c.compose);
  ASSERT_TRUE(ref.ok()) << ref.status().ToString();
  const std::vector<std::string> graph = KeyLines(r.summary);
  int compared = 0;
  for (const std::string& line : KeyLines(SummaryJson(*ref).ToString())) {
    ++compared;
    EXPECT_NE(std::find(graph.begin(), graph.end(), line), graph.end())
        << "in-process " << line << " is not in the graph's summary:\n"
        << r.summary;
  }
  EXPECT_GE(compared, 20);
  std::printf("[integration] %s: %d keys identical; rho %.11g\n", c.name, compared, ref->ratio);
  // Lockstep: one twist per frame, nothing dropped anywhere.
  EXPECT_EQ(JsonNumber(r.summary, "twists_received"), JsonNumber(r.summary, "frames"));
  EXPECT_EQ(JsonNumber(r.summary, "dropped_samples"), 0.0);
  if (c.also) c.also(r, tmp);
}

INSTANTIATE_TEST_SUITE_P(
    ComposeFiles, GraphEqualsInProcessTest,
    testing::Values(Case{"oscillatory", ComposeFile("oscillatory.pbtxt"), 101, 120},
                    Case{"cardiac_two_rhythms", ComposeFile("cardiac.pbtxt"), 102, 150, TwoRhythmsOverDds},
                    Case{"cardiac_fourier_ekf", ComposeFile("cardiac-fourier-ekf.pbtxt"), 105, 150},
                    Case{"working_pose", ComposeFile("working-pose.pbtxt"), 103, 120},
                    Case{"oracle", ComposeFile("oscillatory-oracle.pbtxt"), 104, 120},
                    Case{"windowed", DataFile("oscillatory-windowed.pbtxt"), 106, 120, FrameTraceIsTheRun},
                    Case{"delay", ComposeFile("oscillatory-delay.pbtxt"), 107, 120},
                    // The textured surface and 50 natural features (docs/design.md, "Natural features").
                    Case{"textured", ComposeFile("textured.pbtxt"), 80, 240},
                    Case{"change_with_update", ComposeFile("oscillatory-change.pbtxt"), 170, 240, UpdatedOverDds},
                    Case{"oscillatory_secured", ComposeFile("oscillatory.pbtxt"), 200, 150, Secured, {"--security"}}),
    [](const testing::TestParamInfo<Case>& info) { return std::string(info.param.name); });

}  // namespace
}  // namespace nrmc::itest
