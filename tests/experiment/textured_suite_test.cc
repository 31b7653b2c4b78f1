// The textured suite's quick variant (experiment/textured_suite.h): the
// findings README, "Textured surface and natural features" states, asserted on
// the measured numbers (docs/design.md, "Natural features").
#include <cmath>
#include <cstdio>
#include <filesystem>

#include <gtest/gtest.h>

#include "experiment/suites.h"

namespace nrmc {
namespace {

TEST(TexturedSuiteTest, NaturalFeaturesCancelAsTheBlobsDoAndKeepTheirIds) {
  SuiteOptions o;
  o.quick = true;
  o.out_dir = ::testing::TempDir() + "/nrmc_experiment_textured";
  auto r = RunSuite("textured", o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  for (const auto& [key, value] : r->findings) std::printf("  %s = %.6g\n", key.c_str(), value);
  EXPECT_TRUE(std::filesystem::exists(o.out_dir + "/textured.csv"));
  const auto& f = r->findings;
  for (const char* motion : {"oscillatory", "throbbing"}) {
    const std::string m = motion;
    ASSERT_EQ(f.count("rho_" + m + "_lk50"), 1u) << m;
    EXPECT_EQ(f.at("failed_" + m + "_lk50"), 0) << m;
    EXPECT_EQ(f.at("failed_" + m + "_blobs4"), 0) << m;
    // No id swapped: features are >= 10 px apart, a swap shows as more than 4 px.
    EXPECT_LT(f.at("track_px_" + m + "_lk50"), 2.0) << m;
    EXPECT_GT(f.at("track_px_" + m + "_lk50"), 0.0) << m << ": the truth must be the simulator's";
    EXPECT_EQ(f.at("lost_frames_" + m + "_lk50"), 0) << m;
  }
  // Oscillatory: within 2x of the blobs' rho (the must-hold).
  EXPECT_LT(f.at("rho_oscillatory_lk50"), 2 * f.at("rho_oscillatory_blobs4"));
  // Throbbing: both at the unpredictable scale noise's floor (~0.3).
  EXPECT_LT(f.at("rho_throbbing_lk50"), 1.5 * f.at("rho_throbbing_blobs4"));
  EXPECT_GT(f.at("rho_throbbing_lk50"), 0.2);
}

}  // namespace
}  // namespace nrmc
