// The one model check (core/appearance_model.h: CheckModelHeader,
// ValidateModel; docs/design.md, "Model checks"), used by the model store, the
// DDS conversion and the learner's commit: a learned model passes, and each
// bound is tried just inside (accepted) and just outside (refused, with a
// message naming the field).
#include <cmath>
#include <limits>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "core/appearance_model.h"
#include "core/camera.h"

namespace nrmc {
namespace {

constexpr double kDt = 0.01;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr uint64_t kFrames = 400;

// 8-dim appearances: a circle of radius 0.05 in dims 0, 1 (period 1 s) and
// tiny noise; 400 frames at dt = 0.01.
const AppearanceModel& Learned() {
  static const AppearanceModel* model = [] {
    std::mt19937 rng(7);
    std::normal_distribution<double> noise(0.0, 1e-6);
    Eigen::MatrixXd a(8, kFrames);
    for (uint64_t j = 0; j < kFrames; ++j) {
      const double phi = 2 * M_PI * static_cast<double>(j) * kDt;
      for (int i = 0; i < 8; ++i) a(i, j) = 0.1 * i + noise(rng);
      a(0, j) += 0.05 * std::cos(phi);
      a(1, j) += 0.05 * std::sin(phi);
    }
    auto m = LearnAppearanceModel(a, kDt, LearnOptions{});
    EXPECT_TRUE(m.ok()) << m.status().ToString();
    return new AppearanceModel(std::move(m).value());
  }();
  return *model;
}

ModelHeader Header() { return {kFrames, kDt, MakePose({0.1, -0.2, 0.3}, {0.0, 0.05, 1.2})}; }

// Fields that pass: D 8, k 2, 40 knots, 8 eigenvalues, learned from 400 frames.
ModelFields Fields() { return {8, 2, 40, 8, 0.99, 1.0, 0.001}; }

std::string Check(const ModelFields& f, const ModelHeader& h = Header()) {
  const Status st = CheckModelHeader(f, h, "model v3");
  return st.ok() ? "ok" : st.message();
}

template <typename Edit>
std::string Field(Edit edit) {
  ModelFields f = Fields();
  edit(&f);
  return Check(f);
}

template <typename Edit>
std::string Head(Edit edit) {
  ModelHeader h = Header();
  edit(&h);
  return Check(Fields(), h);
}

template <typename Edit>
std::string Model(Edit edit) {
  AppearanceModel m = Learned();
  edit(&m);
  const Status st = ValidateModel(m, Header(), "model v3");
  return st.ok() ? "ok" : st.message();
}

TEST(ModelCheckTest, ALearnedModelPasses) {
  ASSERT_EQ(Learned().subspace.dim(), 8);
  ASSERT_EQ(Learned().subspace.k(), 2);
  ASSERT_EQ(Learned().manifold.knots(), 40);
  EXPECT_EQ(Check(FieldsOf(Learned())), "ok");
  EXPECT_TRUE(ValidateModel(Learned(), Header(), "model v3").ok());
}

TEST(ModelCheckTest, DimensionIsEvenAndBounded) {
  EXPECT_EQ(Field([](ModelFields* f) { f->dim = 6; f->k = 2; f->eigenvalues = 6; }), "ok");
  EXPECT_EQ(Field([](ModelFields* f) { f->dim = 4; f->eigenvalues = 4; }),
            "model v3: dim 4 is not an even number in [6, 2000000] (2 per point, at least 3 points)");
  EXPECT_EQ(Field([](ModelFields* f) { f->dim = 7; }).find("model v3: dim 7 is not an even number"), 0u);
  const ModelHeader many{100000000, kDt, Pose::Identity()};
  EXPECT_EQ(Check({kMaxModelDim, 1, 40, 1, 0.99, 1.0, 0}, many), "ok");
  EXPECT_EQ(Check({kMaxModelDim + 2, 1, 40, 1, 0.99, 1.0, 0}, many).find("model v3: dim 2000002 is not"), 0u);
}

TEST(ModelCheckTest, KIsWithinTheDimensionAndTheEigenvalues) {
  EXPECT_EQ(Field([](ModelFields* f) { f->k = 8; }), "ok");
  EXPECT_EQ(Field([](ModelFields* f) { f->k = 9; }), "model v3: k 9 is not in [1, dim = 8]");
  EXPECT_EQ(Field([](ModelFields* f) { f->k = 0; }), "model v3: k 0 is not in [1, dim = 8]");
  EXPECT_EQ(Field([](ModelFields* f) { f->eigenvalues = 2; }), "ok");
  EXPECT_EQ(Field([](ModelFields* f) { f->eigenvalues = 1; }),
            "model v3: eigenvalues has 1 values, expected k = 2 to min(dim, learned_frames) = 8");
  EXPECT_EQ(Field([](ModelFields* f) { f->eigenvalues = 9; }),
            "model v3: eigenvalues has 9 values, expected k = 2 to min(dim, learned_frames) = 8");
  // Fewer frames than D: at most that many eigenvalues.
  ModelHeader few = Header();
  few.learned_frames = 100;
  EXPECT_EQ(Check({200, 2, 40, 100, 0.99, 0.5, 0}, few), "ok");
  EXPECT_EQ(Check({200, 2, 40, 101, 0.99, 0.5, 0}, few),
            "model v3: eigenvalues has 101 values, expected k = 2 to min(dim, learned_frames) = 100");
}

// The probe's degenerate model had 100 000 knots (it stalled the predictor for seconds).
TEST(ModelCheckTest, KnotsAreWhatTheLearnerCanFit) {
  EXPECT_EQ(Field([](ModelFields* f) { f->knots = 4; }), "ok");
  EXPECT_EQ(Field([](ModelFields* f) { f->knots = 3; }), "model v3: knots 3 is not in [4, 10000]");
  const ModelHeader many{20000, kDt, Pose::Identity()};
  EXPECT_EQ(Check({8, 2, 10000, 8, 0.99, 1.0, 0}, many), "ok");
  EXPECT_EQ(Check({8, 2, 10001, 8, 0.99, 1.0, 0}, many), "model v3: knots 10001 is not in [4, 10000]");
  EXPECT_EQ(Check({8, 2, 100000, 8, 0.99, 1.0, 0}, {200000, kDt, Pose::Identity()}),
            "model v3: knots 100000 is not in [4, 10000]");
  // Two frames per knot.
  EXPECT_EQ(Field([](ModelFields* f) { f->knots = 200; }), "ok");
  EXPECT_EQ(Field([](ModelFields* f) { f->knots = 201; }),
            "model v3: knots 201 needs learned_frames >= 2 x knots (2 frames per knot), got 400");
}

TEST(ModelCheckTest, SizesWhoseProductIsTooLargeAreRefused) {
  const ModelHeader many{1u << 22, kDt, Pose::Identity()};
  EXPECT_EQ(Check({1 << 20, 64, 40, 64, 0.99, 1.0, 0}, many), "ok");  // D x k = 2^26
  EXPECT_EQ(Check({1 << 20, 65, 40, 65, 0.99, 1.0, 0}, many), "model v3: dim 1048576 x k 65 x knots 40 is too large");
}

TEST(ModelCheckTest, ScalarsAreInRange) {
  EXPECT_EQ(Field([](ModelFields* f) { f->theta = 1; }), "ok");
  EXPECT_EQ(Field([](ModelFields* f) { f->theta = std::nextafter(1.0, 2.0); }),
            "model v3: theta = 1.0000000000000002 is not in (0, 1]");
  EXPECT_EQ(Field([](ModelFields* f) { f->theta = 0; }), "model v3: theta = 0 is not in (0, 1]");
  EXPECT_EQ(Field([](ModelFields* f) { f->theta = kNaN; }), "model v3: theta = nan is not in (0, 1]");
  EXPECT_EQ(Field([](ModelFields* f) { f->fit_rms = 0; }), "ok");
  EXPECT_EQ(Field([](ModelFields* f) { f->fit_rms = -1e-300; }), "model v3: fit_rms = -1e-300 is not finite and >= 0");
  EXPECT_EQ(Field([](ModelFields* f) { f->fit_rms = INFINITY; }), "model v3: fit_rms = inf is not finite and >= 0");
  EXPECT_EQ(Head([](ModelHeader* h) { h->dt = 0; }), "model v3: dt = 0 is not finite and > 0");
  EXPECT_EQ(Head([](ModelHeader* h) { h->dt = kNaN; }), "model v3: dt = nan is not finite and > 0");
  EXPECT_EQ(Head([](ModelHeader* h) { h->dt = INFINITY; }), "model v3: dt = inf is not finite and > 0");
}

// The period: sampled at least twice (>= 2 dt) and estimated within the frames (<= M dt).
TEST(ModelCheckTest, PeriodIsWithinTheFrames) {
  EXPECT_EQ(Field([](ModelFields* f) { f->period_s = 2 * kDt; }), "ok");
  const std::string short_period = Field([](ModelFields* f) { f->period_s = std::nextafter(2 * kDt, 0.0); });
  EXPECT_EQ(short_period.find("model v3: period_s = 0.0199"), 0u) << short_period;
  EXPECT_NE(short_period.find("is not in [2 dt, learned_frames x dt] = [0.02, 4]"), std::string::npos) << short_period;
  EXPECT_EQ(Field([](ModelFields* f) { f->period_s = 400 * kDt; }), "ok");
  EXPECT_EQ(Field([](ModelFields* f) { f->period_s = 4.000001; }),
            "model v3: period_s = 4.000001 is not in [2 dt, learned_frames x dt] = [0.02, 4]");
  EXPECT_EQ(Field([](ModelFields* f) { f->period_s = 0; }), "model v3: period_s = 0 is not finite and > 0");
  EXPECT_EQ(Field([](ModelFields* f) { f->period_s = kNaN; }), "model v3: period_s = nan is not finite and > 0");
}

TEST(ModelCheckTest, ReferencePoseIsARotation) {
  EXPECT_EQ(Head([](ModelHeader* h) { h->reference_pose.linear()(0, 0) *= 1 + 4e-7; }), "ok");
  EXPECT_EQ(Head([](ModelHeader* h) { h->reference_pose.linear()(0, 0) *= 1 + 1e-6; })
                .find("model v3: reference_pose.rotation is not a rotation matrix (||R^T R - I||_F = "),
            0u);
  EXPECT_EQ(Head([](ModelHeader* h) { h->reference_pose.linear() *= -1; })
                .find("model v3: reference_pose.rotation is not a rotation matrix"),
            0u);
  EXPECT_EQ(Head([](ModelHeader* h) { h->reference_pose.linear()(1, 2) = kNaN; }),
            "model v3: reference_pose.rotation is not finite");
  EXPECT_EQ(Head([](ModelHeader* h) { h->reference_pose.translation()(2) = INFINITY; }),
            "model v3: reference_pose.translation is not finite");
}

TEST(ModelCheckTest, ArraysAreFiniteOrthonormalAndDescending) {
  EXPECT_EQ(Model([](AppearanceModel* m) { m->subspace.basis.col(0) *= 1 + 4e-9; }), "ok");
  EXPECT_EQ(Model([](AppearanceModel* m) { m->subspace.basis.col(0) *= 1 + 1e-8; })
                .find("model v3: basis is not orthonormal (||B^T B - I||_F = "),
            0u);
  EXPECT_EQ(Model([](AppearanceModel* m) { m->subspace.mean(5) = kNaN; }), "model v3: mean[5] is not finite");
  EXPECT_EQ(Model([](AppearanceModel* m) { m->subspace.basis(3) = INFINITY; }), "model v3: basis[3] is not finite");
  EXPECT_EQ(Model([](AppearanceModel* m) { m->subspace.eigenvalues(7) = 0; }), "ok");
  EXPECT_EQ(Model([](AppearanceModel* m) { m->subspace.eigenvalues(7) = -1e-300; }),
            "model v3: eigenvalues[7] = -1e-300 is negative");
  EXPECT_EQ(Model([](AppearanceModel* m) {
              auto& e = m->subspace.eigenvalues;
              e(2) = e(1);  // equal is still descending
            }),
            "ok");
  EXPECT_EQ(Model([](AppearanceModel* m) {
              auto& e = m->subspace.eigenvalues;
              e(2) = std::nextafter(e(1), INFINITY);
            }),
            "model v3: eigenvalues are not descending at index 2");
}

}  // namespace
}  // namespace nrmc
