// The judge: the metric window, rho, the prediction error, model versions and
// the summary, on residuals and predictions with known answers.
#include "core/stages/judge.h"
#include "core/stages/predictor_stage.h"

#include <cmath>
#include <memory>

#include <gtest/gtest.h>

namespace nrmc {
namespace {

constexpr double kRate = 100, kSettle = 0.1, kLate = 0.2;

class JudgeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto m = MakeMotion(MotionConfig{}, ObjectConfig{});
    ASSERT_TRUE(m.ok()) << m.status().ToString();
    motion_ = std::move(m).value();
  }
  Judge MakeJudge(const MotionChange& change = {}) const {
    return Judge(motion_.get(), camera_, reference_, kRate, kSettle, kLate, change);
  }
  // The exact reference-view appearance of frame f + 1 (normalised, 2N).
  Eigen::VectorXd Truth(int64_t f) const {
    auto px = ProjectPixels(camera_, reference_, motion_->Points((f + 1) / kRate));
    EXPECT_TRUE(px.ok());
    return Flatten(PixelsToNormalized(camera_, *px));
  }
  AppearanceModel Learned() const {
    Eigen::MatrixXd a(2 * motion_->size(), 400);
    for (int k = 0; k < 400; ++k) a.col(k) = Truth(k - 1);
    auto model = LearnAppearanceModel(a, 1 / kRate, LearnOptions{});
    EXPECT_TRUE(model.ok()) << model.status().ToString();
    return std::move(model).value();
  }

  std::unique_ptr<MotionModel> motion_;
  Intrinsics camera_;
  Pose reference_ = Pose::Identity();
};

TEST_F(JudgeTest, SummaryFailsWithoutMetricFrames) {
  Judge j = MakeJudge();
  EXPECT_FALSE(j.Summary("m", 0, 0, 0, {}).ok());
  // Cancelling from frame 100: frames before the settle time (10 frames) are not judged.
  for (int64_t k = 100; k < 110; ++k) j.AddFrame(k, 100, 50, 1.0, 2.0);
  EXPECT_EQ(j.metric_frames(), 0);
  auto r = j.Summary("m", 150, 100, 50, {});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().ToString().find("no cancelling frames after settle_seconds"), std::string::npos);
  j.AddFrame(110, 100, 50, 1.0, 2.0);
  EXPECT_EQ(j.metric_frames(), 1);
  EXPECT_TRUE(j.Summary("m", 150, 100, 50, {}).ok());
}

TEST_F(JudgeTest, RhoOverTheMetricWindow) {
  Judge j = MakeJudge();
  j.AddFrame(99, 100, 50, 50.0, 1.0);   // before cancelling: ignored
  j.AddFrame(100, 100, 50, 7.0, 1.0);   // settling: only the maximum
  for (int64_t k = 110; k < 150; ++k) j.AddFrame(k, 100, 50, k % 2 ? 1.0 : 3.0, 4.0);
  LoopCounters counters;
  counters.limited_frames = 3, counters.lost_feature_frames = 4, counters.feedforward_skipped = 5;
  counters.rejected_observations = 6, counters.reacquisitions = 7;
  auto r = j.Summary("predictive", 150, 100, 50, counters);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(j.metric_frames(), 40);
  EXPECT_DOUBLE_EQ(r->residual_rms_px, std::sqrt(5.0));  // mean of 1 and 9
  EXPECT_DOUBLE_EQ(r->passive_rms_px, 4.0);
  EXPECT_DOUBLE_EQ(r->ratio, std::sqrt(5.0) / 4);
  EXPECT_DOUBLE_EQ(r->ratio_db, 20 * std::log10(std::sqrt(5.0) / 4));
  EXPECT_DOUBLE_EQ(r->rho_late, std::sqrt(5.0) / 4);  // the last 0.2 s: the same alternation
  EXPECT_FALSE(r->motion_changes);
  EXPECT_EQ(r->max_residual_px, 7.0);
  EXPECT_EQ(r->mode, "predictive");
  EXPECT_EQ(r->motion, "oscillatory");
  EXPECT_EQ(r->frames, 150);
  EXPECT_EQ(r->learn_frames, 100);
  EXPECT_EQ(r->cancel_frames, 50);
  EXPECT_EQ(r->points, 4);
  EXPECT_EQ(r->period_true_s, 2.0);
  EXPECT_EQ(r->limited_frames, 3);
  EXPECT_EQ(r->lost_feature_frames, 4);
  EXPECT_EQ(r->feedforward_skipped, 5);
  EXPECT_EQ(r->rejected_observations, 6);
  EXPECT_EQ(r->reacquisitions, 7);
  EXPECT_EQ(r->prediction_rms_px, 0.0);  // no predictions
}

TEST_F(JudgeTest, ZeroPassiveGivesTheFloor) {
  Judge j = MakeJudge();
  for (int64_t k = 110; k < 150; ++k) j.AddFrame(k, 100, 50, 0.0, 0.0);
  auto r = j.Summary("m", 150, 100, 50, {});
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->ratio, 0.0);
  EXPECT_DOUBLE_EQ(r->ratio_db, -240.0);
}

TEST_F(JudgeTest, WindowsAroundAMotionChange) {
  MotionChange change;
  change.at_s = 1.3;
  change.transition_s = 0.1;
  Judge j = MakeJudge(change);
  // Cancelling frames 100..199 (1.0 s to 2.0 s); metric from 1.1 s; before: [1.1, 1.3), after: [1.4, 2.0).
  for (int64_t k = 100; k < 200; ++k) j.AddFrame(k, 100, 100, k < 130 ? 1.0 : 2.0, 4.0);
  auto r = j.Summary("m", 200, 100, 100, {});
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->motion_changes);
  EXPECT_DOUBLE_EQ(r->rho_before_change, 0.25);
  EXPECT_DOUBLE_EQ(r->rho_after_change, 0.5);
  EXPECT_DOUBLE_EQ(r->rho_late, 0.5);
}

TEST_F(JudgeTest, ExactPredictionHasNoError) {
  Judge j = MakeJudge();
  for (int64_t f = 100; f < 150; ++f) j.AddPrediction(f, 100, Truth(f));
  for (int64_t k = 110; k < 150; ++k) j.AddFrame(k, 100, 50, 1.0, 1.0);
  auto r = j.Summary("m", 150, 100, 50, {});
  ASSERT_TRUE(r.ok());
  EXPECT_LT(r->prediction_rms_px, 1e-9);
}

TEST_F(JudgeTest, PredictionErrorIsInPixelsOfTheTrueCamera) {
  Judge j = MakeJudge();
  // One pixel off in u for every point: 1 px RMS. Frames before settling, before
  // cancelling, and empty or wrong-sized predictions do not count.
  for (int64_t f = 90; f < 150; ++f) {
    Eigen::VectorXd a = Truth(f);
    for (int i = 0; i < a.size(); i += 2) a[i] += 1.0 / camera_.fx;
    j.AddPrediction(f, 100, f < 110 ? Eigen::VectorXd(Truth(f) * 2.0) : a);
  }
  j.AddPrediction(120, 100, Eigen::VectorXd());
  j.AddPrediction(121, 100, Eigen::VectorXd::Zero(3));
  j.AddPrediction(122, -1, Eigen::VectorXd::Zero(8));
  j.AddFrame(120, 100, 50, 1.0, 1.0);
  auto r = j.Summary("m", 150, 100, 50, {});
  ASSERT_TRUE(r.ok());
  EXPECT_NEAR(r->prediction_rms_px, 1.0, 1e-9);
}

// The longer horizons (AheadFrames: 5, 15, 20 frames at 100 Hz), against the truth that far ahead.
TEST_F(JudgeTest, PredictionsAheadAreJudgedAtTheirHorizons) {
  Judge j = MakeJudge();
  const std::vector<int> ahead = AheadFrames(kRate);
  for (int64_t f = 100; f < 150; ++f) {
    Eigen::MatrixXd a(2 * motion_->size(), 3);
    for (int h = 0; h < 3; ++h) {
      a.col(h) = Truth(f + ahead[h] - 1);  // Truth(f) is frame f + 1's
      for (int i = 0; i < a.rows(); i += 2) a(i, h) += (h + 1) / camera_.fx;  // h + 1 px off in u
    }
    j.AddPrediction(f, 100, Truth(f), a);
  }
  j.AddPrediction(120, 100, Truth(120), Eigen::MatrixXd::Zero(2 * motion_->size(), 2));  // other horizons: one frame only
  j.AddFrame(120, 100, 50, 1.0, 1.0);
  auto r = j.Summary("m", 150, 100, 50, {});
  ASSERT_TRUE(r.ok());
  EXPECT_LT(r->prediction_rms_px, 1e-9);
  ASSERT_EQ(r->prediction_ahead_rms_px.size(), 3u);
  for (int h = 0; h < 3; ++h) EXPECT_NEAR(r->prediction_ahead_rms_px[h], h + 1.0, 1e-9) << ahead[h] << " frames";
  EXPECT_NE(SummaryText(*r).find("prediction error ahead: 50 ms 1.0000 px, 150 ms 2.0000 px, 200 ms 3.0000 px RMS"),
            std::string::npos)
      << SummaryText(*r);
}

TEST_F(JudgeTest, OnlyANewerModelCountsAndUpdatesAfterTheFirst) {
  Judge j = MakeJudge();
  const AppearanceModel model = Learned();
  EXPECT_EQ(j.model_version(), 0u);
  j.SetModel(model, 1, 10.0);
  EXPECT_EQ(j.model_version(), 1u);
  EXPECT_EQ(j.model_updates(), 0);
  EXPECT_EQ(j.model_received_t(), 10.0);
  j.SetModel(model, 1, 11.0);  // the latched model again
  j.SetModel(model, 0, 11.5);
  EXPECT_EQ(j.model_updates(), 0);
  EXPECT_EQ(j.model_received_t(), 10.0);
  j.SetModel(model, 3, 12.0);
  EXPECT_EQ(j.model_version(), 3u);
  EXPECT_EQ(j.model_updates(), 1);
  EXPECT_EQ(j.model_received_t(), 12.0);

  j.AddFrame(120, 100, 50, 1.0, 1.0);
  auto r = j.Summary("m", 150, 100, 50, {});
  ASSERT_TRUE(r.ok());
  const Subspace& s = model.subspace;
  EXPECT_EQ(r->k, s.k());
  EXPECT_EQ(r->energy_kept, s.EnergyFraction(s.k()));
  ASSERT_EQ(r->cumulative_energy.size(), std::min<size_t>(5, s.eigenvalues.size()));
  for (size_t i = 0; i < r->cumulative_energy.size(); ++i)
    EXPECT_EQ(r->cumulative_energy[i], s.EnergyFraction(static_cast<int>(i) + 1));
  EXPECT_EQ(r->period_estimated_s, model.manifold.period());
  EXPECT_NEAR(r->period_estimated_s, 2.0, 0.02);
  EXPECT_EQ(r->manifold_fit_rms, model.manifold.fit_rms());
}

}  // namespace
}  // namespace nrmc
