// The in-process closed loop: the cancellation ratio each control mode reaches.
#include "core/closed_loop.h"

#include <cstdio>
#include <map>

#include <gtest/gtest.h>

namespace nrmc {
namespace {

SimulationConfig Oscillatory(ControlMode mode) {
  SimulationConfig c;  // 100 Hz, lockstep, perfect calibration, 4 points
  c.learn_seconds = 10;
  c.cancel_seconds = 12;
  c.control.mode = mode;
  return c;
}

double Rho(const SimulationConfig& c) {
  auto r = RunSimulation(c);
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  return r.ok() ? r->ratio : 1e9;
}

TEST(ClosedLoopTest, PredictiveCancelsOscillatoryMotion) {
  std::map<ControlMode, SimulationResult> runs;
  for (ControlMode mode : {ControlMode::kPassive, ControlMode::kFeedback, ControlMode::kPredictive, ControlMode::kOracle}) {
    auto r = RunSimulation(Oscillatory(mode));
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    std::printf("%-10s rho = %.4f (%6.1f dB)  residual %.3f px, passive %.3f px, k = %d, period %.4f s\n",
                ControlModeName(mode), r->ratio, r->ratio_db, r->residual_rms_px, r->passive_rms_px, r->k,
                r->period_estimated_s);
    runs.emplace(mode, std::move(r).value());
  }
  const double passive = runs.at(ControlMode::kPassive).ratio, feedback = runs.at(ControlMode::kFeedback).ratio;
  const double predictive = runs.at(ControlMode::kPredictive).ratio, oracle = runs.at(ControlMode::kOracle).ratio;
  EXPECT_DOUBLE_EQ(passive, 1.0);
  EXPECT_LE(predictive, 0.05);            // -26 dB
  EXPECT_GE(feedback / predictive, 5.0);  // same gain
  EXPECT_LT(oracle, predictive);          // the bound is a bound
  EXPECT_GT(runs.at(ControlMode::kPassive).passive_rms_px, 50.0);  // there was motion to cancel
  EXPECT_LE(runs.at(ControlMode::kPredictive).k, 3);
  EXPECT_NEAR(runs.at(ControlMode::kPredictive).period_estimated_s, 2.0, 0.01);
}

TEST(ClosedLoopTest, DeterministicForASeed) {
  SimulationConfig c = Oscillatory(ControlMode::kPredictive);
  c.cancel_seconds = 4;
  c.render.noise_sigma = 3;
  auto a = RunSimulation(c), b = RunSimulation(c);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->residual_rms_px, b->residual_rms_px);  // bit-identical
  EXPECT_EQ(a->prediction_rms_px, b->prediction_rms_px);
  c.seed = 2;
  auto other = RunSimulation(c);
  ASSERT_TRUE(other.ok());
  EXPECT_NE(other->residual_rms_px, a->residual_rms_px);
}

// The working pose differs from the reference pose, so eq. 2 carries every frame.
TEST(ClosedLoopTest, CancelsFromAWorkingPoseAwayFromTheReference) {
  SimulationConfig c = Oscillatory(ControlMode::kPredictive);
  c.working_pose = MakePose({0.05, -0.1, 0.02}, {0.05, 0.03, 0.1});
  const double predictive = Rho(c);
  c.control.mode = ControlMode::kFeedback;
  const double feedback = Rho(c);
  std::printf("working pose: predictive rho = %.4f, feedback rho = %.4f\n", predictive, feedback);
  EXPECT_LE(predictive, 0.05);
  EXPECT_GE(feedback / predictive, 5.0);
}

// Throbbing at 10 dB SNR: the noise is unpredictable, so the floor is the
// noise's share of the passive residual, sqrt(1 / (1 + 10)) ~ 0.30.
TEST(ClosedLoopTest, ThrobbingApproachesTheNoiseFloor) {
  SimulationConfig c = Oscillatory(ControlMode::kPredictive);
  c.motion.kind = "throbbing";
  const double predictive = Rho(c);
  c.control.mode = ControlMode::kFeedback;
  const double feedback = Rho(c);
  std::printf("throbbing 10 dB: predictive rho = %.4f, feedback rho = %.4f, floor ~0.30\n", predictive, feedback);
  EXPECT_LT(predictive, feedback);
  EXPECT_LT(predictive, 0.40);
  EXPECT_GT(predictive, 0.25);  // nothing cancels white noise it cannot see coming
}

TEST(ClosedLoopTest, BadConfigurationIsRejectedWithTheField) {
  SimulationConfig c = Oscillatory(ControlMode::kPredictive);
  c.frame_rate_hz = -5;
  auto rate = RunSimulation(c);
  ASSERT_FALSE(rate.ok());
  EXPECT_NE(rate.status().message().find("frame_rate_hz"), std::string::npos);
  c = Oscillatory(ControlMode::kPredictive);
  c.settle_seconds = 50;
  EXPECT_FALSE(RunSimulation(c).ok());
  c = Oscillatory(ControlMode::kPredictive);
  c.motion.kind = "spinning";
  auto kind = RunSimulation(c);
  ASSERT_FALSE(kind.ok());
  EXPECT_NE(kind.status().message().find("spinning"), std::string::npos);
  c = Oscillatory(ControlMode::kPredictive);
  c.learn_seconds = 0.5;  // shorter than a period: no manifold can be learned
  auto short_learning = RunSimulation(c);
  ASSERT_FALSE(short_learning.ok());
  EXPECT_NE(short_learning.status().message().find("too few"), std::string::npos) << short_learning.status().message();
}

TEST(ClosedLoopTest, SummaryJsonHasTheRequiredKeys) {
  SimulationConfig c = Oscillatory(ControlMode::kPredictive);
  c.cancel_seconds = 3;
  c.settle_seconds = 1;
  auto r = RunSimulation(c);
  ASSERT_TRUE(r.ok());
  const std::string json = SummaryJson(*r).ToString();
  for (const char* key : {"\"motion\"", "\"mode\"", "\"frames\"", "\"k\"", "\"energy_kept\"", "\"period_estimated_s\"",
                          "\"residual_rms_px\"", "\"passive_rms_px\"", "\"ratio\"", "\"ratio_db\""})
    EXPECT_NE(json.find(key), std::string::npos) << key;
}

}  // namespace
}  // namespace nrmc
