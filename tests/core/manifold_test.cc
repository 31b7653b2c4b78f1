// Manifold: period estimation, the periodic spline, projection, phase tracking
// (outward vs return stroke) and one-frame-ahead prediction.
#include "core/manifold.h"

#include <cmath>

#include <gtest/gtest.h>

#include "core/appearance_model.h"
#include "core/camera.h"
#include "core/motion.h"
#include "core/random.h"

namespace nrmc {
namespace {

constexpr double kDt = 0.01;

Eigen::MatrixXd Series(double period, int frames) {
  Eigen::MatrixXd c(2, frames);
  for (int j = 0; j < frames; ++j) {
    const double p = 2 * M_PI * j * kDt / period;
    c.col(j) << std::sin(p), 0.3 * std::cos(2 * p);
  }
  return c;
}

// Reference-view appearances (normalised) of a motion sampled every kDt from t0.
Eigen::MatrixXd Appearances(const MotionModel& motion, double t0, int frames) {
  const Intrinsics k;
  Eigen::MatrixXd a(2 * motion.size(), frames);
  for (int j = 0; j < frames; ++j)
    a.col(j) = Flatten(*ProjectNormalized(ToCamera(Pose::Identity(), motion.Points(t0 + j * kDt))));
  return a;
}

TEST(ManifoldTest, EstimatesThePeriod) {
  for (double period : {0.8, 2.0, 3.3}) {
    auto coarse = EstimatePeriod(Series(period, 1200), kDt, 0.05, 20);
    ASSERT_TRUE(coarse.ok()) << coarse.status().ToString();
    EXPECT_NEAR(*coarse, period, 0.01) << "autocorrelation";
    auto m = Manifold::Fit(Series(period, 1200), kDt, ManifoldOptions{});
    ASSERT_TRUE(m.ok());
    EXPECT_NEAR(m->period(), period, 1e-4 * period) << "refined";
  }
  auto short_series = EstimatePeriod(Series(5.0, 300), kDt, 4.0, 20);
  ASSERT_FALSE(short_series.ok());
  EXPECT_NE(short_series.status().message().find("too few"), std::string::npos) << short_series.status().message();
  EXPECT_FALSE(EstimatePeriod(Eigen::MatrixXd::Ones(2, 500), kDt, 0.05, 20).ok());
}

// A 1-D sinusoid of amplitude 1 plus white Gaussian noise at 0 dB SNR (noise
// power = signal power = 1/2, as the throbbing at 0 dB), seeded; frame 0 at
// phase `phase0`.
Eigen::MatrixXd NoisySinusoid(double period, int frames, uint64_t seed, double phase0 = 0, double snr_db = 0) {
  const double sigma = std::sqrt(0.5 / std::pow(10.0, snr_db / 10));
  Eigen::MatrixXd c(1, frames);
  for (int j = 0; j < frames; ++j)
    c(0, j) = std::sin(2 * M_PI * (phase0 + j * kDt / period)) + sigma * GaussianAt(seed, static_cast<uint64_t>(j));
  return c;
}

// 10 s of a 2 s period at 0 dB SNR (docs/design.md, "Period estimation"):
// the autocorrelation's lobes are flat to within their noise, so the first
// raw local maximum near the best sat early on its rising flank (1.87 s, 6.6 %
// short, on the throbbing's seed 2) or a multiple won; the smoothed lobe's
// centroid is within 1.5 % on every seed, and the refined period too (the
// Cramer-Rao bound for 1000 frames at 0 dB is about 0.35 %).
TEST(ManifoldTest, EstimatesThePeriodAtZeroDecibels) {
  double sum2 = 0, worst = 0;
  const int seeds = 20;
  for (uint64_t seed = 1; seed <= seeds; ++seed) {
    const Eigen::MatrixXd c = NoisySinusoid(2.0, 1000, seed);
    auto coarse = EstimatePeriod(c, kDt, 0.05, 20);
    ASSERT_TRUE(coarse.ok()) << coarse.status().ToString();
    EXPECT_NEAR(*coarse, 2.0, 0.03) << "seed " << seed << ": autocorrelation";
    auto m = Manifold::Fit(c, kDt, ManifoldOptions{});
    ASSERT_TRUE(m.ok()) << m.status().ToString();
    EXPECT_NEAR(m->period(), 2.0, 0.03) << "seed " << seed << ": refined";
    sum2 += std::pow(m->period() / 2.0 - 1, 2);
    worst = std::max(worst, std::abs(m->period() / 2.0 - 1));
  }
  std::printf("0 dB: refined period error RMS %.2f %%, worst %.2f %% over %d seeds\n", 100 * std::sqrt(sum2 / seeds),
              100 * worst, seeds);
  EXPECT_LT(std::sqrt(sum2 / seeds), 0.01);
}

TEST(ManifoldTest, PeriodicSplineFitsAndDifferentiates) {
  auto m = Manifold::Fit(Series(2.0, 1000), kDt, ManifoldOptions{}, 2.0);
  ASSERT_TRUE(m.ok());
  EXPECT_LT(m->fit_rms(), 1e-4);
  for (double phase : {0.0, 0.123, 0.5, 0.999}) {
    const Eigen::Vector2d truth(std::sin(2 * M_PI * phase), 0.3 * std::cos(4 * M_PI * phase));
    EXPECT_LT((m->Eval(phase) - truth).norm(), 2e-4) << phase;
    const double h = 1e-6;
    const Eigen::VectorXd numeric = (m->Eval(phase + h) - m->Eval(phase - h)) / (2 * h);
    EXPECT_LT((numeric - m->Derivative(phase)).norm(), 1e-5 * numeric.norm()) << phase;
    const Eigen::VectorXd numeric2 = (m->Derivative(phase + h) - m->Derivative(phase - h)) / (2 * h);
    EXPECT_LT((numeric2 - m->SecondDerivative(phase)).norm(), 1e-4 * numeric2.norm()) << phase;
  }
  // Periodic: continuous across phase 0.
  EXPECT_LT((m->Eval(1.0 - 1e-12) - m->Eval(0.0)).norm(), 1e-9);
  // Projection of a curve point returns its phase.
  const Projection p = m->ProjectNear(m->Eval(0.3), 0.28, 0.05);
  EXPECT_NEAR(p.phase, 0.3, 1e-8);
  EXPECT_LT(p.distance, 1e-8);
}

TEST(ManifoldTest, WrapsPhases) {
  EXPECT_DOUBLE_EQ(WrapPhase(1.25), 0.25);
  EXPECT_DOUBLE_EQ(WrapPhase(-0.25), 0.75);
  EXPECT_DOUBLE_EQ(WrapPhaseDelta(0.9), -0.1 + 0.0 * 0.9);
  EXPECT_NEAR(WrapPhaseDelta(-0.7), 0.3, 1e-15);
}

struct Learned {
  std::unique_ptr<MotionModel> motion;
  AppearanceModel model;
};

Learned LearnOscillatory() {
  auto motion = MakeMotion(MotionConfig{}, ObjectConfig{});
  EXPECT_TRUE(motion.ok());
  auto model = LearnAppearanceModel(Appearances(**motion, 0, 1000), kDt, LearnOptions{});
  EXPECT_TRUE(model.ok()) << model.status().ToString();
  return {std::move(motion).value(), std::move(model).value()};
}

// Pixel RMS between two normalised appearance vectors (f = 800).
double PixelRms(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  return 800.0 * std::sqrt((a - b).squaredNorm() / (a.size() / 2));
}

// Pure back-and-forth sway: a(t) = a(T/2 - t) exactly, so the manifold folds
// onto itself and only tracked phase tells the outward from the return stroke.
TEST(ManifoldTest, PhaseTellsOutwardFromReturnStroke) {
  Learned l = LearnOscillatory();
  const double period = l.model.manifold.period();
  EXPECT_NEAR(period, 2.0, 2e-3);
  // The fold is real: phases phi and 0.5 - phi give the same appearance.
  EXPECT_LT((l.model.manifold.Eval(0.1) - l.model.manifold.Eval(0.4)).norm(),
            0.01 * (l.model.manifold.Eval(0.1) - l.model.manifold.Eval(0.25)).norm());

  AppearancePredictor tracker(&l.model, PhaseTrackerOptions{});
  const double t0 = 20.0;  // unseen frames, several periods after training
  const Eigen::MatrixXd a = Appearances(*l.motion, t0, 400);
  double worst_tracked = 0, worst_nearest = 0;
  int wrong_direction_nearest = 0, wrong_direction_tracked = 0;
  for (int j = 0; j + 1 < a.cols(); ++j) {
    const double t = t0 + j * kDt;
    ASSERT_TRUE(tracker.Observe(a.col(j), t).ok());
    if (j < 10) continue;  // acquisition window
    const Eigen::VectorXd truth_step = a.col(j + 1) - a.col(j);
    // Tracked phase.
    const Eigen::VectorXd tracked = tracker.PredictAppearance(t + kDt);
    worst_tracked = std::max(worst_tracked, PixelRms(tracked, a.col(j + 1)));
    if ((tracked - a.col(j)).dot(truth_step) < 0) ++wrong_direction_tracked;
    // Nearest point alone.
    const Projection p = l.model.manifold.ProjectGlobal(l.model.subspace.Coordinates(a.col(j)));
    const Eigen::VectorXd nearest =
        l.model.subspace.Reconstruct(l.model.manifold.Eval(p.phase + kDt / period));
    worst_nearest = std::max(worst_nearest, PixelRms(nearest, a.col(j + 1)));
    if (truth_step.norm() * 800 > 0.5 && (nearest - a.col(j)).dot(truth_step) < 0) ++wrong_direction_nearest;
  }
  std::cout << "one-frame prediction, worst px: tracked phase " << worst_tracked << ", nearest point alone "
            << worst_nearest << " (" << wrong_direction_nearest << " frames predicted backwards)\n";
  EXPECT_EQ(wrong_direction_tracked, 0);
  EXPECT_LT(worst_tracked, 0.1);
  // The contrast that makes this test meaningful: nearest-point alone fails.
  EXPECT_GT(wrong_direction_nearest, 0);
  EXPECT_GT(worst_nearest, 10 * worst_tracked);
}

// Acquisition at 0 dB SNR (docs/design.md, "Phase tracking"): 10 frames (a
// twentieth of a period) do not tell the rising from the falling stroke of a
// noisy sinusoid, and a tracker acquired on the wrong one slid for seconds
// (the throbbing's seeds 1, 2 and 5 started 0.35-0.48 cycles off). The
// window grows until the phase is decisive; then the tracked phase stays
// within 0.15 cycles of the truth on every seed. Noise-free, acquisition is
// decisive at window_frames.
TEST(ManifoldTest, AcquisitionWaitsUntilTheNoisyPhaseIsDecisive) {
  const double period = 2.0;
  for (uint64_t seed = 1; seed <= 10; ++seed) {
    auto m = Manifold::Fit(NoisySinusoid(period, 1000, seed), kDt, ManifoldOptions{});
    ASSERT_TRUE(m.ok()) << m.status().ToString();
    // Unseen frames from t0 (their noise drawn with another seed).
    const double t0 = 10.0 + 0.37 * period;
    const Eigen::MatrixXd c = NoisySinusoid(period, 600, seed + 1000, t0 / period);
    PhaseTracker tracker(&*m, PhaseTrackerOptions{});
    double worst = 0;
    for (int j = 0; j < c.cols(); ++j) {
      const double t = t0 + j * kDt;
      tracker.Update(c.col(j), t);
      if (j < 150) continue;  // acquisition (up to half a period) and settling
      ASSERT_TRUE(tracker.acquired()) << "seed " << seed;
      // The curve is the training frames folded at the learned period T':
      // frame j at phase j dt / T' holds the true phase j dt / T, so phase
      // psi on it is the truth t / T plus the mean of that offset, 5 s (1 / T' - 1 / T).
      const double expected = t / period + 4.995 * (1 / m->period() - 1 / period);
      worst = std::max(worst, std::abs(WrapPhaseDelta(tracker.phase() - expected)));
    }
    EXPECT_LT(worst, 0.15) << "seed " << seed << " (period " << m->period() << ")";
    EXPECT_GT(tracker.acquisition_extensions(), 0) << "seed " << seed << ": 10 frames were enough?";
  }
  auto clean = Manifold::Fit(Series(2.0, 1000), kDt, ManifoldOptions{});
  ASSERT_TRUE(clean.ok());
  PhaseTracker tracker(&*clean, PhaseTrackerOptions{});
  const Eigen::MatrixXd c = Series(2.0, 20);
  for (int j = 0; j < 10; ++j) tracker.Update(c.col(j), j * kDt);
  EXPECT_TRUE(tracker.acquired());
  EXPECT_EQ(tracker.acquisition_extensions(), 0);
}

TEST(ManifoldTest, OneFrameAheadPredictionErrorIsTiny) {
  Learned l = LearnOscillatory();
  AppearancePredictor predictor(&l.model, PhaseTrackerOptions{});
  const double t0 = 12.34;
  const Eigen::MatrixXd a = Appearances(*l.motion, t0, 1000);
  double sum2 = 0;
  int n = 0;
  for (int j = 0; j + 1 < a.cols(); ++j) {
    ASSERT_TRUE(predictor.Observe(a.col(j), t0 + j * kDt).ok());
    if (j < 10) continue;
    const double e = PixelRms(predictor.PredictAppearance(t0 + (j + 1) * kDt), a.col(j + 1));
    sum2 += e * e;
    ++n;
  }
  const double rms = std::sqrt(sum2 / n);
  std::cout << "one-frame-ahead prediction error, noise-free oscillatory: " << rms << " px RMS\n";
  EXPECT_LT(rms, 0.05);
}

// The Huber data term (docs/design.md, "Phase tracking"): one wild frame (an
// appearance thrown far off the curve, as a noise spike does) pulls the phase
// less than under the quadratic term, and clean frames track again after it.
// Measured: one frame ahead after the spike, 8.96 px quadratic against 0.62 px
// Huber; 40 clean frames later the quadratic tracker is still 89 px off (the
// spike threw its rate), the Huber one under 0.1 px.
TEST(ManifoldTest, HuberDataTermResistsAWildFrame) {
  Learned l = LearnOscillatory();
  const double t0 = 20.0;
  const Eigen::MatrixXd a = Appearances(*l.motion, t0, 120);
  double error[2] = {0, 0}, after[2] = {0, 0};
  for (int robust = 0; robust < 2; ++robust) {
    PhaseTrackerOptions o;
    o.huber_delta = robust ? 3.0 : 0.0;
    AppearancePredictor predictor(&l.model, o);
    for (int j = 0; j < 100; ++j) {
      Eigen::VectorXd obs = a.col(j);
      if (j == 60) obs *= 1.1;  // 10 % scale spike: tens of pixels off the curve
      ASSERT_TRUE(predictor.Observe(obs, t0 + j * kDt).ok());
      if (j == 60) error[robust] = PixelRms(predictor.PredictAppearance(t0 + (j + 1) * kDt), a.col(j + 1));
    }
    after[robust] = PixelRms(predictor.PredictAppearance(t0 + 100 * kDt), a.col(100));
  }
  std::cout << "prediction after a wild frame, px: quadratic " << error[0] << ", Huber " << error[1]
            << "; 40 frames later: quadratic " << after[0] << ", Huber " << after[1] << "\n";
  EXPECT_LT(error[1], 0.5 * error[0]);
  EXPECT_LT(after[1], 0.1);
  EXPECT_GT(after[0], 1.0) << "the contrast: the quadratic term is thrown by one frame";
}

TEST(ManifoldTest, PredictedVelocityMatchesTheMotion) {
  Learned l = LearnOscillatory();
  AppearancePredictor predictor(&l.model, PhaseTrackerOptions{});
  const Eigen::MatrixXd a = Appearances(*l.motion, 30.0, 60);
  for (int j = 0; j < 50; ++j) ASSERT_TRUE(predictor.Observe(a.col(j), 30.0 + j * kDt).ok());
  const double t = 30.0 + 49 * kDt;
  const Eigen::VectorXd numeric = (a.col(50) - a.col(48)) / (2 * kDt);
  EXPECT_LT((predictor.PredictVelocity(t) - numeric).norm(), 0.01 * numeric.norm());
}

TEST(ManifoldTest, BadInputGivesClearErrors) {
  EXPECT_FALSE(Manifold::Fit(Eigen::MatrixXd(2, 0), kDt, ManifoldOptions{}).ok());
  auto few = Manifold::Fit(Series(2.0, 50), kDt, ManifoldOptions{});
  ASSERT_FALSE(few.ok());
  EXPECT_NE(few.status().message().find("too few"), std::string::npos);
  Eigen::MatrixXd nan = Series(2.0, 1000);
  nan(1, 10) = std::nan("");
  EXPECT_FALSE(Manifold::Fit(nan, kDt, ManifoldOptions{}).ok());
  EXPECT_FALSE(LearnAppearanceModel(Eigen::MatrixXd(8, 0), kDt, LearnOptions{}).ok());
  EXPECT_FALSE(LearnAppearanceModel(Eigen::MatrixXd::Random(4, 100), kDt, LearnOptions{}).ok());
  Learned l = LearnOscillatory();
  AppearancePredictor predictor(&l.model, PhaseTrackerOptions{});
  auto wrong = predictor.Observe(Eigen::VectorXd::Zero(6), 0);
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.status().message().find("model expects 8"), std::string::npos);
  Eigen::VectorXd inf = l.model.subspace.mean;
  inf(2) = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(predictor.Observe(inf, 0).ok());
}

}  // namespace
}  // namespace nrmc
