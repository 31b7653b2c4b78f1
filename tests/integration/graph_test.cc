// The five-process graph through nrmc-launch against the in-process reference
// (nrmc::RunSimulation on the same compose file, via ToSimulationConfig): a
// lockstep run must reproduce the in-process numbers.
//
// DDS domains (one per test; every integration test has its own, 100..229):
//   101 LockstepOscillatoryMatchesInProcess   compose/oscillatory.pbtxt
//   102 ThrobbingCompletes                    compose/throbbing.pbtxt
//   103 WorkingPoseCancels                    compose/working-pose.pbtxt
//   104 ControlModesOrderAsExpected           compose/oscillatory-{feedback,passive,oracle}.pbtxt
//   105 CardiacMatchesInProcess               compose/cardiac.pbtxt
//   106 WindowedDetectionMatchesFullFrame     tests/integration/data/oscillatory-windowed.pbtxt
//   107 ActuationDelayMatchesInProcess        compose/oscillatory-delay.pbtxt
#include <cmath>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "config/config.h"
#include "core/closed_loop.h"
#include "process_util.h"

namespace nrmc::itest {
namespace {

constexpr unsigned kDomainEquivalence = 101;
constexpr unsigned kDomainThrobbing = 102;
constexpr unsigned kDomainWorkingPose = 103;
constexpr unsigned kDomainModes = 104;
constexpr unsigned kDomainCardiac = 105;
constexpr unsigned kDomainWindowed = 106;
constexpr unsigned kDomainDelay = 107;

// The in-process result for a compose file.
Result<SimulationResult> InProcess(const std::string& compose_path) {
  NRMC_ASSIGN_OR_RETURN(const config::Compose compose, config::LoadCompose(compose_path));
  NRMC_ASSIGN_OR_RETURN(const SimulationConfig sim, config::ToSimulationConfig(compose));
  return RunSimulation(sim);
}

// Launches a compose file to completion; checks exit 0, a summary, and that
// no child of the run is left. Returns the summary JSON ("" on failure).
std::string LaunchOk(const std::string& compose, unsigned domain, const TempDir& tmp) {
  const auto start = Clock::now();
  const LaunchResult r = Launch(compose, domain, tmp / "out", 120, {"--quiet"});
  std::printf("[integration] %s: nrmc-launch exit %d after %.1f s\n", compose.c_str(), r.run.exit_code,
              SecondsSince(start));
  EXPECT_FALSE(r.run.timed_out) << Tail(r.lines);
  EXPECT_EQ(r.run.exit_code, 0) << Tail(r.lines);
  EXPECT_FALSE(r.summary.empty()) << "no summary.json in " << tmp.path();
  const std::vector<Started> started = StartedPids(r.lines);
  EXPECT_EQ(started.size(), 5u) << Tail(r.lines);
  for (const Started& s : started) EXPECT_TRUE(ProcessGone(s.pid)) << s.name << " (pid " << s.pid << ") is left";
  return r.summary;
}

double Num(const std::string& json, const std::string& key) {
  const std::optional<double> v = JsonNumber(json, key);
  EXPECT_TRUE(v.has_value()) << "no \"" << key << "\" in summary.json:\n" << json;
  return v.value_or(std::nan(""));
}

void ExpectWithin(double graph, double in_process, double rel, const std::string& what) {
  std::printf("[integration] %-20s graph %.6g  in-process %.6g\n", what.c_str(), graph, in_process);
  EXPECT_LE(std::abs(graph - in_process), rel * std::abs(in_process))
      << what << ": graph " << graph << " vs in-process " << in_process;
}

TEST(GraphTest, LockstepOscillatoryMatchesInProcess) {
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  const std::string compose = ComposeFile("oscillatory.pbtxt");
  const std::string summary = LaunchOk(compose, kDomainEquivalence, tmp);
  ASSERT_FALSE(summary.empty());
  const auto t0 = Clock::now();
  const Result<SimulationResult> ref = InProcess(compose);
  ASSERT_TRUE(ref.ok()) << ref.status().ToString();
  std::printf("[integration] in-process run: %.1f s\n", SecondsSince(t0));

  const double ratio = Num(summary, "ratio");
  ExpectWithin(ratio, ref->ratio, 0.1, "ratio");  // the criterion: |a - b| <= 0.1 b
  EXPECT_LT(ratio, 0.05);
  EXPECT_LT(ref->ratio, 0.05);
  std::printf("[integration] k                    graph %g  in-process %d\n", Num(summary, "k"), ref->k);
  EXPECT_EQ(Num(summary, "k"), ref->k);
  ExpectWithin(Num(summary, "period_estimated_s"), ref->period_estimated_s, 0.1, "period_estimated_s");
  ExpectWithin(Num(summary, "prediction_rms_px"), ref->prediction_rms_px, 0.1, "prediction_rms_px");
  ExpectWithin(Num(summary, "passive_rms_px"), ref->passive_rms_px, 0.1, "passive_rms_px");
  EXPECT_EQ(Num(summary, "frames"), 3000);
  EXPECT_EQ(Num(summary, "twists_received"), 3000);  // lockstep: one twist per frame
  EXPECT_EQ(Num(summary, "dropped_samples"), 0);
}

TEST(GraphTest, ThrobbingCompletes) {
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  const std::string compose = ComposeFile("throbbing.pbtxt");
  const std::string summary = LaunchOk(compose, kDomainThrobbing, tmp);
  ASSERT_FALSE(summary.empty());
  const Result<SimulationResult> ref = InProcess(compose);
  ASSERT_TRUE(ref.ok()) << ref.status().ToString();
  const double ratio = Num(summary, "ratio");
  // 10 dB of noise: near the noise floor (~0.30), far from passive (1).
  EXPECT_GT(ratio, 0.25);
  EXPECT_LT(ratio, 0.45);
  ExpectWithin(ratio, ref->ratio, 0.1, "ratio (throbbing)");
  EXPECT_EQ(Num(summary, "k"), ref->k);
}

TEST(GraphTest, WorkingPoseCancels) {
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  const std::string compose = ComposeFile("working-pose.pbtxt");
  const std::string summary = LaunchOk(compose, kDomainWorkingPose, tmp);
  ASSERT_FALSE(summary.empty());
  const Result<SimulationResult> ref = InProcess(compose);
  ASSERT_TRUE(ref.ok()) << ref.status().ToString();
  const double ratio = Num(summary, "ratio");
  EXPECT_LT(ratio, 0.05);
  ExpectWithin(ratio, ref->ratio, 0.1, "ratio (working pose)");
  // The working pose is not the reference pose: the passive residual differs
  // from the reference-pose run's (99.49 px), so the pose really was applied.
  const double passive = Num(summary, "passive_rms_px");
  ExpectWithin(passive, ref->passive_rms_px, 0.1, "passive_rms_px");
  EXPECT_GT(std::abs(passive - 99.486), 0.5) << "working pose not applied?";
}

// Quasi-periodic motion (heart rate variability, respiration): cancels
// partly (rho ~0.19), and the graph still reproduces the in-process run.
TEST(GraphTest, CardiacMatchesInProcess) {
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  const std::string compose = ComposeFile("cardiac.pbtxt");
  const std::string summary = LaunchOk(compose, kDomainCardiac, tmp);
  ASSERT_FALSE(summary.empty());
  const Result<SimulationResult> ref = InProcess(compose);
  ASSERT_TRUE(ref.ok()) << ref.status().ToString();
  const double ratio = Num(summary, "ratio");
  ExpectWithin(ratio, ref->ratio, 0.1, "ratio (cardiac)");
  EXPECT_LT(ratio, 0.5);
  EXPECT_EQ(Num(summary, "k"), ref->k);
  ExpectWithin(Num(summary, "period_estimated_s"), ref->period_estimated_s, 0.1, "period_estimated_s");
}

// Detection in windows around the features (the 1 kHz lever) measures the
// same centroids as the whole image (to rounding): the run's rho equals the
// in-process full-frame rho to 1e-4 relative (measured 5e-7).
TEST(GraphTest, WindowedDetectionMatchesFullFrame) {
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  const std::string compose = DataFile("oscillatory-windowed.pbtxt");
  const std::string summary = LaunchOk(compose, kDomainWindowed, tmp);
  ASSERT_FALSE(summary.empty());
  const Result<SimulationResult> ref = InProcess(ComposeFile("oscillatory.pbtxt"));
  ASSERT_TRUE(ref.ok()) << ref.status().ToString();
  ExpectWithin(Num(summary, "ratio"), ref->ratio, 1e-4, "ratio (windowed)");
  ExpectWithin(Num(summary, "prediction_rms_px"), ref->prediction_rms_px, 1e-4, "prediction (windowed)");
}

// A 50 ms actuation delay: camera-sim delays the twists, the servo corrects
// for those in flight, the predictor's horizon covers the delay; the graph
// computes what the library computes (measured: identical, rho 0.0316).
TEST(GraphTest, ActuationDelayMatchesInProcess) {
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  const std::string compose = ComposeFile("oscillatory-delay.pbtxt");
  const std::string summary = LaunchOk(compose, kDomainDelay, tmp);
  ASSERT_FALSE(summary.empty());
  const Result<SimulationResult> ref = InProcess(compose);
  ASSERT_TRUE(ref.ok()) << ref.status().ToString();
  ASSERT_EQ(ref->mode, "predictive");
  const double ratio = Num(summary, "ratio");
  ExpectWithin(ratio, ref->ratio, 0.1, "ratio (50 ms delay)");
  EXPECT_GT(ratio, 0.02) << "a delay costs something";
  EXPECT_LT(ratio, 0.05) << "the delay is compensated";
}

// The mode files: passive is 1 by construction, feedback lags (~0.30),
// predictive is > 5x better than feedback, oracle better still.
TEST(GraphTest, ControlModesOrderAsExpected) {
  double ratio[3] = {0, 0, 0};
  const char* const files[3] = {"oscillatory-feedback.pbtxt", "oscillatory-passive.pbtxt", "oscillatory-oracle.pbtxt"};
  for (int i = 0; i < 3; ++i) {
    TempDir tmp;
    ASSERT_TRUE(tmp.ok());
    const std::string summary = LaunchOk(ComposeFile(files[i]), kDomainModes, tmp);
    ASSERT_FALSE(summary.empty()) << files[i];
    ratio[i] = Num(summary, "ratio");
  }
  const double feedback = ratio[0], passive = ratio[1], oracle = ratio[2];
  const Result<SimulationResult> ref_feedback = InProcess(ComposeFile("oscillatory-feedback.pbtxt"));
  ASSERT_TRUE(ref_feedback.ok()) << ref_feedback.status().ToString();
  const Result<SimulationResult> ref_predictive = InProcess(ComposeFile("oscillatory.pbtxt"));
  ASSERT_TRUE(ref_predictive.ok()) << ref_predictive.status().ToString();
  std::printf("[integration] ratios: passive %.5f feedback %.5f predictive (in-process) %.5f oracle %.5f\n", passive,
              feedback, ref_predictive->ratio, oracle);
  EXPECT_NEAR(passive, 1.0, 1e-9);
  ExpectWithin(feedback, ref_feedback->ratio, 0.1, "ratio (feedback)");
  EXPECT_GT(feedback, 0.2);
  EXPECT_LT(5 * ref_predictive->ratio, feedback) << "predictive is not > 5x better than feedback";
  EXPECT_LT(oracle, ref_predictive->ratio);
}

}  // namespace
}  // namespace nrmc::itest
