// The camera world: phases, the actuation delay, resends, the oracle's
// feed-forward and the passive bound, against analytic truths.
#include "core/stages/camera_world.h"

#include <cmath>

#include <gtest/gtest.h>

namespace nrmc {
namespace {

// Short runs: 0.2 s learning, 0.5 s cancelling at 100 Hz.
WorldOptions Short() {
  WorldOptions o;
  o.learn_seconds = 0.2;
  o.cancel_seconds = 0.5;
  o.settle_seconds = 0.1;
  o.late_window_s = 0.2;
  o.working_pose = MakePose(Eigen::Vector3d(0, 0.05, 0), Eigen::Vector3d(0.02, 0, 0));
  return o;
}

std::unique_ptr<CameraWorld> MakeWorld(const WorldOptions& o) {
  auto w = CameraWorld::Make(o);
  EXPECT_TRUE(w.ok()) << w.status().ToString();
  return w.ok() ? std::move(w).value() : nullptr;
}

// Runs the world to the end with `twist` on every frame and a model from the
// start; renders every frame `renders` times.
Result<SimulationResult> RunWith(CameraWorld* w, const Vector6d& twist, int renders = 1) {
  for (;;) {
    for (int i = 0; i < renders; ++i) NRMC_RETURN_IF_ERROR(w->Render().status());
    if (w->Advance(twist, true) == CameraWorld::Step::kDone) break;
  }
  return w->judge().Summary("test", w->frame(), w->learn_frames(), w->cancel_frames(), LoopCounters{});
}

Eigen::VectorXd NormalizedAt(const MotionModel& m, const Pose& T, double t) {
  return Flatten(*ProjectNormalized(ToCamera(T, m.Points(t))));
}

TEST(CameraWorldTest, PassiveGivesRhoExactlyOne) {
  auto w = MakeWorld(Short());
  ASSERT_TRUE(w);
  auto r = RunWith(w.get(), Vector6d::Zero());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->ratio, 1.0);  // the camera never left T_start: residual == passive bit for bit
  EXPECT_EQ(r->ratio_db, 0.0);
  EXPECT_GT(r->passive_rms_px, 1.0);  // and there was motion to judge
  EXPECT_EQ(r->frames, 70);
  EXPECT_EQ(r->learn_frames, 20);
  EXPECT_EQ(r->cancel_frames, 50);
  // 50 - 0.1 s settle, less frame 30: 30 * 0.01 - 20 * 0.01 rounds below 0.1 (camera-sim's rule).
  EXPECT_EQ(w->judge().metric_frames(), 39);
}

TEST(CameraWorldTest, AMovingCameraIsNotPassive) {
  auto w = MakeWorld(Short());
  ASSERT_TRUE(w);
  Vector6d v = Vector6d::Zero();
  v[0] = 0.05;  // 5 cm/s sideways
  auto r = RunWith(w.get(), v);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_NE(r->ratio, 1.0);
}

TEST(CameraWorldTest, AResendDoesNotCountTwice) {
  auto once = MakeWorld(Short()), thrice = MakeWorld(Short());
  ASSERT_TRUE(once && thrice);
  Vector6d v = Vector6d::Zero();
  v[4] = 0.02;
  auto a = RunWith(once.get(), v, 1), b = RunWith(thrice.get(), v, 3);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(once->judge().metric_frames(), thrice->judge().metric_frames());
  EXPECT_EQ(a->residual_rms_px, b->residual_rms_px);
  EXPECT_EQ(a->passive_rms_px, b->passive_rms_px);
  EXPECT_EQ(a->rho_late, b->rho_late);

  auto w = MakeWorld(Short());
  ASSERT_TRUE(w);
  auto first = w->Render(), again = w->Render();
  ASSERT_TRUE(first.ok() && again.ok());
  EXPECT_TRUE(first->first_render);
  EXPECT_FALSE(again->first_render);
  EXPECT_EQ(cv::norm(first->image, again->image, cv::NORM_INF), 0.0);  // the same image
}

TEST(CameraWorldTest, PhasesWalkLearningWaitingCancellingDone) {
  const WorldOptions o = Short();
  auto w = MakeWorld(o);
  ASSERT_TRUE(w);
  const Vector6d zero = Vector6d::Zero();
  for (int k = 0; k < 19; ++k) {
    EXPECT_EQ(w->phase(), RunPhase::kLearning) << k;
    EXPECT_EQ(w->pose().matrix(), o.reference_pose.matrix());
    ASSERT_EQ(w->Advance(zero, false), CameraWorld::Step::kFrame) << k;
  }
  // Learning over, no model: wait (realtime asks again on the next Advance and renders WAITING frames).
  EXPECT_EQ(w->Advance(zero, false), CameraWorld::Step::kWaitForModel);
  EXPECT_EQ(w->frame(), 20);
  EXPECT_EQ(w->phase(), RunPhase::kWaiting);
  auto waiting = w->Render();
  ASSERT_TRUE(waiting.ok());
  EXPECT_EQ(waiting->camera.phase, RunPhase::kWaiting);
  EXPECT_EQ(waiting->camera.cancel_start, -1);
  EXPECT_EQ(w->Advance(zero, false), CameraWorld::Step::kWaitForModel);
  EXPECT_EQ(w->first_cancel(), -1);
  // The model is there: cancelling starts at the next frame, from the working pose.
  EXPECT_EQ(w->Advance(zero, true), CameraWorld::Step::kFrame);
  EXPECT_EQ(w->first_cancel(), 22);
  EXPECT_TRUE(w->started_cancelling_now());
  EXPECT_EQ(w->phase(), RunPhase::kCancelling);
  EXPECT_EQ(w->pose().matrix(), o.working_pose.matrix());
  auto first = w->Render();
  ASSERT_TRUE(first.ok());
  EXPECT_TRUE(first->camera.pose_jump);
  EXPECT_EQ(first->camera.cancel_start, 22);
  EXPECT_EQ(first->residual_px, 0.0);  // s_d is this frame
  int cancelling = 1;
  while (w->Advance(zero, true) == CameraWorld::Step::kFrame) {
    EXPECT_FALSE(w->started_cancelling_now());
    auto f = w->Render();
    ASSERT_TRUE(f.ok());
    EXPECT_FALSE(f->camera.pose_jump);
    ++cancelling;
  }
  EXPECT_EQ(cancelling, 50);
  EXPECT_EQ(w->frame(), 72);
  EXPECT_EQ(w->phase(), RunPhase::kDone);
}

TEST(CameraWorldTest, LockstepStartsCancellingWhereItWaited) {
  WorldOptions o = Short();
  o.working_pose = o.reference_pose;  // no pose jump
  auto w = MakeWorld(o);
  ASSERT_TRUE(w);
  while (w->Advance(Vector6d::Zero(), false) == CameraWorld::Step::kFrame) {
  }
  EXPECT_EQ(w->frame(), 20);
  w->StartCancelling();
  EXPECT_EQ(w->first_cancel(), 20);
  EXPECT_EQ(w->phase(), RunPhase::kCancelling);
  auto f = w->Render();
  ASSERT_TRUE(f.ok());
  EXPECT_FALSE(f->camera.pose_jump);
  w->StartCancelling();  // again: no effect
  EXPECT_EQ(w->first_cancel(), 20);
}

// A delay of d frames: the twist of the first cancelling frame moves the camera d frames later.
TEST(CameraWorldTest, DelayAppliesTheTwistLater) {
  for (int d : {0, 3}) {
    WorldOptions o = Short();
    o.delay_frames = d;
    auto w = MakeWorld(o);
    ASSERT_TRUE(w);
    while (w->phase() != RunPhase::kCancelling) w->Advance(Vector6d::Zero(), true);
    Vector6d v;
    v << 0.1, -0.05, 0.02, 0.1, 0.2, -0.3;
    const int64_t first = w->first_cancel();
    Pose expected = o.working_pose;
    std::deque<Vector6d> queue(d, Vector6d::Zero());
    for (int i = 0; i <= d + 2; ++i) {
      const Vector6d twist = i == 0 ? v : Vector6d::Zero();
      queue.push_back(twist);
      expected = IntegrateTwist(expected, queue.front(), 1.0 / o.rate_hz);
      queue.pop_front();
      w->Advance(twist, true);
      EXPECT_EQ(w->frame(), first + i + 1);
      EXPECT_TRUE(w->pose().isApprox(expected, 1e-14)) << "d " << d << " after frame " << first + i;
      // Still at the working pose until frame first + d has been advanced.
      EXPECT_EQ(w->pose().isApprox(o.working_pose, 1e-12), i < d) << "d " << d << " frame " << first + i;
    }
    EXPECT_TRUE(w->pose().isApprox(IntegrateTwist(o.working_pose, v, 0.01), 1e-14));
  }
}

// The oracle's feed-forward is the object's true feature velocity: a finite
// difference of the true projections over [t, t + dt], the camera held still.
TEST(CameraWorldTest, OracleFeedForwardIsTheTrueProjectionsDifference) {
  for (int d : {0, 2}) {
    WorldOptions o = Short();
    o.oracle = true;
    o.delay_frames = d;
    auto w = MakeWorld(o);
    ASSERT_TRUE(w);
    while (w->phase() != RunPhase::kCancelling) w->Advance(Vector6d::Zero(), true);
    for (int i = 0; i < 5; ++i) w->Advance(Vector6d::Zero(), true);
    auto f = w->Render();
    ASSERT_TRUE(f.ok());
    const double t = w->t(), dt = w->dt(), t0 = t + d * dt;
    const Eigen::VectorXd fd =
        (NormalizedAt(w->motion(), w->pose(), t0 + dt) - NormalizedAt(w->motion(), w->pose(), t0)) / dt;
    ASSERT_EQ(f->oracle_feedforward.size(), fd.size());
    EXPECT_GT(fd.norm(), 0.01);
    EXPECT_LT((f->oracle_feedforward - fd).norm(), 1e-3 * fd.norm()) << "d " << d;
    if (d == 0) {
      EXPECT_EQ(f->oracle_lead.size(), 0);
    } else {
      // The lead: the object's displacement from t until its interval begins.
      const Eigen::VectorXd moved = NormalizedAt(w->motion(), w->pose(), t0) - NormalizedAt(w->motion(), w->pose(), t);
      ASSERT_EQ(f->oracle_lead.size(), moved.size());
      EXPECT_LT((f->oracle_lead - moved).norm(), 1e-3 * moved.norm());
    }
  }
  // Off by default: nothing computed.
  auto w = MakeWorld(Short());
  ASSERT_TRUE(w);
  while (w->phase() != RunPhase::kCancelling) w->Advance(Vector6d::Zero(), true);
  auto f = w->Render();
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(f->oracle_feedforward.size(), 0);
}

TEST(CameraWorldTest, FramesCarryTheCalibratedCameraAndTheModelDepths) {
  WorldOptions o = Short();
  o.intrinsics_error = 0.1;
  auto w = MakeWorld(o);
  ASSERT_TRUE(w);
  EXPECT_NE(w->calibrated_camera().fx, o.camera.fx);
  EXPECT_EQ(w->calibrated_camera().fx, PerturbedIntrinsics(o.camera, 0.1, o.seed ^ 0x6b65ull).fx);
  auto f = w->Render();
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(f->camera.intrinsics.fx, w->calibrated_camera().fx);
  ASSERT_EQ(f->camera.depth.size(), 4);
  // The partial model's depths: its points in the camera (the square 1 m ahead).
  const Eigen::Matrix3Xd p_c = ToCamera(w->pose(), w->object_model());
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(f->camera.depth[i], p_c(2, i), 1e-12);
  EXPECT_EQ(f->image.cols, 640);
  EXPECT_EQ(f->image.rows, 480);
}

TEST(CameraWorldTest, RejectsABadRate) {
  WorldOptions o = Short();
  o.rate_hz = 0;
  EXPECT_FALSE(CameraWorld::Make(o).ok());
  o = Short();
  o.delay_frames = -1;
  EXPECT_FALSE(CameraWorld::Make(o).ok());
}

// s_d from a later cancelling frame (realtime: the tracker did not see the first one): the
// residual is then measured from that frame's true projections and pose, and passive from
// that pose; a frame that cannot be s_d, or a change once the metric window has begun, is
// refused and changes nothing.
TEST(CameraWorldTest, TheReferenceFrameIsTheTrackersLatchedOne) {
  WorldOptions o = Short();
  o.settle_seconds = 0.1;  // 10 frames before the metric window
  auto w = MakeWorld(o);
  ASSERT_TRUE(w);
  Vector6d v = Vector6d::Zero();
  v[0] = 0.05;  // the camera moves: the reference pose matters
  Eigen::Matrix2Xd ref_px;
  Pose ref_pose;
  int64_t first = -1;
  for (;;) {
    auto f = w->Render();
    ASSERT_TRUE(f.ok()) << f.status().ToString();
    if (w->phase() == RunPhase::kCancelling) {
      if (first < 0) {
        first = w->frame();
        EXPECT_EQ(w->reference_frame(), first);
        EXPECT_TRUE(w->UseReferenceFrame(first).ok());  // the first cancelling frame: nothing changes
        EXPECT_FALSE(w->UseReferenceFrame(first + 1).ok());  // not rendered yet
        EXPECT_FALSE(w->UseReferenceFrame(first - 1).ok());  // not cancelling
      }
      if (w->frame() == first + 3) {
        ref_px = f->true_px;
        ref_pose = w->pose();
      }
      if (w->frame() == first + 5) {
        ASSERT_TRUE(w->UseReferenceFrame(first + 3).ok());
        EXPECT_EQ(w->reference_frame(), first + 3);
      }
      if (w->frame() > first + 5 && ref_px.cols() > 0) {
        EXPECT_NEAR(f->residual_px, RmsDistance(f->true_px, ref_px), 1e-12) << w->frame();
        auto passive = ProjectPixels(w->calibrated_camera(), ref_pose, w->motion().Points(w->t()));
        ASSERT_TRUE(passive.ok());
        EXPECT_NEAR(f->passive_px, RmsDistance(*passive, ref_px), 1e-12) << w->frame();
      }
      if (w->judge().metric_frames() > 0) {
        const Status late = w->UseReferenceFrame(first + 4);
        EXPECT_FALSE(late.ok());
        EXPECT_NE(late.message().find("the metric window (after settle_seconds) has begun; s_d stays frame " +
                                      std::to_string(first + 3)),
                  std::string::npos)
            << late.message();
        EXPECT_EQ(w->reference_frame(), first + 3);
      }
    }
    if (w->Advance(v, true) == CameraWorld::Step::kDone) break;
  }
  EXPECT_GT(w->judge().metric_frames(), 0);
}

}  // namespace
}  // namespace nrmc
