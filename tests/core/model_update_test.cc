// Model update from new frames: unchanged motion leaves the model alone; a
// changed motion (amplitude, frequency, a new deformation mode) is followed
// with prediction errors close to relearning from scratch; the re-expression
// of the old curve is exact when the new span holds it; errors change nothing;
// lost frames (non-uniform times) do not matter.
#include "core/model_update.h"

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include <Eigen/QR>
#include <gtest/gtest.h>

#include "core/appearance_model.h"
#include "core/camera.h"
#include "core/incremental_pca.h"
#include "core/motion.h"

namespace nrmc {
namespace {

constexpr double kDt = 0.01;     // 100 Hz
constexpr double kLearnS = 10.0;  // learning from the reference pose, as the closed loop does
constexpr double kFocalPx = 800;  // the default camera's focal length

Eigen::VectorXd Times(double t0, int frames) {
  Eigen::VectorXd t(frames);
  for (int j = 0; j < frames; ++j) t(j) = t0 + j * kDt;
  return t;
}

// Reference-view appearances (normalised) of a motion at the given times:
// identity reference pose, as LearnFromReference sees the object (noise-free).
Eigen::MatrixXd Appearances(const MotionModel& motion, const Eigen::VectorXd& times) {
  Eigen::MatrixXd a(2 * motion.size(), times.size());
  for (Eigen::Index j = 0; j < times.size(); ++j)
    a.col(j) = Flatten(*ProjectNormalized(ToCamera(Pose::Identity(), motion.Points(times(j)))));
  return a;
}

std::unique_ptr<MotionModel> Motion(const MotionChange& change) {
  MotionConfig m;  // oscillatory: 20 degree sway at 0.5 Hz
  m.change = change;
  auto motion = MakeMotion(m, ObjectConfig{});
  EXPECT_TRUE(motion.ok()) << motion.status().ToString();
  return std::move(motion).value();
}

// What the learner holds after learning: the model and the IncrementalPca of
// the same training frames (one batch: the same subspace as FitPca).
struct Learner {
  AppearanceModel model;
  IncrementalPca pca{1};
};

Learner Learn(const Eigen::MatrixXd& training) {
  auto model = LearnAppearanceModel(training, kDt, LearnOptions{});
  EXPECT_TRUE(model.ok()) << model.status().ToString();
  IncrementalPca pca(static_cast<int>(training.rows()));
  EXPECT_TRUE(pca.Update(training).ok());
  return {std::move(model).value(), std::move(pca)};
}

// One-frame-ahead prediction error (RMS over frames and points, pixels) of a
// fresh AppearancePredictor run over `frames` frames from t0; the first second
// (acquisition and filter settling) is not scored.
double PredictionRmsPx(const AppearanceModel& model, const MotionModel& motion, double t0, int frames) {
  const Eigen::VectorXd t = Times(t0, frames + 1);
  const Eigen::MatrixXd a = Appearances(motion, t);
  AppearancePredictor predictor(&model, PhaseTrackerOptions{});
  double sum = 0;
  int n = 0;
  for (int j = 0; j < frames; ++j) {
    EXPECT_TRUE(predictor.Observe(a.col(j), t(j)).ok());
    if (t(j) - t0 < 1.0) continue;
    sum += (predictor.PredictAppearance(t(j + 1)) - a.col(j + 1)).squaredNorm() / (a.rows() / 2);
    ++n;
  }
  return kFocalPx * std::sqrt(sum / n);
}

void Print(const char* name, const ModelUpdateReport& r) {
  std::printf("%s: k %d -> %d, period %.5f -> %.5f s (re-estimated %d), phase offset %.4f, fit rms %.3g, "
              "max principal angle %.3g rad, %d frames\n",
              name, r.old_k, r.new_k, r.old_period_s, r.new_period_s, r.period_reestimated ? 1 : 0, r.phase_offset,
              r.fit_rms, r.max_principal_angle_rad, r.frames);
}

bool SameState(const IncrementalPca& a, const IncrementalPca& b) {
  const IncrementalPcaState x = a.state(), y = b.state();
  return x.count == y.count && x.mean == y.mean && x.basis == y.basis && x.sigma == y.sigma &&
         x.total_scatter == y.total_scatter && a.options().forgetting == b.options().forgetting;
}

// (a) Same motion, 6 s of new frames: the model barely moves and predicts as well.
TEST(ModelUpdateTest, SameMotionLeavesTheModelEssentiallyUnchanged) {
  const auto motion = Motion(MotionChange{});
  Learner learner = Learn(Appearances(*motion, Times(0, 1000)));
  const Eigen::VectorXd times = Times(kLearnS, 600);
  ModelUpdateReport report;
  auto updated = UpdateAppearanceModel(learner.model, &learner.pca, Appearances(*motion, times), times, kDt,
                                       ModelUpdateOptions{}, &report);
  ASSERT_TRUE(updated.ok()) << updated.status().ToString();
  Print("same motion", report);
  EXPECT_EQ(report.frames, 600);
  EXPECT_TRUE(report.period_reestimated);
  EXPECT_EQ(report.new_k, report.old_k);
  EXPECT_LT(report.max_principal_angle_rad, 1e-3);
  EXPECT_NEAR(report.new_period_s, report.old_period_s, 1e-3 * report.old_period_s);
  EXPECT_EQ(updated->manifold.knots(), learner.model.manifold.knots());
  // The phase origin is kept: frame 0 was at phase 0 and the new frames start
  // five whole periods later.
  EXPECT_LT(std::abs(WrapPhaseDelta(report.phase_offset - kLearnS / report.old_period_s)), 2e-3);
  const double before = PredictionRmsPx(learner.model, *motion, 16.0, 1000);
  const double after = PredictionRmsPx(*updated, *motion, 16.0, 1000);
  std::printf("same motion: one-frame prediction RMS %.5f px before, %.5f px after the update\n", before, after);
  EXPECT_LE(after, 1.1 * before);
  // Committed: the learner's PCA moved on.
  EXPECT_NEAR(learner.pca.count(), 0.5 * 1000 + 600, 1e-9);
}

struct Regime {
  double before_px, after_px, scratch_px;
  ModelUpdateReport report;
};

// Learns the old regime over [0, 10) s, changes at 10 s over 1 s, updates with
// the new-regime frames `update_times` (from 11 s), scores the old, updated and
// from-scratch (10 s of the new regime, 27..37 s) models on 17..27 s.
Regime RunChange(const MotionChange& change, const Eigen::VectorXd& update_times, const char* name) {
  const auto motion = Motion(change);
  Learner learner = Learn(Appearances(*motion, Times(0, 1000)));
  Regime r;
  auto updated = UpdateAppearanceModel(learner.model, &learner.pca, Appearances(*motion, update_times),
                                       update_times, kDt, ModelUpdateOptions{}, &r.report);
  EXPECT_TRUE(updated.ok()) << updated.status().ToString();
  if (!updated.ok()) return r;
  Print(name, r.report);
  const Learner scratch = Learn(Appearances(*motion, Times(27.0, 1000)));
  r.before_px = PredictionRmsPx(learner.model, *motion, 17.0, 1000);
  r.after_px = PredictionRmsPx(*updated, *motion, 17.0, 1000);
  r.scratch_px = PredictionRmsPx(scratch.model, *motion, 17.0, 1000);
  std::printf("%s: one-frame prediction RMS on new-regime frames: old model %.4f px, updated %.5f px, "
              "from scratch %.5f px (k %d, period %.5f s)\n",
              name, r.before_px, r.after_px, r.scratch_px, scratch.model.subspace.k(),
              scratch.model.manifold.period());
  return r;
}

MotionChange LargerAndSlower() {
  MotionChange c;
  c.at_s = kLearnS;
  c.transition_s = 1.0;
  c.amplitude_scale = 1.5;
  c.frequency_scale = 0.8;
  return c;
}

// (b) +50 % amplitude, -20 % frequency.
TEST(ModelUpdateTest, FollowsALargerSlowerMotion) {
  const Regime r = RunChange(LargerAndSlower(), Times(11.0, 600), "amplitude +50 %, frequency -20 %");
  EXPECT_TRUE(r.report.period_reestimated);
  EXPECT_NEAR(r.report.new_period_s, 2.5, 0.01 * 2.5);
  // The phase origin is kept: the old clock reads tau(11 s) = 10 + 1 x 1.8 / 2
  // = 10.9 s at the first new frame, i.e. phase 10.9 / 2 = 0.45 of the old curve.
  EXPECT_NEAR(r.report.phase_offset, 0.45, 5e-3);
  EXPECT_GT(r.before_px, 1.0);                  // the old model is useless on the new regime
  EXPECT_GT(r.before_px, 20 * r.scratch_px);
  EXPECT_LE(r.after_px, 1.5 * r.scratch_px);
}

// (c) A new deformation mode: the subspace grows and prediction recovers.
TEST(ModelUpdateTest, LearnsANewDeformationMode) {
  MotionChange c;
  c.at_s = kLearnS;
  c.transition_s = 1.0;
  // 20 %: on noise-free data the rank rule's noise guard (10 x the median
  // tail eigenvalue) is what decides the 4th component; at 5 % breathing it
  // stops at k = 3 even from scratch, at 10 % the updated mixture sits just
  // under the guard (3.2e-9 vs 3.4e-9); at 20 % it is 8.8e-9 vs 4.7e-9.
  c.new_mode_amplitude = 0.2;
  const Regime r = RunChange(c, Times(11.0, 600), "new breathing mode 20 %");
  EXPECT_GT(r.report.new_k, r.report.old_k);
  EXPECT_NEAR(r.report.new_period_s, 2.0, 0.01 * 2.0);
  EXPECT_NEAR(r.report.phase_offset, 0.5, 5e-3);  // 11 s / 2 s
  EXPECT_GT(r.before_px, 20 * r.scratch_px);
  EXPECT_LE(r.after_px, 1.5 * r.scratch_px);
}

// (f) As (b) with 5 % of the update's frames lost at random.
TEST(ModelUpdateTest, LostFramesDoNotMatter) {
  std::mt19937 rng(7);
  std::bernoulli_distribution lost(0.05);
  std::vector<double> kept;
  for (int j = 0; j < 600; ++j)
    if (!lost(rng)) kept.push_back(11.0 + j * kDt);
  const Eigen::VectorXd times = Eigen::Map<const Eigen::VectorXd>(kept.data(), static_cast<Eigen::Index>(kept.size()));
  std::printf("kept %d of 600 frames\n", static_cast<int>(times.size()));
  ASSERT_LT(times.size(), 590);
  const Regime r = RunChange(LargerAndSlower(), times, "lost frames");
  EXPECT_EQ(r.report.frames, times.size());
  EXPECT_NEAR(r.report.new_period_s, 2.5, 0.01 * 2.5);
  EXPECT_LE(r.after_px, 1.5 * r.scratch_px);
}

// (d) C' = E_new^T (mu_old + E_old C - mu_new) is the old curve itself when
// span(E_new) holds it: first for a constructed enlarged, rotated subspace
// with a shifted mean, then through an update whose frames lie in the old span.
TEST(ModelUpdateTest, ReexpressionIsExactWhenTheNewSpanHoldsTheOldCurve) {
  const auto motion = Motion(MotionChange{});
  const Learner learner = Learn(Appearances(*motion, Times(0, 1000)));
  const Subspace& old_s = learner.model.subspace;
  const Manifold& old_m = learner.model.manifold;
  ASSERT_LT(old_s.k(), old_s.dim());
  // Enlarge by a direction outside the old span, rotate, shift the mean within the span.
  std::mt19937 rng(3);
  std::normal_distribution<double> normal;
  Eigen::MatrixXd enlarged(old_s.dim(), old_s.k() + 1);
  Eigen::VectorXd extra(old_s.dim());
  for (Eigen::Index i = 0; i < extra.size(); ++i) extra(i) = normal(rng);
  extra -= old_s.basis * (old_s.basis.transpose() * extra);
  enlarged << old_s.basis, extra.normalized();
  Eigen::MatrixXd random(enlarged.cols(), enlarged.cols());
  for (Eigen::Index i = 0; i < random.size(); ++i) random(i) = normal(rng);
  const Eigen::MatrixXd rotation = Eigen::HouseholderQR<Eigen::MatrixXd>(random).householderQ();
  Subspace new_s = old_s;
  new_s.basis = enlarged * rotation;
  new_s.mean = old_s.mean + old_s.basis * Eigen::VectorXd::Constant(old_s.k(), 0.01) + 0.003 * extra.normalized();
  const Eigen::MatrixXd prior = ReexpressControlPoints(old_s, new_s, old_m.control_points());
  ASSERT_EQ(prior.rows(), new_s.k());
  ASSERT_EQ(prior.cols(), old_m.knots());
  auto reexpressed = Manifold::FromControlPoints(prior, old_m.period());
  ASSERT_TRUE(reexpressed.ok());
  double worst = 0;
  for (int s = 0; s < 1000; ++s) {
    const double phase = s / 1000.0;
    worst = std::max(worst, (new_s.Reconstruct(reexpressed->Eval(phase)) - old_s.Reconstruct(old_m.Eval(phase)))
                                .cwiseAbs().maxCoeff());
  }
  std::printf("constructed containing span: re-expressed curve differs by %.3g (normalised, max)\n", worst);
  EXPECT_LT(worst, 1e-12);
  // A subspace that does not hold the old curve: the re-expression is its projection.
  Subspace smaller = old_s;
  smaller.basis = old_s.basis.leftCols(1);
  const Eigen::MatrixXd projected = ReexpressControlPoints(old_s, smaller, old_m.control_points());
  EXPECT_LT((projected - old_m.control_points().topRows(1)).norm(), 1e-12);

  // Through the update: training frames in an exact 2-D affine subspace of
  // R^8, new frames on the old model's own curve from phase 0.3. The new span
  // is the old one, so C' is exact, and the re-fit recovers the old curve and
  // the phase offset.
  const int d = 8;
  Eigen::MatrixXd random_e(d, 2);
  for (Eigen::Index i = 0; i < random_e.size(); ++i) random_e(i) = normal(rng);
  const Eigen::MatrixXd e = Eigen::HouseholderQR<Eigen::MatrixXd>(random_e).householderQ() *
                            Eigen::MatrixXd::Identity(d, 2);
  Eigen::VectorXd mu(d);
  for (Eigen::Index i = 0; i < d; ++i) mu(i) = 0.1 * normal(rng);
  Eigen::MatrixXd training(d, 1000);
  for (int j = 0; j < 1000; ++j) {
    const double p = 2 * M_PI * j * kDt / 2.0;
    training.col(j) = mu + e * Eigen::Vector2d(0.1 * std::sin(p), 0.04 * std::cos(2 * p));
  }
  Learner flat = Learn(training);
  ASSERT_EQ(flat.model.subspace.k(), 2);
  ASSERT_EQ(flat.pca.rank(), 2);
  const double period = flat.model.manifold.period();
  const Eigen::VectorXd times = Times(50.0, 600);
  Eigen::MatrixXd frames(d, times.size());
  for (Eigen::Index j = 0; j < times.size(); ++j)
    frames.col(j) = flat.model.subspace.Reconstruct(flat.model.manifold.Eval(0.3 + (times(j) - times(0)) / period));
  ModelUpdateReport report;
  auto updated = UpdateAppearanceModel(flat.model, &flat.pca, frames, times, kDt, ModelUpdateOptions{}, &report);
  ASSERT_TRUE(updated.ok()) << updated.status().ToString();
  Print("frames in the old span", report);
  EXPECT_EQ(report.new_k, 2);
  EXPECT_LT(report.max_principal_angle_rad, 1e-12);
  const Eigen::MatrixXd c_prime =
      ReexpressControlPoints(flat.model.subspace, updated->subspace, flat.model.manifold.control_points());
  auto prior_curve = Manifold::FromControlPoints(c_prime, period);
  ASSERT_TRUE(prior_curve.ok());
  double worst_prior = 0, worst_fit = 0;
  const double scale = (flat.model.subspace.Reconstruct(flat.model.manifold.Eval(0.25)) -
                        flat.model.subspace.Reconstruct(flat.model.manifold.Eval(0.75))).norm();
  for (int s = 0; s < 1000; ++s) {
    const double phase = s / 1000.0;
    const Eigen::VectorXd old_curve = flat.model.subspace.Reconstruct(flat.model.manifold.Eval(phase));
    worst_prior = std::max(worst_prior,
                           (updated->subspace.Reconstruct(prior_curve->Eval(phase)) - old_curve).cwiseAbs().maxCoeff());
    worst_fit = std::max(worst_fit, (updated->subspace.Reconstruct(updated->manifold.Eval(phase)) - old_curve).norm());
  }
  std::printf("update in the old span: C' reconstructs the old curve to %.3g; re-fit curve within %.3g of it "
              "(relative to the sway %.3g); phase offset %.6f (true 0.3), period %.6f -> %.6f\n",
              worst_prior, worst_fit / scale, scale, report.phase_offset, report.old_period_s, report.new_period_s);
  EXPECT_LT(worst_prior, 1e-12);
  EXPECT_LT(worst_fit, 1e-3 * scale);
  EXPECT_NEAR(report.phase_offset, 0.3, 1e-4);
  EXPECT_NEAR(report.new_period_s, period, 1e-4 * period);
}

// (e) Every rejected update leaves the learner's PCA (and the model) as they were.
TEST(ModelUpdateTest, ErrorsLeaveThePcaAndTheModelUntouched) {
  const auto motion = Motion(LargerAndSlower());
  Learner learner = Learn(Appearances(*motion, Times(0, 1000)));
  const IncrementalPca before = learner.pca;
  const AppearanceModel model_before = learner.model;
  const Eigen::VectorXd times = Times(11.0, 600);
  const Eigen::MatrixXd frames = Appearances(*motion, times);

  struct Case {
    const char* name;
    Eigen::MatrixXd frames;
    Eigen::VectorXd times;
    double dt;
    ModelUpdateOptions options;
    const char* expect;  // in the message
  };
  std::vector<Case> cases;
  cases.push_back({"wrong dimension", frames.topRows(6), times, kDt, {}, "rows"});
  cases.push_back({"size mismatch", frames, times.head(599), kDt, {}, "599 times for 600 frames"});
  cases.push_back({"too few frames", frames.leftCols(9), times.head(9), kDt, {}, "too few"});
  Eigen::VectorXd backwards = times;
  backwards(300) = backwards(299);
  cases.push_back({"times not increasing", frames, backwards, kDt, {}, "times must increase"});
  Eigen::VectorXd nan_time = times;
  nan_time(5) = std::nan("");
  cases.push_back({"non-finite time", frames, nan_time, kDt, {}, "not finite"});
  // Found by update_request_fuzz: one frame 10^8 periods after the others had the period
  // estimate resample 10^8 columns (gigabytes, minutes).
  Eigen::VectorXd spread = times;
  spread(599) = times(598) + 1e8 * kDt;
  cases.push_back({"times spread beyond the frames", frames, spread, kDt, {}, "frame periods for 600 frames (at most 16"});
  Eigen::MatrixXd nan_frames = frames;
  nan_frames(3, 100) = std::nan("");
  cases.push_back({"non-finite appearance", nan_frames, times, kDt, {}, "appearances"});
  ModelUpdateOptions knots;
  knots.manifold.knots = 30;
  cases.push_back({"knots mismatch", frames, times, kDt, knots, "knots = 30"});
  ModelUpdateOptions forgetting;
  forgetting.pca.forgetting = 1.5;
  cases.push_back({"bad forgetting", frames, times, kDt, forgetting, "forgetting"});
  ModelUpdateOptions theta;
  theta.rank.theta = 0;
  cases.push_back({"bad theta", frames, times, kDt, theta, "theta"});
  ModelUpdateOptions prior;
  prior.prior_weight = -1;
  cases.push_back({"bad prior weight", frames, times, kDt, prior, "prior_weight"});
  cases.push_back({"bad dt", frames, times, 0.0, {}, "dt"});
  // Late failure, after the PCA copy was updated: a still object has no period.
  const Eigen::MatrixXd still = frames.col(0).replicate(1, 600);
  cases.push_back({"no period in the frames", still, times, kDt, {}, "period"});

  for (const Case& c : cases) {
    ModelUpdateReport report;
    report.frames = -7;
    auto updated = UpdateAppearanceModel(learner.model, &learner.pca, c.frames, c.times, c.dt, c.options, &report);
    ASSERT_FALSE(updated.ok()) << c.name;
    EXPECT_NE(updated.status().message().find(c.expect), std::string::npos)
        << c.name << ": " << updated.status().message();
    EXPECT_TRUE(SameState(learner.pca, before)) << c.name;
    EXPECT_EQ(report.frames, -7) << c.name << ": the report is written only on success";
    std::printf("rejected (%s): %s\n", c.name, updated.status().ToString().c_str());
  }
  auto no_pca = UpdateAppearanceModel(learner.model, nullptr, frames, times, kDt, {});
  EXPECT_FALSE(no_pca.ok());
  IncrementalPca empty(learner.pca.dim());
  auto unused = UpdateAppearanceModel(learner.model, &empty, frames, times, kDt, {});
  EXPECT_FALSE(unused.ok());
  EXPECT_EQ(empty.count(), 0);
  // The model is taken by const reference; check nothing aliased into it.
  EXPECT_EQ(learner.model.subspace.basis, model_before.subspace.basis);
  EXPECT_EQ(learner.model.manifold.control_points(), model_before.manifold.control_points());
  // And a good update still goes through afterwards, committing the PCA.
  auto good = UpdateAppearanceModel(learner.model, &learner.pca, frames, times, kDt, {});
  ASSERT_TRUE(good.ok()) << good.status().ToString();
  EXPECT_FALSE(SameState(learner.pca, before));
  EXPECT_EQ(learner.pca.options().forgetting, ModelUpdateOptions{}.pca.forgetting);
}

// A short burst (under min_periods) keeps the old period; the old curve fills
// the phases the burst does not cover (without the prior the smoothing alone
// would bridge them).
TEST(ModelUpdateTest, ShortBurstKeepsThePeriodAndTheUncoveredPhases) {
  const auto motion = Motion(MotionChange{});
  const Learner learner = Learn(Appearances(*motion, Times(0, 1000)));
  const Eigen::VectorXd times = Times(10.0, 80);  // 0.8 s: 40 % of a period
  const Eigen::MatrixXd frames = Appearances(*motion, times);
  const double before = PredictionRmsPx(learner.model, *motion, 16.0, 1000);
  double with_prior = 0, without_prior = 0;
  for (double weight : {ModelUpdateOptions{}.prior_weight, 0.0}) {
    IncrementalPca pca = learner.pca;
    ModelUpdateOptions options;
    options.prior_weight = weight;
    ModelUpdateReport report;
    auto updated = UpdateAppearanceModel(learner.model, &pca, frames, times, kDt, options, &report);
    ASSERT_TRUE(updated.ok()) << updated.status().ToString();
    Print(weight > 0 ? "short burst" : "short burst, no prior", report);
    EXPECT_FALSE(report.period_reestimated);
    EXPECT_EQ(report.new_period_s, report.old_period_s);
    EXPECT_LT(std::abs(WrapPhaseDelta(report.phase_offset - 10.0 / report.old_period_s)), 2e-3);
    (weight > 0 ? with_prior : without_prior) = PredictionRmsPx(*updated, *motion, 16.0, 1000);
  }
  std::printf("short burst: one-frame prediction RMS %.5f px before, %.5f px after (%.4f px without the prior)\n",
              before, with_prior, without_prior);
  // The burst's 40 % of a period, weighted 1:1 against the past (f = 0.5),
  // tilts the subspace a little (~8 mrad), which costs a few hundredths of a
  // pixel where the old curve is only projected; the prior keeps the rest.
  EXPECT_LT(with_prior, 0.05);
  EXPECT_GT(without_prior, 20 * with_prior);
}

TEST(ModelUpdateTest, PrincipalAnglesOfKnownSubspaces) {
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(4, 2), b = Eigen::MatrixXd::Zero(4, 1);
  a(0, 0) = 1;
  a(1, 1) = 1;
  const double angle = 1e-9;
  b(0, 0) = std::cos(angle);
  b(2, 0) = std::sin(angle);
  const Eigen::VectorXd angles = PrincipalAngles(a, b);
  ASSERT_EQ(angles.size(), 1);
  EXPECT_NEAR(angles(0), angle, 1e-20);  // the sine keeps tiny angles exact
  Eigen::MatrixXd c = Eigen::MatrixXd::Zero(4, 2);
  c(0, 0) = 1;
  c(3, 1) = 1;
  const Eigen::VectorXd ac = PrincipalAngles(a, c);
  ASSERT_EQ(ac.size(), 2);
  EXPECT_NEAR(ac(0), 0, 1e-15);
  EXPECT_NEAR(ac(1), M_PI / 2, 1e-15);
}

}  // namespace
}  // namespace nrmc
