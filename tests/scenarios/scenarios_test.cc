// What each compose file's run must reach, asserted on the in-process driver
// (the same stages the graph runs; tests/integration/graph_test.cc ties the
// two digit for digit on the cases whose paths differ over DDS). Lockstep and
// deterministic: every number here is the graph's number too.
#include <cmath>
#include <cstdio>
#include <map>
#include <string>

#include <gtest/gtest.h>

#include "config/config.h"
#include "core/closed_loop.h"

namespace nrmc {
namespace {

std::string ComposePath(const std::string& name) { return std::string(NRMC_SOURCE_DIR) + "/compose/" + name; }
std::string DataPath(const std::string& name) {
  return std::string(NRMC_SOURCE_DIR) + "/tests/integration/data/" + name;
}

// The in-process run of a compose file (memoised: several tests read one run).
const SimulationResult& RunCompose(const std::string& path) {
  static std::map<std::string, SimulationResult> runs;
  auto it = runs.find(path);
  if (it != runs.end()) return it->second;
  auto compose = config::LoadCompose(path);
  EXPECT_TRUE(compose.ok()) << compose.status().ToString();
  auto sim = compose.ok() ? config::ToSimulationConfig(*compose) : Result<SimulationConfig>(compose.status());
  EXPECT_TRUE(sim.ok()) << sim.status().ToString();
  auto r = sim.ok() ? RunSimulation(*sim) : Result<SimulationResult>(sim.status());
  EXPECT_TRUE(r.ok()) << path << ": " << r.status().ToString();
  SimulationResult result = r.ok() ? std::move(r).value() : SimulationResult{};
  std::printf("[scenario] %s: rho %.6g (%.1f dB), k %d, period %.4f s, prediction %.4f px, %d model updates\n",
              path.c_str(), result.ratio, result.ratio_db, result.k, result.period_estimated_s,
              result.prediction_rms_px, result.model_updates);
  return runs.emplace(path, std::move(result)).first->second;
}

TEST(ScenarioTest, OscillatoryCancels) {
  const SimulationResult& r = RunCompose(ComposePath("oscillatory.pbtxt"));
  EXPECT_LT(r.ratio, 0.05);
  EXPECT_EQ(r.frames, 3000);
  EXPECT_EQ(r.model_updates, 0) << "a steady motion asks for no update";
}

// The must-hold of the textured surface (docs/design.md, "Natural features"):
// the same sway seen on a textured surface through 50 natural features (LK)
// cancels within 2x of the blobs' rho, every feature stays within 4 px of the
// true projection of its own surface point in every frame (features are >= 10
// px apart: a swapped id would be further; translation-only LK under the
// sway's rotation accounts for up to ~2.7 px), and none is ever lost.
TEST(ScenarioTest, TexturedSurfaceWithinTwiceTheBlobsAndNoIdSwapped) {
  const SimulationResult& blobs = RunCompose(ComposePath("oscillatory.pbtxt"));
  const SimulationResult& r = RunCompose(ComposePath("textured.pbtxt"));
  EXPECT_EQ(r.points, 50);
  EXPECT_EQ(r.frames, 3000);
  EXPECT_LT(r.ratio, 2 * blobs.ratio);
  EXPECT_LT(r.max_track_error_px, 4.0);
  EXPECT_GT(r.max_track_error_px, 0.0) << "the truth must be the simulator's, not the tracker's";
  EXPECT_EQ(r.lost_feature_frames, 0);
  std::printf("[scenario] textured: rho %.6g against the blobs' %.6g (x%.3f); features within %.3f px of the truth\n",
              r.ratio, blobs.ratio, r.ratio / blobs.ratio, r.max_track_error_px);
}

// The camera jumps to the working pose at the first cancelling frame: the
// natural features' ids carry over the jump (the camera's own motion predicts
// where each went), so they still sit on their own surface points and the run
// cancels (measured: rho 0.0081, features within 2.65 px).
TEST(ScenarioTest, TexturedSurfaceKeepsItsIdsOverTheJumpToTheWorkingPose) {
  const SimulationResult& r = RunCompose(DataPath("textured-working-pose.pbtxt"));
  EXPECT_LT(r.ratio, 0.05);
  EXPECT_GT(std::abs(r.passive_rms_px - 99.351), 0.5) << "working pose not applied?";
  EXPECT_LT(r.max_track_error_px, 4.0);
  EXPECT_EQ(r.lost_feature_frames, 0);
}

// An occluder (a disc wider than the LK window) over point 2 for 8 frames
// while cancelling: the feature coasts on its neighbours' prediction, is
// re-identified against its reference patch with its own id when the disc
// goes (else it would be lost for good after max_lost_frames = 10, which ends
// the run), and never strays far from its own point, coasting included
// (docs/design.md, "Motion models", "Natural features"). Measured: 16
// coasting feature-frames (the disc covers a neighbour too), features
// within 0.65 px of the truth, rho 0.0088.
TEST(ScenarioTest, TexturedSurfaceOccludedFeatureKeepsItsId) {
  const SimulationResult& r = RunCompose(DataPath("textured-occlusion.pbtxt"));
  EXPECT_EQ(r.frames, 1000) << "the run ended early: a feature lost for good?";
  EXPECT_GE(r.lost_feature_frames, 8) << "the occluded feature must coast";
  EXPECT_LE(r.lost_feature_frames, 40) << "only what the disc covers coasts, for the disc's 8 frames";
  EXPECT_LT(r.max_track_error_px, 2.0) << "no id swapped";
  EXPECT_LT(r.ratio, 0.05);
  std::printf("[scenario] textured occlusion: %d coasting feature-frames, features within %.3f px\n",
              r.lost_feature_frames, r.max_track_error_px);
}

// 10 dB of noise: near the noise floor (~0.30), far from passive (1).
TEST(ScenarioTest, ThrobbingApproachesTheNoiseFloor) {
  const SimulationResult& r = RunCompose(ComposePath("throbbing.pbtxt"));
  EXPECT_GT(r.ratio, 0.25);
  EXPECT_LT(r.ratio, 0.45);
}

TEST(ScenarioTest, WorkingPoseCancels) {
  const SimulationResult& r = RunCompose(ComposePath("working-pose.pbtxt"));
  EXPECT_LT(r.ratio, 0.05);
  // The working pose is not the reference pose: the passive residual differs
  // from the reference-pose run's (99.49 px), so the pose really was applied.
  EXPECT_GT(std::abs(r.passive_rms_px - 99.486), 0.5) << "working pose not applied?";
}

// Quasi-periodic motion (heart rate variability, respiration): cancels partly.
TEST(ScenarioTest, CardiacCancelsPartly) {
  const SimulationResult& r = RunCompose(ComposePath("cardiac.pbtxt"));
  EXPECT_LT(r.ratio, 0.5);
}

// Detection in windows around the features measures the same centroids as
// the whole image (to rounding): rho and the prediction error equal the
// full-frame run's to 1e-4 relative.
TEST(ScenarioTest, WindowedDetectionMatchesFullFrame) {
  const SimulationResult& windowed = RunCompose(DataPath("oscillatory-windowed.pbtxt"));
  const SimulationResult& full = RunCompose(ComposePath("oscillatory.pbtxt"));
  EXPECT_NEAR(windowed.ratio, full.ratio, 1e-4 * full.ratio);
  EXPECT_NEAR(windowed.prediction_rms_px, full.prediction_rms_px, 1e-4 * full.prediction_rms_px);
}

// A 50 ms actuation delay costs something and is compensated.
TEST(ScenarioTest, ActuationDelayIsCompensated) {
  const SimulationResult& r = RunCompose(ComposePath("oscillatory-delay.pbtxt"));
  EXPECT_EQ(r.mode, "predictive");
  EXPECT_GT(r.ratio, 0.02) << "a delay costs something";
  EXPECT_LT(r.ratio, 0.05) << "the delay is compensated";
}

// Passive is 1 by construction, feedback lags (~0.30), predictive is > 5x
// better than feedback, the oracle better still.
TEST(ScenarioTest, ControlModesOrderAsExpected) {
  const double passive = RunCompose(ComposePath("oscillatory-passive.pbtxt")).ratio;
  const double feedback = RunCompose(ComposePath("oscillatory-feedback.pbtxt")).ratio;
  const double predictive = RunCompose(ComposePath("oscillatory.pbtxt")).ratio;
  const double oracle = RunCompose(ComposePath("oscillatory-oracle.pbtxt")).ratio;
  EXPECT_NEAR(passive, 1.0, 1e-9);
  EXPECT_GT(feedback, 0.2);
  EXPECT_LT(5 * predictive, feedback) << "predictive is not > 5x better than feedback";
  EXPECT_LT(oracle, predictive);
}

// The motion changes mid-run. With the update, the predictor's trigger asks
// the learner (a direct call in process, the service in the graph) and
// cancelling recovers: the late rho within 1.5x of the pre-change rho. Without
// it, cancelling stays degraded.
void ExpectRecovered(const SimulationResult& r) {
  EXPECT_LT(r.rho_before_change, 0.03);
  EXPECT_GE(r.model_updates, 1);
  EXPECT_LE(r.rho_late, 1.5 * r.rho_before_change);
}
void ExpectDegraded(const SimulationResult& r) {
  EXPECT_LT(r.rho_before_change, 0.03);
  EXPECT_EQ(r.model_updates, 0);
  EXPECT_GT(r.rho_late, 1.5 * r.rho_before_change);
}

TEST(ScenarioTest, ChangeRecoversWithTheUpdate) { ExpectRecovered(RunCompose(ComposePath("oscillatory-change.pbtxt"))); }
TEST(ScenarioTest, ChangeStaysDegradedWithoutTheUpdate) {
  ExpectDegraded(RunCompose(ComposePath("oscillatory-change-noupdate.pbtxt")));
}
TEST(ScenarioTest, NewModeRecoversWithTheUpdate) { ExpectRecovered(RunCompose(ComposePath("oscillatory-newmode.pbtxt"))); }
TEST(ScenarioTest, NewModeStaysDegradedWithoutTheUpdate) {
  ExpectDegraded(RunCompose(ComposePath("oscillatory-newmode-noupdate.pbtxt")));
}

}  // namespace
}  // namespace nrmc
