// The reduced experiment sweep CI runs: each suite's quick variant, with the
// paper's qualitative findings (and ours) asserted on the measured numbers,
// and every plot checked to be a valid PNG of the expected size.
#include "experiment/suites.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

namespace nrmc {
namespace {

SuiteResult RunQuick(const std::string& suite) {
  SuiteOptions o;
  o.quick = true;
  o.out_dir = ::testing::TempDir() + "/nrmc_experiment_" + suite;
  auto r = RunSuite(suite, o);
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  if (!r.ok()) return {};
  for (const auto& [key, value] : r->findings) std::printf("  %s = %.6g\n", key.c_str(), value);
  // Every file written exists; every PNG is a readable PNG of a plot's size.
  for (const std::string& file : r->files) {
    const std::string path = o.out_dir + "/" + file;
    EXPECT_TRUE(std::filesystem::exists(path)) << path;
    if (file.size() < 4 || file.substr(file.size() - 4) != ".png") continue;
    std::ifstream in(path, std::ios::binary);
    char magic[8] = {};
    in.read(magic, 8);
    EXPECT_EQ(std::string(magic, 8), std::string("\x89PNG\r\n\x1a\n", 8)) << path;
    const cv::Mat image = cv::imread(path);
    EXPECT_EQ(image.cols, 800) << path;
    EXPECT_TRUE(image.rows == 500 || image.rows == 560) << path << " has " << image.rows << " rows";
  }
  EXPECT_NE(r->markdown.find("|"), std::string::npos) << "the report has tables";
  return std::move(r).value();
}

TEST(ExperimentTest, ManifoldTopThreeHoldTheEnergy) {
  const SuiteResult r = RunQuick("manifold");
  EXPECT_GE(r.findings.at("energy_top3_oscillatory"), 0.99);  // the paper's finding
  EXPECT_LE(r.findings.at("k_oscillatory"), 3);
  EXPECT_NEAR(r.findings.at("period_oscillatory"), 2.0, 0.01);
  EXPECT_NEAR(r.findings.at("period_throbbing"), 2.0, 0.02);
  EXPECT_EQ(r.files.size(), 5u);  // 4 figures + CSV
}

TEST(ExperimentTest, PredictionErrorGrowsWithTheHorizon) {
  const SuiteResult r = RunQuick("prediction");
  EXPECT_LT(r.findings.at("pred_h1_oscillatory"), 0.05);
  EXPECT_GT(r.findings.at("pred_hmax_oscillatory"), r.findings.at("pred_h1_oscillatory"));
  // The baseline needs two rhythms: it cannot learn the sway.
  EXPECT_TRUE(std::isnan(r.findings.at("pred_h1_fourier_oscillatory")));
  // On the heartbeat with respiration the torus predicts better than the
  // additive dual Fourier series, one frame ahead and at 200 ms.
  EXPECT_LT(r.findings.at("pred_h1_cardiac"), r.findings.at("pred_h1_fourier_cardiac"));
  EXPECT_LT(r.findings.at("pred_h20_cardiac"), r.findings.at("pred_h20_fourier_cardiac"));
}

TEST(ExperimentTest, CancellationTableOrdersTheModes) {
  const SuiteResult r = RunQuick("cancellation");
  auto rho = [&](const std::string& motion, const std::string& mode) {
    return r.findings.at("rho_" + motion + "_" + mode);
  };
  // Oscillatory: the default (depth along the manifold) < the paper's method < feedback.
  EXPECT_LT(rho("oscillatory", "predictive"), rho("oscillatory", "paper"));
  EXPECT_LT(rho("oscillatory", "paper"), rho("oscillatory", "feedback"));
  // Cardiac: the torus below the Fourier-EKF baseline in the same loop.
  EXPECT_LT(rho("cardiac", "predictive"), rho("cardiac", "fourier_ekf"));
  for (const char* motion : {"oscillatory", "throbbing10", "cardiac", "nonrigid"})
    EXPECT_LT(rho(motion, "predictive"), rho(motion, "feedback")) << motion;
  EXPECT_EQ(r.findings.at("seeds_predictive_above_feedback_oscillatory"), 0);
  EXPECT_NE(r.markdown.find("by definition"), std::string::npos);
}

TEST(ExperimentTest, RobustnessToCalibrationNoise) {
  const SuiteResult r = RunQuick("robustness");
  // Depth: 10 % costs little next to 50 %.
  EXPECT_LT(r.findings.at("pred_Z10"), r.findings.at("pred_Z50") / 3);
  // Camera matrix: 10 % degrades prediction clearly more than 0 %.
  EXPECT_GT(r.findings.at("pred_K10"), 10 * r.findings.at("pred_K0"));
  EXPECT_GT(r.findings.at("pred_K10"), r.findings.at("pred_K0") + 1.0);
  // Closed loop still cancels: it feeds forward motion, not absolute position.
  EXPECT_LT(r.findings.at("rho_K10"), 0.1);
}

TEST(ExperimentTest, ThrobbingStaysNearTheNoiseFloor) {
  const SuiteResult r = RunQuick("throbbing");
  const double floor = r.findings.at("floor_10db"), predictive = r.findings.at("rho_predictive_10db");
  EXPECT_LT(predictive, r.findings.at("rho_feedback_10db"));
  EXPECT_LT(predictive, 1.15 * floor);  // within ~1.2 dB of what no predictor can beat
  EXPECT_GT(predictive, 0.9 * floor);   // and not below it: that would be a measurement error
}

TEST(ExperimentTest, AblationHorizonCoversDelay) {
  const SuiteResult r = RunQuick("ablation");
  EXPECT_LT(r.findings.at("rho_delay100_cover"), r.findings.at("rho_delay100_oneframe"));
}

TEST(ExperimentTest, UnknownSuiteIsAnError) {
  SuiteOptions o;
  o.out_dir = ::testing::TempDir() + "/nrmc_experiment_unknown";
  auto r = RunSuite("everything", o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("known: manifold"), std::string::npos);
}

}  // namespace
}  // namespace nrmc
