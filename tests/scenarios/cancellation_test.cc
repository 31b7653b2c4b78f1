// What cancellation must reach without ground truth, and what noise must not
// break (docs/design.md, "Depth along the manifold", "Feature tracking"),
// asserted on seeded lockstep in-process runs (the graph's numbers too:
// tests/integration/graph_test.cc).
//  - The default oscillatory run: rho <= 0.01 and <= 1.5x the oracle's, with
//    the depth along the manifold learned from the camera's own motion (the
//    partial 3-D model, the image and the robot's pose; no truth).
//  - Two parameter sets no compose file uses: rho <= 0.012.
//  - Throbbing at 0 dB SNR: no feature lost for good in 10 seeds (a run that
//    loses one ends with an error); predictive <= feedback on every seed.
//  - Throbbing at 10 dB: within 1.2x of the unpredictable-noise floor
//    1/sqrt(1 + SNR).
//  - Cardiac with variability (heart rate +-8 %, respiration modulating the
//    beat, a twist, an occluded point; docs/design.md, "Two rhythms"): the
//    two-rhythm manifold reaches rho <= 0.1 and beats the Fourier-EKF
//    baseline of the heart-motion literature in the same loop, on 5 seeds.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "config/config.h"
#include "core/closed_loop.h"
#include "experiment/parallel.h"

namespace nrmc {
namespace {

SimulationConfig FromCompose(const std::string& name) {
  auto compose = config::LoadCompose(std::string(NRMC_SOURCE_DIR) + "/compose/" + name);
  EXPECT_TRUE(compose.ok()) << compose.status().ToString();
  auto sim = compose.ok() ? config::ToSimulationConfig(*compose) : Result<SimulationConfig>(compose.status());
  EXPECT_TRUE(sim.ok()) << sim.status().ToString();
  return sim.ok() ? *sim : SimulationConfig{};
}

double Rho(const SimulationConfig& c, const std::string& what) {
  auto r = RunSimulation(c);
  EXPECT_TRUE(r.ok()) << what << ": " << r.status().ToString();
  if (!r.ok()) return 1e9;
  std::printf("[cancellation] %s: rho %.6g (%.1f dB), prediction %.4f px\n", what.c_str(), r->ratio, r->ratio_db,
              r->prediction_rms_px);
  return r->ratio;
}

TEST(CancellationTest, DefaultOscillatoryReachesFortyDecibelsNearTheOracle) {
  const SimulationConfig c = FromCompose("oscillatory.pbtxt");
  ASSERT_TRUE(c.manifold_depth.parallax) << "the default is the depth along the manifold";
  const double rho = Rho(c, "oscillatory (parallax)");
  const double oracle = Rho(FromCompose("oscillatory-oracle.pbtxt"), "oscillatory-oracle");
  SimulationConfig paper = c;
  paper.manifold_depth.parallax = false;
  const double rho_paper = Rho(paper, "oscillatory (paper)");
  EXPECT_LE(rho, 0.01);
  EXPECT_LE(rho, 1.5 * oracle);
  EXPECT_LT(rho, 0.7 * rho_paper) << "the depth along the manifold is the lever";
}

// Oscillatory runs with parameters no compose file uses, as nrmc-simulate sets them.
SimulationConfig Sway(double amplitude_deg, double frequency_hz, double image_noise) {
  SimulationConfig c = FromCompose("oscillatory.pbtxt");
  c.motion.amplitude_deg = amplitude_deg;
  c.motion.frequency_hz = frequency_hz;
  c.render.noise_sigma = image_noise;
  return c;
}

TEST(CancellationTest, UnseenParameterSetsCancelToo) {
  EXPECT_LE(Rho(Sway(12, 0.7, 0), "12 deg at 0.7 Hz"), 0.012);
  EXPECT_LE(Rho(Sway(28, 0.35, 4), "28 deg at 0.35 Hz, image noise 4"), 0.012);
}

SimulationConfig Throbbing(double snr_db, uint64_t seed, ControlMode mode) {
  SimulationConfig c = FromCompose("throbbing.pbtxt");
  c.motion.snr_db = snr_db;
  c.seed = c.motion.seed = seed;
  c.control.mode = mode;
  return c;
}

// Measured (seeds 1-10): every run completes (before the covariance gate: 8
// of 10 lost a feature with the fixed gate) and predictive is below feedback
// on every seed, by 1.7 % (seeds 6 and 8) to 4.1 % (seed 9); mean 0.644
// against 0.663. Before the period estimate's smoothed lobes, the decisive
// acquisition and the 2 % rate prior (docs/design.md, "Period estimation",
// "Phase tracking") it was above feedback on seeds 2 and 5 (0.5 %, 4.6 %).
// The 20 runs go in parallel (experiment/parallel.h): about a minute of CPU.
TEST(CancellationTest, ThrobbingAtZeroDecibelsLosesNoFeatureAndPredictionNeverHurts) {
  const int seeds = 10;
  const std::vector<double> rho =
      ParallelMap(2 * seeds, static_cast<int>(std::max(1u, std::thread::hardware_concurrency())), [](int i) {
        const uint64_t seed = static_cast<uint64_t>(i / 2 + 1);
        const ControlMode mode = i % 2 ? ControlMode::kPredictive : ControlMode::kFeedback;
        // A feature lost for good ends the run with an error (Rho fails the test).
        return Rho(Throbbing(0, seed, mode),
                   std::string(i % 2 ? "predictive" : "feedback") + " 0 dB seed " + std::to_string(seed));
      });
  double sum_feedback = 0, sum_predictive = 0;
  for (int s = 0; s < seeds; ++s) {
    const double feedback = rho[2 * s], predictive = rho[2 * s + 1];
    EXPECT_LE(predictive, feedback) << "seed " << s + 1;
    sum_feedback += feedback;
    sum_predictive += predictive;
  }
  std::printf("[cancellation] throbbing 0 dB mean rho over %d seeds: predictive %.4f, feedback %.4f\n", seeds,
              sum_predictive / seeds, sum_feedback / seeds);
}

TEST(CancellationTest, ThrobbingAtTenDecibelsNearTheNoiseFloor) {
  const double floor = 1 / std::sqrt(1 + std::pow(10, 10 / 10.0));  // docs/design.md, "Metric"
  const double rho = Rho(Throbbing(10, 1, ControlMode::kPredictive), "predictive 10 dB");
  EXPECT_LE(rho, 1.2 * floor);
  EXPECT_GE(rho, floor * 0.9) << "below the floor of unpredictable noise: the metric is wrong";
}

// Seeds 1..5 of compose/cardiac.pbtxt (the motion's seed too, so the
// harmonics' and respiration's phases differ) and the baseline on each.
TEST(CancellationTest, CardiacTwoRhythmsBeatTheFourierEkfBaseline) {
  const SimulationConfig base = FromCompose("cardiac.pbtxt");
  ASSERT_EQ(base.learn.rhythms, 2);
  ASSERT_FALSE(base.occlusions.empty()) << "the compose file occludes a point";
  const SimulationConfig fourier = FromCompose("cardiac-fourier-ekf.pbtxt");
  ASSERT_TRUE(fourier.fourier_ekf);
  double sum = 0, sum_fourier = 0;
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    SimulationConfig c = base, f = fourier;
    c.seed = f.seed = c.motion.seed = f.motion.seed = seed;
    const double rho = Rho(c, "cardiac seed " + std::to_string(seed) + " (two rhythms)");
    const double rho_fourier = Rho(f, "cardiac seed " + std::to_string(seed) + " (Fourier-EKF)");
    EXPECT_LE(rho, 0.1) << "seed " << seed;
    EXPECT_LT(rho, rho_fourier) << "seed " << seed;
    sum += rho;
    sum_fourier += rho_fourier;
  }
  std::printf("[cancellation] cardiac mean rho over 5 seeds: two rhythms %.4f, Fourier-EKF %.4f\n", sum / 5,
              sum_fourier / 5);
}

}  // namespace
}  // namespace nrmc
