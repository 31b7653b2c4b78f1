// The two-rhythm manifold against analytic truths: the two periods of a
// series made of two rhythms (one modulating the other), the surface through
// it, a heart rate that varies within the training set, and the two-phase
// tracker's prediction ahead; the learned model on the cardiac motion.
#include "core/torus_manifold.h"

#include <cmath>

#include <gtest/gtest.h>

#include "core/appearance_model.h"
#include "core/camera.h"
#include "core/motion.h"

namespace nrmc {
namespace {

constexpr double kDt = 0.01;
constexpr double kTwoPi = 2 * M_PI;

// Fast phase with a slowly varying rate f1 (1 + e sin(2 pi 0.1 t)); slow phase f2 t.
double FastPhase(double t, double f1, double e) {
  const double wv = kTwoPi * 0.1;
  return f1 * (t - e / wv * std::cos(wv * t)) + f1 * e / wv;  // 0 at t = 0
}

// c(t) = [(1 + 0.3 sin 2pi phi_2) h(phi_1) ; 1.5 sin 2pi phi_2 ; 0.2 cos 2pi phi_2 h(phi_1)]
Eigen::VectorXd Truth(double p1, double p2) {
  const double h = std::sin(kTwoPi * p1) + 0.4 * std::sin(2 * kTwoPi * p1 + 0.5);
  Eigen::VectorXd c(3);
  c << (1 + 0.3 * std::sin(kTwoPi * p2)) * h, 1.5 * std::sin(kTwoPi * p2), 0.2 * std::cos(kTwoPi * p2) * h;
  return c;
}

Eigen::MatrixXd Series(double f1, double f2, double e, int frames, double t0 = 0) {
  Eigen::MatrixXd c(3, frames);
  for (int j = 0; j < frames; ++j) {
    const double t = t0 + j * kDt;
    c.col(j) = Truth(FastPhase(t, f1, e), f2 * t);
  }
  return c;
}

TEST(TorusManifoldTest, EstimatesTwoPeriods) {
  for (auto [f1, f2] : {std::pair{1.2, 0.25}, std::pair{1.0, 0.3}, std::pair{1.6, 0.2}}) {
    auto p = EstimateTwoPeriods(Series(f1, f2, 0, 1000), kDt, TorusOptions{});
    ASSERT_TRUE(p.ok()) << p.status().ToString();
    EXPECT_NEAR(p->fast_s, 1 / f1, 0.03 / f1) << f1 << " Hz with " << f2 << " Hz";
    EXPECT_NEAR(p->slow_s, 1 / f2, 0.08 / f2) << f1 << " Hz with " << f2 << " Hz";
  }
}

TEST(TorusManifoldTest, OneRhythmIsAnError) {
  Eigen::MatrixXd c(2, 1000);
  for (int j = 0; j < 1000; ++j) c.col(j) << std::sin(kTwoPi * 1.2 * j * kDt), 0.3 * std::cos(2 * kTwoPi * 1.2 * j * kDt);
  auto p = EstimateTwoPeriods(c, kDt, TorusOptions{});
  ASSERT_FALSE(p.ok());
  EXPECT_NE(p.status().message().find("one rhythm"), std::string::npos) << p.status().ToString();
}

// A surface through the modulated series fits it far better than any closed
// curve could, with the periods found; the varying rate (+-5 %) is followed.
TEST(TorusManifoldTest, FitsTwoRhythmsWithAVaryingRate) {
  for (double e : {0.0, 0.05}) {
    const Eigen::MatrixXd c = Series(1.2, 0.25, e, 1000);
    auto torus = TorusManifold::Fit(c, kDt, TorusOptions{});
    ASSERT_TRUE(torus.ok()) << torus.status().ToString();
    EXPECT_NEAR(torus->period_fast(), 1 / 1.2, 0.02) << "e = " << e;
    EXPECT_NEAR(torus->period_slow(), 4.0, 0.25) << "e = " << e;
    EXPECT_LT(torus->fit_rms(), 0.02) << "e = " << e << " (signal RMS ~1)";
    // The one-phase manifold at the fast period leaves the respiration unexplained.
    auto curve = Manifold::Fit(c, kDt, ManifoldOptions{}, torus->period_fast());
    ASSERT_TRUE(curve.ok());
    EXPECT_GT(curve->fit_rms(), 20 * torus->fit_rms()) << "e = " << e;
  }
}

// Tracking after training: the prediction one frame (10 ms) and 100 ms ahead
// on frames the surface was not fitted to, with the rate still varying.
TEST(TorusManifoldTest, TrackerPredictsAhead) {
  const double e = 0.05;
  auto torus = TorusManifold::Fit(Series(1.2, 0.25, e, 1000), kDt, TorusOptions{});
  ASSERT_TRUE(torus.ok()) << torus.status().ToString();
  TwoPhaseTracker tracker(&*torus, PhaseTrackerOptions{});
  double sum1 = 0, sum10 = 0, signal = 0;
  int n = 0;
  for (int j = 0; j < 1500; ++j) {
    const double t = 12 + j * kDt;
    tracker.Update(Truth(FastPhase(t, 1.2, e), 0.25 * t), t);
    if (j < 100) continue;  // acquired and settled
    ASSERT_TRUE(tracker.acquired());
    for (int ahead : {1, 10}) {
      const double ta = t + ahead * kDt;
      const Eigen::Vector2d p = tracker.PhasesAt(ta);
      const double err = (torus->Eval(p(0), p(1)) - Truth(FastPhase(ta, 1.2, e), 0.25 * ta)).squaredNorm();
      (ahead == 1 ? sum1 : sum10) += err;
    }
    signal += Truth(FastPhase(t, 1.2, e), 0.25 * t).squaredNorm();
    ++n;
  }
  const double rms1 = std::sqrt(sum1 / n), rms10 = std::sqrt(sum10 / n), rms = std::sqrt(signal / n);
  EXPECT_LT(rms1, 0.02 * rms) << "one frame ahead";
  EXPECT_LT(rms10, 0.05 * rms) << "100 ms ahead";
}

TEST(TorusManifoldTest, FromControlPointsChecksSizes) {
  EXPECT_FALSE(TorusManifold::FromControlPoints(Eigen::MatrixXd::Zero(2, 30), 20, 1, 4).ok()) << "30 = 20 x 1.5";
  EXPECT_FALSE(TorusManifold::FromControlPoints(Eigen::MatrixXd::Zero(2, 60), 20, 1, 4).ok()) << "K_2 = 3 < 4";
  EXPECT_FALSE(TorusManifold::FromControlPoints(Eigen::MatrixXd::Zero(2, 80), 20, 0, 4).ok()) << "period 0";
  Eigen::MatrixXd bad = Eigen::MatrixXd::Zero(2, 80);
  bad(1, 3) = NAN;
  EXPECT_FALSE(TorusManifold::FromControlPoints(bad, 20, 1, 4).ok()) << "NaN";
  EXPECT_TRUE(TorusManifold::FromControlPoints(Eigen::MatrixXd::Zero(2, 80), 20, 1, 4).ok());
}

// The learned model on the cardiac motion (heartbeat modulated by
// respiration, a +-8 % heart rate): both periods found.
TEST(TorusManifoldTest, LearnsTheCardiacRhythms) {
  MotionConfig m;
  m.kind = "cardiac";
  m.heart_rate_variability = 0.08;
  auto motion = MakeMotion(m, ObjectConfig{});
  ASSERT_TRUE(motion.ok());
  Eigen::MatrixXd a(2 * (*motion)->size(), 1000);
  for (int j = 0; j < 1000; ++j)
    a.col(j) = Flatten(*ProjectNormalized(ToCamera(Pose::Identity(), (*motion)->Points(j * kDt))));
  LearnOptions options;
  options.rhythms = 2;
  auto model = LearnAppearanceModel(a, kDt, options);
  ASSERT_TRUE(model.ok()) << model.status().ToString();
  ASSERT_TRUE(model->torus.has_value());
  // The mean heart period over the 10 s (the rate varies by +-8 % at 0.1 Hz).
  EXPECT_NEAR(model->torus->period_fast(), 1 / 1.2, 0.06);
  EXPECT_NEAR(model->torus->period_slow(), 4.0, 0.4);
  EXPECT_DOUBLE_EQ(model->manifold.period(), model->torus->period_fast());
}

}  // namespace
}  // namespace nrmc
