// Tests for ServoStage: the cancelling twist against the control law
// (feed-forward alone cancels exactly), frames waiting in order for their
// feed-forward, feedback alone when it does not come (counted), the
// actuation-delay correction, s_d at cancel_start or latched, holding, lost
// features, resends and the counters.
#include "core/stages/servo_stage.h"

#include <string>
#include <vector>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "core/camera.h"

namespace nrmc {
namespace {

const Intrinsics kK;

// Four points in the camera frame (not collinear, different depths), moved by `shift` (normalised).
FeatureFrame Features(uint64_t k, RunPhase phase, int64_t cancel_start, Eigen::Vector2d shift = {0, 0}) {
  Eigen::Matrix3Xd p(3, 4);
  p << -0.1, 0.1, 0.1, -0.1,  //
      -0.1, -0.1, 0.1, 0.12,  //
      1.0, 1.1, 0.9, 1.05;
  Eigen::Matrix2Xd xy = p.topRows<2>().array().rowwise() / p.row(2).array();
  xy.colwise() += shift;
  FeatureFrame f;
  f.camera.frame = k;
  f.camera.t = 0.01 * static_cast<double>(k);
  f.camera.phase = phase;
  f.camera.cancel_start = cancel_start;
  f.camera.intrinsics = kK;
  f.camera.depth = p.row(2).transpose();
  f.px = NormalizedToPixels(kK, xy);
  f.measured.assign(4, true);
  return f;
}

ServoStageOptions Options(ControlMode mode, int delay_frames = 0) {
  ServoStageOptions o;
  o.control.mode = mode;
  o.rate_hz = 100;
  o.delay_frames = delay_frames;
  return o;
}

Feedforward Usable(const Eigen::VectorXd& v) { return Feedforward{true, v, Eigen::VectorXd()}; }

TwistCommand Only(const Result<std::vector<TwistCommand>>& r) {
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  if (!r.ok() || r->size() != 1) {
    ADD_FAILURE() << "expected one twist, got " << (r.ok() ? r->size() : 0);
    return {};
  }
  return r->front();
}

void ExpectNone(const Result<std::vector<TwistCommand>>& r) {
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(r->empty()) << r->size() << " twists, the first for frame " << r->front().frame;
}

TEST(ServoStageTest, FeedforwardAloneCancelsTheObjectMotion) {
  ServoStage stage(Options(ControlMode::kPredictive));
  ASSERT_TRUE(stage.needs_feedforward());
  const FeatureFrame f = Features(7, RunPhase::kCancelling, 7);
  // The object moves the features as a camera twist -w would: s_obj' = -L w.
  Vector6d w;
  w << 0.02, -0.01, 0.03, 0.05, -0.04, 0.02;
  auto L = InteractionMatrix(f.Normalized(), f.camera.depth);
  ASSERT_TRUE(L.ok());
  const Eigen::VectorXd s_obj = -(*L) * w;
  ExpectNone(stage.OnFeatures(f));
  const TwistCommand c = Only(stage.OnFeedforward(7, Usable(s_obj)));
  EXPECT_EQ(c.frame, 7u);
  EXPECT_TRUE(c.cancelling);
  EXPECT_TRUE(c.feedforward_used);
  EXPECT_EQ(c.error_norm, 0);  // s = s_d: this frame is s_d
  // V = -L+ s_obj' = w, and the features do not move: L V + s_obj' = 0.
  EXPECT_LT((c.velocity - w).norm(), 1e-6) << c.velocity.transpose();
  EXPECT_LT(((*L) * c.velocity + s_obj).norm(), 1e-6);
  // Digit for digit the control law's twist.
  ControlInput in;
  in.xy = f.Normalized();
  in.xy_desired = in.xy;
  in.depth = f.camera.depth;
  in.feedforward = s_obj;
  auto law = ComputeTwist(in, Options(ControlMode::kPredictive).control);
  ASSERT_TRUE(law.ok());
  EXPECT_EQ(c.velocity, law->twist);
  EXPECT_EQ(c.note, "s_d captured at frame 7 (predictive)");
}

TEST(ServoStageTest, FramesWaitForTheirFeedforwardInOrder) {
  ServoStage stage(Options(ControlMode::kPredictive));
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(8);
  for (uint64_t k = 0; k < 3; ++k) ExpectNone(stage.OnFeatures(Features(k, RunPhase::kCancelling, 0)));
  EXPECT_EQ(stage.oldest_waiting(), 0);
  ExpectNone(stage.OnFeedforward(1, Usable(zero)));  // frame 0 still waits: so does 1
  EXPECT_EQ(stage.oldest_waiting(), 0);
  auto two = stage.OnFeedforward(0, Usable(zero));
  ASSERT_TRUE(two.ok());
  ASSERT_EQ(two->size(), 2u);
  EXPECT_EQ((*two)[0].frame, 0u);
  EXPECT_EQ((*two)[1].frame, 1u);
  EXPECT_EQ(stage.oldest_waiting(), 2);
  // A feed-forward for a frame already done is dropped, not kept for later.
  ExpectNone(stage.OnFeedforward(0, Usable(zero)));
  EXPECT_EQ(Only(stage.OnFeedforward(2, Usable(zero))).frame, 2u);
  EXPECT_FALSE(stage.oldest_waiting().has_value());
  // A feed-forward that comes before its features is used when they come.
  ExpectNone(stage.OnFeedforward(3, Usable(zero)));
  EXPECT_TRUE(Only(stage.OnFeatures(Features(3, RunPhase::kCancelling, 0))).feedforward_used);
}

TEST(ServoStageTest, WithoutFeedforwardIsFeedbackAloneAndCounted) {
  ServoStage stage(Options(ControlMode::kPredictive));
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(8);
  ExpectNone(stage.OnFeatures(Features(0, RunPhase::kCancelling, 0)));
  EXPECT_EQ(Only(stage.OnFeedforward(0, Usable(zero))).feedforward_skipped, 0u);
  const FeatureFrame f1 = Features(1, RunPhase::kCancelling, 0, {0.01, -0.005});
  ExpectNone(stage.OnFeatures(f1));
  ExpectNone(stage.OnFeatures(Features(2, RunPhase::kCancelling, 0)));
  ExpectNone(stage.OnFeedforward(2, Usable(zero)));
  // Give up on frame 1: feedback alone; frame 2 follows with its own.
  auto r = stage.ComputeWithoutFeedforward();
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r->size(), 2u);
  const TwistCommand& c = (*r)[0];
  EXPECT_EQ(c.frame, 1u);
  EXPECT_FALSE(c.feedforward_used);
  EXPECT_EQ(c.feedforward_skipped, 1u);
  EXPECT_TRUE((*r)[1].feedforward_used);
  EXPECT_EQ((*r)[1].feedforward_skipped, 1u);
  ControlInput in;
  in.xy = f1.Normalized();
  in.xy_desired = Features(0, RunPhase::kCancelling, 0).Normalized();
  in.depth = f1.camera.depth;
  in.feedforward = zero;
  auto law = ComputeTwist(in, Options(ControlMode::kPredictive).control);
  ASSERT_TRUE(law.ok());
  EXPECT_EQ(c.velocity, law->twist);
  EXPECT_GT(c.velocity.norm(), 0);
  EXPECT_EQ(c.error_norm, law->error_norm);
  // An unusable prediction counts the same.
  ExpectNone(stage.OnFeatures(Features(3, RunPhase::kCancelling, 0)));
  EXPECT_EQ(Only(stage.OnFeedforward(3, Feedforward{})).feedforward_skipped, 2u);
  // Nothing waiting: nothing to give up on.
  ExpectNone(stage.ComputeWithoutFeedforward());
}

TEST(ServoStageTest, ActuationDelayCorrectsForTheTwistsInFlight) {
  const ServoStageOptions options = Options(ControlMode::kFeedback, 2);
  ServoStage stage(options);
  EXPECT_FALSE(stage.needs_feedforward());
  const Eigen::Matrix2Xd s_d = Features(0, RunPhase::kCancelling, 0).Normalized();
  std::vector<Vector6d> twists;
  for (uint64_t k = 0; k < 5; ++k) {
    const FeatureFrame f = Features(k, RunPhase::kCancelling, 0, {0.004 * k, 0.003 * k * k});
    const TwistCommand c = Only(stage.OnFeatures(f));
    ControlInput in;
    in.xy = f.Normalized();
    in.xy_desired = s_d;
    in.depth = f.camera.depth;
    // The (up to) two twists before this one act first, oldest first.
    for (uint64_t j = k >= 2 ? k - 2 : 0; j < k; ++j) in.committed += twists[j] * 0.01;
    auto law = ComputeTwist(in, options.control);
    ASSERT_TRUE(law.ok());
    EXPECT_EQ(c.velocity, law->twist) << "frame " << k;
    twists.push_back(c.velocity);
  }
  EXPECT_GT(twists[4].norm(), 0);
  // And not the twist without the correction.
  ControlInput plain;
  plain.xy = Features(4, RunPhase::kCancelling, 0, {0.016, 0.048}).Normalized();
  plain.xy_desired = s_d;
  plain.depth = Features(4, RunPhase::kCancelling, 0).camera.depth;
  EXPECT_GT((ComputeTwist(plain, options.control)->twist - twists[4]).norm(), 1e-6);
}

// camera-sim delays every cancelling frame's twist, a hold's zero included:
// after a held frame the committed motion is the twists camera-sim will
// really apply, so the held frame counts as a zero, not as the twist before.
TEST(ServoStageTest, AHeldFrameCountsAsAZeroInFlight) {
  const ServoStageOptions options = Options(ControlMode::kFeedback, 2);
  ServoStage stage(options);
  const Eigen::Matrix2Xd s_d = Features(0, RunPhase::kCancelling, 0).Normalized();
  std::vector<Vector6d> sent;  // what camera-sim receives, frame by frame
  for (uint64_t k = 0; k < 5; ++k) {
    FeatureFrame f = Features(k, RunPhase::kCancelling, 0, {0.004 * k, 0.003 * k});
    if (k == 2) f.all_valid = false;  // a feature lost: this frame holds
    const TwistCommand c = Only(stage.OnFeatures(f));
    if (k == 2) {
      EXPECT_FALSE(c.warning.empty());
      EXPECT_EQ(c.velocity, Vector6d::Zero());
    } else {
      ControlInput in;
      in.xy = f.Normalized();
      in.xy_desired = s_d;
      in.depth = f.camera.depth;
      for (uint64_t j = k >= 2 ? k - 2 : 0; j < k; ++j) in.committed += sent[j] * 0.01;
      auto law = ComputeTwist(in, options.control);
      ASSERT_TRUE(law.ok());
      EXPECT_EQ(c.velocity, law->twist) << "frame " << k;
    }
    sent.push_back(c.velocity);
  }
}

TEST(ServoStageTest, HoldsUntilCancellingAndTakesSdAtCancelStart) {
  ServoStage stage(Options(ControlMode::kPredictive));
  for (uint64_t k = 0; k < 3; ++k) {
    // Not cancelling: computed at once, with no feed-forward needed, and zero.
    const TwistCommand c = Only(stage.OnFeatures(Features(k, RunPhase::kLearning, -1, {0.01 * k, 0})));
    EXPECT_FALSE(c.cancelling);
    EXPECT_EQ(c.velocity, Vector6d::Zero());
    EXPECT_EQ(c.phase, RunPhase::kLearning);
  }
  EXPECT_FALSE(stage.has_desired());
  const FeatureFrame start = Features(3, RunPhase::kCancelling, 3, {0.02, 0});
  ExpectNone(stage.OnFeatures(start));
  const TwistCommand c3 = Only(stage.OnFeedforward(3, Usable(Eigen::VectorXd::Zero(8))));
  EXPECT_TRUE(stage.has_desired());
  EXPECT_EQ(c3.error_norm, 0);
  const FeatureFrame next = Features(4, RunPhase::kCancelling, 3, {0.02, 0.01});
  ExpectNone(stage.OnFeatures(next));
  const TwistCommand c4 = Only(stage.OnFeedforward(4, Usable(Eigen::VectorXd::Zero(8))));
  EXPECT_NEAR(c4.error_norm, (next.Normalized() - start.Normalized()).norm(), 1e-12);
  EXPECT_TRUE(c4.note.empty());
  // A later latched s_d does not replace it.
  stage.SetDesired(Features(0, RunPhase::kCancelling, 3));
  ExpectNone(stage.OnFeatures(Features(5, RunPhase::kCancelling, 3, {0.02, 0.01})));
  EXPECT_NEAR(Only(stage.OnFeedforward(5, Usable(Eigen::VectorXd::Zero(8)))).error_norm, c4.error_norm, 1e-12);
}

TEST(ServoStageTest, StartedAfterCancellingBeganHoldsUntilTheLatchedSd) {
  ServoStage stage(Options(ControlMode::kFeedback));
  const TwistCommand c10 = Only(stage.OnFeatures(Features(10, RunPhase::kCancelling, 5, {0.01, 0})));
  EXPECT_FALSE(c10.cancelling);
  EXPECT_EQ(c10.velocity, Vector6d::Zero());
  EXPECT_EQ(c10.note, "cancelling since frame 5; holding until s_d arrives");
  const TwistCommand c11 = Only(stage.OnFeatures(Features(11, RunPhase::kCancelling, 5, {0.01, 0})));
  EXPECT_FALSE(c11.cancelling);
  EXPECT_TRUE(c11.note.empty()) << "said once";
  const FeatureFrame latched = Features(5, RunPhase::kCancelling, 5);
  stage.SetDesired(latched);
  const FeatureFrame f12 = Features(12, RunPhase::kCancelling, 5, {0.01, 0});
  const TwistCommand c12 = Only(stage.OnFeatures(f12));
  EXPECT_TRUE(c12.cancelling);
  EXPECT_NEAR(c12.error_norm, (f12.Normalized() - latched.Normalized()).norm(), 1e-12);
  EXPECT_GT(c12.velocity.norm(), 0);
}

TEST(ServoStageTest, LostFeatureOrFailingLawHoldsWithAWarning) {
  ServoStage stage(Options(ControlMode::kFeedback));
  Only(stage.OnFeatures(Features(0, RunPhase::kCancelling, 0)));
  FeatureFrame lost = Features(1, RunPhase::kCancelling, 0, {0.01, 0});
  lost.all_valid = false;
  const TwistCommand c = Only(stage.OnFeatures(lost));
  EXPECT_TRUE(c.cancelling);
  EXPECT_EQ(c.velocity, Vector6d::Zero());
  EXPECT_EQ(c.warning, "frame 1: a feature is lost; holding the camera");
  FeatureFrame behind = Features(2, RunPhase::kCancelling, 0, {0.01, 0});
  behind.camera.depth[2] = -1;
  const TwistCommand b = Only(stage.OnFeatures(behind));
  EXPECT_EQ(b.velocity, Vector6d::Zero());
  EXPECT_EQ(b.warning.rfind("frame 2: ", 0), 0u) << b.warning;
  EXPECT_GT(b.warning.size(), std::string("frame 2: ").size());
}

TEST(ServoStageTest, ResendGetsTheSameTwistAndCountsOnce) {
  ServoStage stage(Options(ControlMode::kPredictive));
  FeatureFrame f0 = Features(0, RunPhase::kCancelling, 0);
  f0.unmeasured = 1;
  ExpectNone(stage.OnFeatures(f0));
  ExpectNone(stage.OnFeatures(f0));  // re-sent while it waits: counted once
  const TwistCommand first = Only(stage.OnFeedforward(0, Usable(Eigen::VectorXd::Zero(8))));
  EXPECT_EQ(first.lost_feature_frames, 1u);
  const TwistCommand again = Only(stage.OnFeatures(f0));
  EXPECT_TRUE(again.resend);
  EXPECT_FALSE(first.resend);
  EXPECT_EQ(again.velocity, first.velocity);
  EXPECT_TRUE(again.note.empty());
  EXPECT_EQ(again.lost_feature_frames, 1u);
  FeatureFrame f1 = Features(1, RunPhase::kCancelling, 0, {0.01, 0});
  f1.unmeasured = 2;
  ExpectNone(stage.OnFeatures(f1));
  EXPECT_EQ(Only(stage.OnFeedforward(1, Usable(Eigen::VectorXd::Zero(8)))).lost_feature_frames, 3u);
  // Older frames are ignored.
  ExpectNone(stage.OnFeatures(f0));
  // Limited twists are counted: a large error saturates the 2 m/s limit.
  ServoStage fast(Options(ControlMode::kFeedback));
  Only(fast.OnFeatures(Features(0, RunPhase::kCancelling, 0)));
  const TwistCommand lim = Only(fast.OnFeatures(Features(1, RunPhase::kCancelling, 0, {0.5, 0.3})));
  EXPECT_TRUE(lim.limited);
  EXPECT_EQ(lim.limited_frames, 1u);
}

TEST(ServoStageTest, PassiveCommandsZeroWhileCancelling) {
  ServoStage stage(Options(ControlMode::kPassive));
  Only(stage.OnFeatures(Features(0, RunPhase::kCancelling, 0)));
  const TwistCommand c = Only(stage.OnFeatures(Features(1, RunPhase::kCancelling, 0, {0.05, 0})));
  EXPECT_TRUE(c.cancelling);
  EXPECT_EQ(c.velocity, Vector6d::Zero());
  EXPECT_GT(c.error_norm, 0);
}

}  // namespace
}  // namespace nrmc
