// runtime/messages: IDL <-> core conversions. A model must survive the
// message bit for bit, and every hostile sample must be rejected with an
// error that names what is wrong.
#include "runtime/messages.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/appearance_model.h"
#include "core/camera.h"

namespace nrmc::runtime {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Expects `status` to be an error whose message contains `needle`.
#define EXPECT_ERROR_NAMES(status_expr, needle)                                              \
  do {                                                                                       \
    const ::nrmc::Status st_ = (status_expr);                                                \
    EXPECT_FALSE(st_.ok()) << "accepted, expected an error naming '" << (needle) << "'";     \
    EXPECT_NE(st_.message().find(needle), std::string::npos)                                 \
        << "message '" << st_.message() << "' does not name '" << (needle) << "'";          \
  } while (0)

// 8-dim appearances: a mean plus a circle of radius 0.05 in dims 0, 1 (period
// 1 s), tiny noise everywhere; 400 frames at dt = 0.01.
constexpr double kDt = 0.01;
Eigen::MatrixXd PeriodicAppearances() {
  constexpr int kDim = 8, kFrames = 400;
  Eigen::VectorXd mean(kDim);
  mean << 0.1, -0.2, 0.3, -0.05, 0.15, 0.25, -0.3, 0.05;
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 1e-6);
  Eigen::MatrixXd a(kDim, kFrames);
  for (int j = 0; j < kFrames; ++j) {
    const double phi = 2 * M_PI * j * kDt;  // period 1 s
    a.col(j) = mean;
    a(0, j) += 0.05 * std::cos(phi);
    a(1, j) += 0.05 * std::sin(phi);
    for (int i = 0; i < kDim; ++i) a(i, j) += noise(rng);
  }
  return a;
}

AppearanceModel LearnTestModel() {
  auto model = LearnAppearanceModel(PeriodicAppearances(), kDt, LearnOptions{});
  EXPECT_TRUE(model.ok()) << model.status().message();
  return std::move(model).value();
}

// An editable copy of a model message: owns its sequence buffers (the
// message borrows them), so a test can change sizes and values freely.
struct EditableModelMsg {
  explicit EditableModelMsg(const nrmc_model_AppearanceModel& src)
      : m(src),
        mean(src.mean._buffer, src.mean._buffer + src.mean._length),
        basis(src.basis._buffer, src.basis._buffer + src.basis._length),
        eigenvalues(src.eigenvalues._buffer, src.eigenvalues._buffer + src.eigenvalues._length),
        control(src.control_points._buffer, src.control_points._buffer + src.control_points._length) {
    Rebind();
  }
  EditableModelMsg(const EditableModelMsg&) = delete;
  EditableModelMsg& operator=(const EditableModelMsg&) = delete;
  // Points the sequences at the (possibly resized) vectors again.
  void Rebind() {
    Borrow(&m.mean, mean);
    Borrow(&m.basis, basis);
    Borrow(&m.eigenvalues, eigenvalues);
    Borrow(&m.control_points, control);
  }
  Status Parse() {
    Rebind();
    return FromMsg(m).status();
  }
  nrmc_model_AppearanceModel m;
  std::vector<double> mean, basis, eigenvalues, control;
};

class ModelMsgTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { model_ = new AppearanceModel(LearnTestModel()); }
  static void TearDownTestSuite() {
    delete model_;
    model_ = nullptr;
  }
  static const AppearanceModel& model() { return *model_; }
  ModelMsgTest() : msg_(model(), 3, 400, kDt, MakePose({0.1, -0.2, 0.3}, {0.0, 0.05, 1.2})) {}
  ModelMsg msg_;

 private:
  static AppearanceModel* model_;
};
AppearanceModel* ModelMsgTest::model_ = nullptr;

TEST_F(ModelMsgTest, TestModelIsTwoDimensional) {
  // The hostile cases below rely on a k = 2 model of dimension 8.
  EXPECT_EQ(model().subspace.dim(), 8);
  EXPECT_EQ(model().subspace.k(), 2);
  EXPECT_NEAR(model().manifold.period(), 1.0, 0.02);
  EXPECT_EQ(model().manifold.knots(), ManifoldOptions{}.knots);
}

// A two-rhythm model crosses DDS whole (docs/design.md, "Two rhythms"); a
// torus of hostile size is refused before anything is copied.
TEST(TwoRhythmModelMsgTest, TorusRoundTripsAndHostileSizesAreRefused) {
  AppearanceModel model = LearnTestModel();
  auto torus = TorusManifold::FromControlPoints(Eigen::MatrixXd::Constant(model.subspace.k(), 20 * 8, 0.25), 20,
                                                0.8, 3.9, 0.001);
  ASSERT_TRUE(torus.ok()) << torus.status().ToString();
  model.torus.emplace(*torus);
  const ModelMsg msg(model, 1, 400, kDt, Pose::Identity());
  auto back = FromMsg(msg.msg());
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ASSERT_TRUE(back->torus.has_value());
  EXPECT_EQ(back->torus->control_points(), model.torus->control_points());
  EXPECT_EQ(back->torus->knots_slow(), 8);
  EXPECT_EQ(back->torus->period_slow(), 3.9);
  nrmc_model_AppearanceModel hostile = msg.msg();
  hostile.torus_knots_slow = 1 << 20;
  EXPECT_ERROR_NAMES(FromMsg(hostile).status(), "torus_knots_slow");
  hostile = msg.msg();
  hostile.torus_control_points._length -= 1;
  EXPECT_ERROR_NAMES(FromMsg(hostile).status(), "torus control points");
  hostile = msg.msg();
  hostile.torus_period_slow_s = std::numeric_limits<double>::quiet_NaN();
  EXPECT_ERROR_NAMES(FromMsg(hostile).status(), "torus_period_slow_s");
}

TEST_F(ModelMsgTest, HeaderFieldsAreFilled) {
  const nrmc_model_AppearanceModel& m = msg_.msg();
  EXPECT_EQ(m.version, 3u);
  EXPECT_EQ(m.learned_frames, 400u);
  EXPECT_EQ(m.dt, kDt);
  EXPECT_EQ(m.dim, 8);
  EXPECT_EQ(m.k, 2);
  EXPECT_EQ(m.knots, model().manifold.knots());
  EXPECT_EQ(m.mean._length, 8u);
  EXPECT_EQ(m.basis._length, 16u);
  EXPECT_EQ(m.eigenvalues._length, static_cast<uint32_t>(model().subspace.eigenvalues.size()));
  EXPECT_EQ(m.control_points._length, static_cast<uint32_t>(2 * model().manifold.knots()));
  EXPECT_FALSE(m.mean._release);
  EXPECT_GT(m.created_ns, 0);
  auto pose = FromMsg(m.reference_pose);
  ASSERT_TRUE(pose.ok()) << pose.status().message();
  EXPECT_TRUE(pose->isApprox(MakePose({0.1, -0.2, 0.3}, {0.0, 0.05, 1.2}), 1e-15));
}

TEST_F(ModelMsgTest, RoundTripIsBitIdentical) {
  auto back = FromMsg(msg_.msg());
  ASSERT_TRUE(back.ok()) << back.status().message();
  const AppearanceModel& a = model();
  const AppearanceModel& b = *back;
  ASSERT_EQ(b.subspace.mean.size(), a.subspace.mean.size());
  EXPECT_TRUE(b.subspace.mean == a.subspace.mean);
  ASSERT_EQ(b.subspace.basis.rows(), a.subspace.basis.rows());
  ASSERT_EQ(b.subspace.basis.cols(), a.subspace.basis.cols());
  EXPECT_TRUE(b.subspace.basis == a.subspace.basis);
  ASSERT_EQ(b.subspace.eigenvalues.size(), a.subspace.eigenvalues.size());
  EXPECT_TRUE(b.subspace.eigenvalues == a.subspace.eigenvalues);
  EXPECT_EQ(b.subspace.theta, a.subspace.theta);
  ASSERT_EQ(b.manifold.control_points().rows(), a.manifold.control_points().rows());
  ASSERT_EQ(b.manifold.control_points().cols(), a.manifold.control_points().cols());
  EXPECT_TRUE(b.manifold.control_points() == a.manifold.control_points());
  EXPECT_EQ(b.manifold.period(), a.manifold.period());
  EXPECT_EQ(b.manifold.fit_rms(), a.manifold.fit_rms());
  for (double phase : {0.0, 0.013, 0.25, 0.5, 0.6180339887, 0.75, 0.999}) {
    const Eigen::VectorXd ea = a.manifold.Eval(phase), eb = b.manifold.Eval(phase);
    EXPECT_TRUE(ea == eb) << "phase " << phase;
    EXPECT_TRUE(a.subspace.Reconstruct(ea) == b.subspace.Reconstruct(eb)) << "phase " << phase;
  }
}

TEST_F(ModelMsgTest, EditableCopyOfAValidMessageParses) {
  EditableModelMsg e(msg_.msg());
  EXPECT_TRUE(e.Parse().ok()) << e.Parse().message();
}

TEST_F(ModelMsgTest, RejectsBadDim) {
  {
    EditableModelMsg e(msg_.msg());
    e.m.dim = 7;
    EXPECT_ERROR_NAMES(e.Parse(), "dim 7");
  }
  {
    EditableModelMsg e(msg_.msg());
    e.m.dim = 0;
    EXPECT_ERROR_NAMES(e.Parse(), "dim 0");
  }
  {
    EditableModelMsg e(msg_.msg());
    e.m.dim = -4;
    EXPECT_ERROR_NAMES(e.Parse(), "dim -4");
  }
}

TEST_F(ModelMsgTest, RejectsBadK) {
  {
    EditableModelMsg e(msg_.msg());
    e.m.k = 9;  // > dim 8
    EXPECT_ERROR_NAMES(e.Parse(), "k 9");
  }
  {
    EditableModelMsg e(msg_.msg());
    e.m.k = 0;
    EXPECT_ERROR_NAMES(e.Parse(), "k 0");
  }
}

TEST_F(ModelMsgTest, RejectsWrongBasisLength) {
  EditableModelMsg e(msg_.msg());
  e.basis.pop_back();
  EXPECT_ERROR_NAMES(e.Parse(), "model basis: length 15, expected 16");
}

TEST_F(ModelMsgTest, RejectsWrongMeanLength) {
  {
    EditableModelMsg e(msg_.msg());
    e.mean.push_back(0.0);
    EXPECT_ERROR_NAMES(e.Parse(), "model mean: length 9, expected 8");
  }
  {
    // dim says 6 while the vectors hold 8.
    EditableModelMsg e(msg_.msg());
    e.m.dim = 6;
    e.eigenvalues.resize(6);  // at most dim of them
    EXPECT_ERROR_NAMES(e.Parse(), "model mean: length 8, expected 6");
  }
}

TEST_F(ModelMsgTest, RejectsNaNInBasis) {
  EditableModelMsg e(msg_.msg());
  e.basis[3] = kNaN;
  EXPECT_ERROR_NAMES(e.Parse(), "model basis[3] is not finite");
}

TEST_F(ModelMsgTest, RejectsNaNInMeanAndControlPoints) {
  {
    EditableModelMsg e(msg_.msg());
    e.mean[5] = std::numeric_limits<double>::infinity();
    EXPECT_ERROR_NAMES(e.Parse(), "model mean[5] is not finite");
  }
  {
    EditableModelMsg e(msg_.msg());
    e.control[7] = kNaN;
    EXPECT_ERROR_NAMES(e.Parse(), "model control points[7] is not finite");
  }
  {
    EditableModelMsg e(msg_.msg());
    e.eigenvalues[0] = kNaN;
    EXPECT_ERROR_NAMES(e.Parse(), "model eigenvalues[0] is not finite");
  }
}

TEST_F(ModelMsgTest, RejectsNonOrthonormalBasis) {
  {
    EditableModelMsg e(msg_.msg());
    for (int i = 0; i < 8; ++i) e.basis[i] *= 1.01;  // column 0 no longer unit length
    EXPECT_ERROR_NAMES(e.Parse(), "basis is not orthonormal");
  }
  {
    EditableModelMsg e(msg_.msg());
    for (int i = 0; i < 8; ++i) e.basis[8 + i] = e.basis[i];  // column 1 == column 0
    EXPECT_ERROR_NAMES(e.Parse(), "basis is not orthonormal");
  }
}

TEST_F(ModelMsgTest, RejectsTooFewKnots) {
  EditableModelMsg e(msg_.msg());
  e.m.knots = 3;
  e.control.resize(2 * 3);
  EXPECT_ERROR_NAMES(e.Parse(), "knots 3");
}

TEST_F(ModelMsgTest, RejectsWrongControlPointsLength) {
  EditableModelMsg e(msg_.msg());
  const size_t expected = e.control.size();
  e.control.resize(expected - 2);
  EXPECT_ERROR_NAMES(e.Parse(), "model control points: length " + std::to_string(expected - 2) + ", expected " +
                                    std::to_string(expected));
}

TEST_F(ModelMsgTest, RejectsBadPeriod) {
  for (double period : {0.0, -1.0, kNaN, std::numeric_limits<double>::infinity()}) {
    SCOPED_TRACE("period " + std::to_string(period));
    EditableModelMsg e(msg_.msg());
    e.m.period_s = period;
    EXPECT_ERROR_NAMES(e.Parse(), "period");
  }
}

TEST_F(ModelMsgTest, RejectsThetaOutOfRange) {
  for (double theta : {0.0, -0.5, 1.0000001, 2.0, kNaN}) {
    SCOPED_TRACE("theta " + std::to_string(theta));
    EditableModelMsg e(msg_.msg());
    e.m.theta = theta;
    EXPECT_ERROR_NAMES(e.Parse(), "theta");
  }
  EditableModelMsg e(msg_.msg());
  e.m.theta = 1.0;  // the closed end of (0, 1]
  EXPECT_TRUE(e.Parse().ok()) << e.Parse().message();
}

TEST_F(ModelMsgTest, RejectsFewerEigenvaluesThanK) {
  EditableModelMsg e(msg_.msg());
  e.eigenvalues.resize(1);  // k = 2
  EXPECT_ERROR_NAMES(e.Parse(), "model v3: eigenvalues has 1 values, expected k = 2");
}

TEST_F(ModelMsgTest, RejectsBadFitRms) {
  EditableModelMsg e(msg_.msg());
  e.m.fit_rms = -1;
  EXPECT_ERROR_NAMES(e.Parse(), "fit_rms");
}

TEST_F(ModelMsgTest, RejectsMissingBuffer) {
  EditableModelMsg e(msg_.msg());
  e.Rebind();
  e.m.basis._buffer = nullptr;  // length 16, no storage
  EXPECT_ERROR_NAMES(FromMsg(e.m).status(), "model basis: no buffer");
}

// dim * k and k * knots must not wrap around the length checks (they once
// did in int32: the basis was then mapped as dim x k over a short buffer).
TEST_F(ModelMsgTest, RejectsSizesWhoseProductOverflows) {
  EditableModelMsg e(msg_.msg());
  e.m.dim = 65536;
  e.m.k = 32768;
  e.mean.assign(65536, 0.0);
  e.basis.assign(16, 0.0);
  e.eigenvalues.assign(32768, 1.0);
  e.m.knots = 4;
  e.control.assign(32768 * 4, 0.0);
  EXPECT_ERROR_NAMES(e.Parse(), "too large");
}

// The received model gets the store's checks (core/appearance_model.h,
// ValidateModel): these once passed the DDS conversion.
TEST_F(ModelMsgTest, GetsTheModelStoresChecks) {
  {
    // The probe's degenerate model: 100 000 knots (it stalled the predictor for seconds).
    EditableModelMsg e(msg_.msg());
    e.m.knots = 100000;
    e.m.learned_frames = 1000000;
    e.control.assign(2 * 100000, 0.0);
    EXPECT_ERROR_NAMES(e.Parse(), "model v3: knots 100000 is not in [4, 10000]");
  }
  {
    EditableModelMsg e(msg_.msg());
    e.eigenvalues[3] = e.eigenvalues[2] * 2 + 1e-3;
    EXPECT_ERROR_NAMES(e.Parse(), "model v3: eigenvalues are not descending at index 3");
  }
  {
    EditableModelMsg e(msg_.msg());
    e.eigenvalues.back() = -1e-12;
    EXPECT_ERROR_NAMES(e.Parse(), "is negative");
  }
  {
    EditableModelMsg e(msg_.msg());
    e.m.learned_frames = 79;  // 40 knots need 80
    EXPECT_ERROR_NAMES(e.Parse(), "model v3: knots 40 needs learned_frames >= 2 x knots (2 frames per knot), got 79");
  }
  {
    EditableModelMsg e(msg_.msg());
    e.m.dt = kNaN;
    EXPECT_ERROR_NAMES(e.Parse(), "model v3: dt = nan is not finite and > 0");
  }
  {
    EditableModelMsg e(msg_.msg());
    e.m.period_s = 400 * kDt * 1.01;  // longer than the frames it was learned from
    EXPECT_ERROR_NAMES(e.Parse(), "model v3: period_s = 4.04 is not in [2 dt, learned_frames x dt]");
  }
  {
    EditableModelMsg e(msg_.msg());
    e.m.reference_pose.rotation[0] = 1.5;
    EXPECT_ERROR_NAMES(e.Parse(), "model v3: reference_pose.rotation is not a rotation matrix");
  }
  {
    EditableModelMsg e(msg_.msg());
    e.m.reference_pose.translation[1] = kNaN;
    EXPECT_ERROR_NAMES(e.Parse(), "model v3: reference_pose.translation is not finite");
  }
  {
    EditableModelMsg e(msg_.msg());
    e.m.dim = 2000002;
    EXPECT_ERROR_NAMES(e.Parse(), "model v3: dim 2000002 is not an even number in [6, 2000000]");
  }
}

// ---------------------------------------------------------------- update service

TEST(UpdateRequestMsgTest, RoundTripAndRefusals) {
  Eigen::MatrixXd a = Eigen::MatrixXd::Constant(8, 3, 0.25);
  Eigen::VectorXd t(3);
  t << 1.0, 1.01, 1.02;
  UpdateRequestMsg good(a, t, 2, 3.5, "test");
  auto back = FromMsg(*good.msg());
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->base_version, 2u);
  EXPECT_EQ(back->appearances, a);
  EXPECT_EQ(back->times, t);
  EXPECT_EQ(back->error_px, 3.5);
  for (double error : {kNaN, std::numeric_limits<double>::infinity(), -1.0}) {
    UpdateRequestMsg bad(a, t, 2, error, "test");
    EXPECT_ERROR_NAMES(FromMsg(*bad.msg()).status(), "update request: error_px = ");
  }
  Eigen::MatrixXd small = Eigen::MatrixXd::Constant(4, 3, 0.25);
  UpdateRequestMsg two_points(small, t, 2, 1.0, "test");
  EXPECT_ERROR_NAMES(FromMsg(*two_points.msg()).status(), "update request: dim 4 is not an even number in [6, 2000000]");
}

TEST(UpdateReplyTest, CheckedAgainstTheRequestsBase) {
  nrmc_model_UpdateReply r{};
  r.ok = true;
  r.version = 3;
  r.k = 2;
  r.period_s = 1.5;
  r.elapsed_ms = 12;
  EXPECT_TRUE(CheckUpdateReply(r, 2).ok());
  EXPECT_ERROR_NAMES(CheckUpdateReply(r, 3), "update reply: version 3 is not above the request's base v3");
  r.k = 0;
  EXPECT_ERROR_NAMES(CheckUpdateReply(r, 2), "update reply: k 0 is not >= 1");
  r.k = 2;
  r.period_s = kNaN;
  EXPECT_ERROR_NAMES(CheckUpdateReply(r, 2), "update reply: period_s");
  r.period_s = 1.5;
  r.elapsed_ms = std::numeric_limits<double>::infinity();
  EXPECT_ERROR_NAMES(CheckUpdateReply(r, 2), "update reply: elapsed_ms is not finite");
  nrmc_model_UpdateReply refused{};
  EXPECT_ERROR_NAMES(CheckUpdateReply(refused, 2), "update reply: not ok and no error");
  char why[] = "dimension 6 does not match the model's 8";
  refused.error = why;
  EXPECT_TRUE(CheckUpdateReply(refused, 2).ok()) << "a refusal with its reason is a valid reply";
}

// ---------------------------------------------------------------- poses

TEST(PoseMsgTest, RoundTripIsExact) {
  const Pose T = MakePose({0.3, -0.7, 1.1}, {0.25, -1.5, 3.75});
  const nrmc_common_Pose m = ToMsg(T);
  // Row-major rotation.
  EXPECT_EQ(m.rotation[1], T.linear()(0, 1));
  EXPECT_EQ(m.rotation[3], T.linear()(1, 0));
  EXPECT_EQ(m.translation[2], 3.75);
  auto back = FromMsg(m);
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_TRUE(back->matrix() == T.matrix());
  auto identity = FromMsg(ToMsg(Pose::Identity()));
  ASSERT_TRUE(identity.ok());
  EXPECT_TRUE(identity->matrix() == Pose::Identity().matrix());
}

TEST(PoseMsgTest, RejectsNonOrthonormalRotation) {
  nrmc_common_Pose m = ToMsg(MakePose({0.3, -0.7, 1.1}, {0, 0, 1}));
  m.rotation[0] *= 1.01;
  EXPECT_ERROR_NAMES(FromMsg(m).status(), "not a rotation");
  nrmc_common_Pose scaled = ToMsg(Pose::Identity());
  for (double& r : scaled.rotation) r *= 2;
  EXPECT_ERROR_NAMES(FromMsg(scaled).status(), "not a rotation");
}

TEST(PoseMsgTest, RejectsReflection) {
  nrmc_common_Pose m = ToMsg(MakePose({0.3, -0.7, 1.1}, {0, 0, 1}));
  for (int c = 0; c < 3; ++c) m.rotation[6 + c] = -m.rotation[6 + c];  // orthonormal, det = -1
  EXPECT_ERROR_NAMES(FromMsg(m).status(), "not a rotation");
}

TEST(PoseMsgTest, RejectsNaN) {
  nrmc_common_Pose m = ToMsg(Pose::Identity());
  m.translation[1] = kNaN;
  EXPECT_ERROR_NAMES(FromMsg(m).status(), "non-finite");
  nrmc_common_Pose r = ToMsg(Pose::Identity());
  r.rotation[4] = kNaN;
  EXPECT_ERROR_NAMES(FromMsg(r).status(), "non-finite");
}

TEST(IntrinsicsMsgTest, RoundTripIsExact) {
  Intrinsics k;
  k.fx = 812.5;
  k.fy = 790.125;
  k.cx = 641.3;
  k.cy = 359.7;
  k.width = 1280;
  k.height = 720;
  const nrmc_common_Intrinsics m = ToMsg(k);
  auto back = FromMsg(m);
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->fx, k.fx);
  EXPECT_EQ(back->fy, k.fy);
  EXPECT_EQ(back->cx, k.cx);
  EXPECT_EQ(back->cy, k.cy);
  EXPECT_EQ(back->width, k.width);
  EXPECT_EQ(back->height, k.height);
}

TEST(IntrinsicsMsgTest, RejectsNonPositiveFocalLength) {
  Intrinsics k;
  for (double fx : {0.0, -800.0, kNaN}) {
    SCOPED_TRACE("fx " + std::to_string(fx));
    nrmc_common_Intrinsics m = ToMsg(k);
    m.fx = fx;
    EXPECT_ERROR_NAMES(FromMsg(m).status(), "focal length");
  }
  nrmc_common_Intrinsics m = ToMsg(k);
  m.width = 0;
  EXPECT_ERROR_NAMES(FromMsg(m).status(), "image size");
}

// ---------------------------------------------------------------- features

// A valid 4-point feature sample; owns the buffers its sequences borrow.
struct FeaturesFixture {
  FeaturesFixture() {
    points = {
        {0, 100.5, 200.25, true, true},
        {1, 110.0, 190.0, false, true},
        {2, 320.125, 240.5, true, true},
        {3, -5.0, 481.0, false, false},
    };
    depth = {1.0, 1.25, 0.75, 2.5};
    msg.camera_id = 0;
    msg.stamps.capture_ns = 1000;
    msg.stamps.tracker_out_ns = 2000;
    CameraFrame f;
    f.frame = 42;
    f.t = 0.42;
    f.phase = RunPhase::kCancelling;
    f.pose = MakePose({0.0, 0.1, 0.0}, {0.0, 0.0, 1.5});
    msg.state.frame = f.frame;
    msg.state.t = f.t;
    msg.state.phase = nrmc_common_PHASE_CANCELLING;
    msg.state.pose_jump = true;
    msg.state.pose = ToMsg(f.pose);
    msg.state.intrinsics = ToMsg(f.intrinsics);
    Rebind();
  }
  FeaturesFixture(const FeaturesFixture&) = delete;
  FeaturesFixture& operator=(const FeaturesFixture&) = delete;
  void Rebind() {
    Borrow(&msg.points, points);
    Borrow(&msg.state.depth, depth);
  }
  Result<FeatureFrame> Parse(int expected) {
    Rebind();
    return FromMsg(msg, expected);
  }
  nrmc_vision_Features msg{};
  std::vector<nrmc_vision_Feature> points;
  std::vector<double> depth;
};

TEST(FeaturesMsgTest, ParsesAValidSample) {
  FeaturesFixture fx;
  auto f = fx.Parse(4);
  ASSERT_TRUE(f.ok()) << f.status().message();
  ASSERT_EQ(f->px.cols(), 4);
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(f->px(0, i), fx.points[i].u) << i;
    EXPECT_EQ(f->px(1, i), fx.points[i].v) << i;
  }
  EXPECT_EQ(f->measured, (std::vector<bool>{true, false, true, false}));
  EXPECT_EQ(f->unmeasured, 2);
  EXPECT_FALSE(f->all_valid);  // point 3 is not valid
  EXPECT_EQ(f->stamps.capture_ns, 1000);
  EXPECT_EQ(f->stamps.tracker_out_ns, 2000);
  EXPECT_EQ(f->camera.frame, 42u);
  EXPECT_EQ(f->camera.t, 0.42);
  EXPECT_EQ(f->camera.phase, RunPhase::kCancelling);
  EXPECT_TRUE(f->camera.pose_jump);
  EXPECT_TRUE(f->camera.pose.matrix() == MakePose({0.0, 0.1, 0.0}, {0.0, 0.0, 1.5}).matrix());
  ASSERT_EQ(f->camera.depth.size(), 4);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(f->camera.depth[i], fx.depth[i]);

  // All valid when every point is; expected_points = 0 accepts any count.
  fx.points[3].valid = true;
  auto g = fx.Parse(0);
  ASSERT_TRUE(g.ok()) << g.status().message();
  EXPECT_TRUE(g->all_valid);
}

TEST(FeaturesMsgTest, RejectsWrongPointCount) {
  FeaturesFixture fx;
  EXPECT_ERROR_NAMES(fx.Parse(5).status(), "4 points, expected 5");
  fx.points.clear();
  EXPECT_ERROR_NAMES(fx.Parse(4).status(), "features: empty");
}

TEST(FeaturesMsgTest, RejectsIdsOutOfOrder) {
  FeaturesFixture fx;
  std::swap(fx.points[1].id, fx.points[2].id);
  EXPECT_ERROR_NAMES(fx.Parse(4).status(), "point 1 has id 2");
}

TEST(FeaturesMsgTest, RejectsNaNPixel) {
  FeaturesFixture fx;
  fx.points[2].u = kNaN;
  EXPECT_ERROR_NAMES(fx.Parse(4).status(), "point 2 is not finite");
  FeaturesFixture fy;
  fy.points[0].v = -std::numeric_limits<double>::infinity();
  EXPECT_ERROR_NAMES(fy.Parse(4).status(), "point 0 is not finite");
}

TEST(FeaturesMsgTest, RejectsDepthLengthMismatch) {
  FeaturesFixture fx;
  fx.depth.pop_back();
  EXPECT_ERROR_NAMES(fx.Parse(4).status(), "camera state depth: length 3, expected 4");
}

TEST(FeaturesMsgTest, RejectsNonPositiveDepth) {
  FeaturesFixture fx;
  fx.depth[1] = 0.0;
  EXPECT_ERROR_NAMES(fx.Parse(4).status(), "camera state depth[1] <= 0");
  FeaturesFixture fy;
  fy.depth[3] = -2.0;
  EXPECT_ERROR_NAMES(fy.Parse(4).status(), "camera state depth[3] <= 0");
  FeaturesFixture fz;
  fz.depth[2] = kNaN;
  EXPECT_ERROR_NAMES(fz.Parse(4).status(), "camera state depth[2] is not finite");
}

TEST(FeaturesMsgTest, RejectsNaNTime) {
  FeaturesFixture fx;
  fx.msg.state.t = kNaN;
  EXPECT_ERROR_NAMES(fx.Parse(4).status(), "t is not finite");
}

TEST(FeaturesMsgTest, RejectsUnknownPhase) {
  FeaturesFixture fx;
  const int32_t hostile = 17;  // as it arrives off the wire
  static_assert(sizeof(fx.msg.state.phase) == sizeof(hostile));
  std::memcpy(&fx.msg.state.phase, &hostile, sizeof(hostile));
  EXPECT_ERROR_NAMES(fx.Parse(4).status(), "unknown phase 17");
}

TEST(FeaturesMsgTest, RejectsBadCameraPose) {
  FeaturesFixture fx;
  fx.msg.state.pose.rotation[0] = 3.0;
  EXPECT_ERROR_NAMES(fx.Parse(4).status(), "pose");
  FeaturesFixture fy;
  fy.msg.state.intrinsics.fy = -1;
  EXPECT_ERROR_NAMES(fy.Parse(4).status(), "intrinsics");
}

// ---------------------------------------------------------------- sequences

TEST(FromSequenceTest, CopiesValues) {
  std::vector<double> v = {1.5, -2.0, 0.0, 1e300};
  dds_sequence_double s{};
  Borrow(&s, v);
  auto r = FromSequence(s, 4, "seq");
  ASSERT_TRUE(r.ok()) << r.status().message();
  ASSERT_EQ(r->size(), 4);
  for (int i = 0; i < 4; ++i) EXPECT_EQ((*r)[i], v[i]);
  auto any = FromSequence(s, -1, "seq");
  ASSERT_TRUE(any.ok());
  EXPECT_EQ(any->size(), 4);
  std::vector<double> empty;
  dds_sequence_double e{};
  Borrow(&e, empty);
  auto none = FromSequence(e, 0, "seq");
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(none->size(), 0);
  EXPECT_EQ(ToVector(*r), v);
}

TEST(FromSequenceTest, RejectsLengthMismatch) {
  std::vector<double> v = {1.0, 2.0, 3.0};
  dds_sequence_double s{};
  Borrow(&s, v);
  EXPECT_ERROR_NAMES(FromSequence(s, 4, "my field").status(), "my field: length 3, expected 4");
}

TEST(FromSequenceTest, NamesTheNonFiniteIndex) {
  std::vector<double> v = {1.0, 2.0, kNaN, 4.0};
  dds_sequence_double s{};
  Borrow(&s, v);
  EXPECT_ERROR_NAMES(FromSequence(s, 4, "my field").status(), "my field[2]");
  v[2] = 3.0;
  v[3] = std::numeric_limits<double>::infinity();
  EXPECT_ERROR_NAMES(FromSequence(s, -1, "my field").status(), "my field[3] is not finite");
}

}  // namespace
}  // namespace nrmc::runtime
