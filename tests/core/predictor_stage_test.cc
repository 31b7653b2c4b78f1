// The predictor stage: the feed-forward against the true feature velocity;
// frames before the model wait and get the answers a model-first run gives;
// a resend returns the cached prediction and changes nothing; an older frame
// gets none; the update trigger's request, with hold_for_update frames wait
// for its outcome; the newest model wins and a swap keeps predicting.
#include "core/stages/predictor_stage.h"

#include <cmath>
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "core/appearance_model.h"
#include "core/camera.h"
#include "core/motion.h"

namespace nrmc {
namespace {

constexpr double kRate = 100, kDt = 1 / kRate;
constexpr int64_t kLearnFrames = 1000;  // 10 s of the 0.5 Hz sway: five periods
constexpr int64_t kCancelStart = 1000;

std::unique_ptr<MotionModel> Motion(const MotionChange& change = {}) {
  MotionConfig m;  // oscillatory, 0.5 Hz
  m.change = change;
  auto motion = MakeMotion(m, ObjectConfig{});
  EXPECT_TRUE(motion.ok()) << motion.status().ToString();
  return std::move(motion).value();
}

// Frame k from the reference pose (identity), default camera.
FeatureFrame Frame(const MotionModel& motion, int64_t k) {
  FeatureFrame f;
  f.camera.frame = static_cast<uint64_t>(k);
  f.camera.t = k * kDt;
  f.camera.phase = k < kLearnFrames ? RunPhase::kLearning : RunPhase::kCancelling;
  f.camera.cancel_start = k < kCancelStart ? -1 : kCancelStart;
  const Eigen::Matrix3Xd pc = ToCamera(Pose::Identity(), motion.Points(f.camera.t));
  f.camera.depth = pc.row(2).transpose();
  f.px = NormalizedToPixels(f.camera.intrinsics, *ProjectNormalized(pc));
  f.measured.assign(f.px.cols(), true);
  return f;
}

Eigen::VectorXd Appearance(const MotionModel& motion, double t) {
  return Flatten(*ProjectNormalized(ToCamera(Pose::Identity(), motion.Points(t))));
}

// Version `version` of the model learned from the (unchanged) learning phase.
VersionedModel Model(uint32_t version) {
  const auto motion = Motion();
  Eigen::MatrixXd a(2 * motion->size(), kLearnFrames);
  for (int64_t k = 0; k < kLearnFrames; ++k) a.col(k) = Appearance(*motion, k * kDt);
  auto m = LearnAppearanceModel(a, kDt, LearnOptions{});
  if (!m.ok()) {
    std::fprintf(stderr, "cannot learn the test model: %s\n", m.status().ToString().c_str());
    std::abort();  // every test needs it
  }
  return {version, Pose::Identity(), std::move(m).value()};
}

PredictorStageOptions Options() {
  PredictorStageOptions o;
  o.rate_hz = kRate;
  o.horizon_s = kDt;
  o.settle_s = 1;
  o.update_enabled = false;
  return o;
}

// The trigger of a run whose motion changes: absolute thresholds, short windows.
PredictorStageOptions UpdateOptions(bool hold) {
  PredictorStageOptions o = Options();
  o.update_enabled = true;
  o.trigger = {.threshold_px = 0.5, .rearm_px = 0.25, .relative_threshold = 0, .window_frames = 10,
               .request_frames = 100, .cooldown_s = 1};
  o.hold_for_update = hold;
  return o;
}

std::vector<Prediction> Feed(PredictorStage* stage, const MotionModel& motion, int64_t from, int64_t to) {
  std::vector<Prediction> out;
  for (int64_t k = from; k < to; ++k) {
    auto p = stage->OnFeatures(Frame(motion, k));
    EXPECT_TRUE(p.ok()) << p.status().ToString();
    if (p.ok()) out.insert(out.end(), p->begin(), p->end());
  }
  return out;
}

void ExpectSame(const Prediction& a, const Prediction& b) {
  EXPECT_EQ(a.frame, b.frame);
  EXPECT_EQ(a.model_version, b.model_version);
  EXPECT_EQ(a.observed, b.observed);
  EXPECT_EQ(a.phase, b.phase);
  EXPECT_EQ(a.rate_hz, b.rate_hz);
  EXPECT_EQ(a.feedforward, b.feedforward);
  EXPECT_EQ(a.lead, b.lead);
  EXPECT_EQ(a.predicted_reference, b.predicted_reference);
}

// A stage given the model during learning and `frames` cancelling frames.
std::unique_ptr<PredictorStage> Running(const MotionModel& motion, PredictorStageOptions o, int64_t frames,
                                        std::vector<Prediction>* out = nullptr) {
  auto stage = std::make_unique<PredictorStage>(o);
  Feed(stage.get(), motion, kLearnFrames - 20, kLearnFrames);
  auto none = stage->OnModel(Model(1));
  EXPECT_TRUE(none.ok() && none->empty());
  auto p = Feed(stage.get(), motion, kCancelStart, kCancelStart + frames);
  if (out != nullptr) *out = std::move(p);
  return stage;
}

// The open-loop judge's horizons (docs/design.md, "Real video in"): 50, 150 and 200 ms
// ahead of every frame, each the motion's reference-view appearance that many frames on.
TEST(PredictorStageTest, TheAppearancesAheadAreTheMotionsAtTheJudgesHorizons) {
  EXPECT_EQ(AheadFrames(100), (std::vector<int>{5, 15, 20}));
  EXPECT_EQ(AheadFrames(30), (std::vector<int>{2, 5, 6}));
  EXPECT_EQ(AheadFrames(4), (std::vector<int>{1, 1, 1}));  // at least one frame
  const auto motion = Motion();
  std::vector<Prediction> p;
  Running(*motion, Options(), 400, &p);
  ASSERT_EQ(p.size(), 400u);
  const std::vector<int> ahead = AheadFrames(100);
  double worst[3] = {0, 0, 0};
  for (const Prediction& q : p) {
    ASSERT_EQ(q.predicted_ahead.rows(), q.predicted_reference.size()) << "frame " << q.frame;
    ASSERT_EQ(q.predicted_ahead.cols(), 3) << "frame " << q.frame;
    if (q.t < kCancelStart * kDt + 1) continue;  // the phase filter settles
    for (int h = 0; h < 3; ++h)
      worst[h] = std::max(worst[h], (q.predicted_ahead.col(h) - Appearance(*motion, q.t + ahead[h] * kDt)).norm() * 800);
  }
  std::printf("[predictor-stage] ahead 50, 150, 200 ms: worst |a_hat - a| %.3f, %.3f, %.3f px\n", worst[0], worst[1],
              worst[2]);
  for (int h = 0; h < 3; ++h) EXPECT_LT(worst[h], 0.1) << ahead[h] << " frames ahead";
}

TEST(PredictorStageTest, TheFeedforwardIsTheFeaturesVelocity) {
  const auto motion = Motion();
  std::vector<Prediction> p;
  auto stage = Running(*motion, Options(), 400, &p);
  ASSERT_EQ(p.size(), 400u);
  double err2 = 0, v2 = 0;
  for (const Prediction& q : p) {
    EXPECT_EQ(q.model_version, 1u);
    EXPECT_TRUE(q.observed);
    ASSERT_TRUE(q.usable()) << "frame " << q.frame;
    EXPECT_EQ(q.lead.size(), 0) << "horizon one frame: no lead";
    if (q.t < kCancelStart * kDt + 1) continue;  // the phase filter settles
    // Over [t + h - dt, t + h] = [t, t + dt] (horizon one frame).
    const Eigen::VectorXd v = (Appearance(*motion, q.t + kDt) - Appearance(*motion, q.t)) / kDt;
    err2 += (q.feedforward - v).squaredNorm();
    v2 += v.squaredNorm();
    EXPECT_LT((q.predicted_reference - Appearance(*motion, q.t + kDt)).norm() * 800, 0.5) << "frame " << q.frame;
  }
  EXPECT_LT(std::sqrt(err2 / v2), 0.02) << "relative RMS error of s_obj'";
  EXPECT_EQ(stage->model_version(), 1u);
  EXPECT_EQ(stage->points(), 4);
}

TEST(PredictorStageTest, ALongerHorizonAddsTheLead) {
  const auto motion = Motion();
  PredictorStageOptions o = Options();
  o.horizon_s = 3 * kDt;
  std::vector<Prediction> p;
  Running(*motion, o, 300, &p);
  ASSERT_EQ(p.size(), 300u);
  const Prediction& q = p.back();
  ASSERT_EQ(q.lead.size(), 8);
  // The object's displacement over [t, t + 2 dt].
  const Eigen::VectorXd lead = Appearance(*motion, q.t + 2 * kDt) - Appearance(*motion, q.t);
  EXPECT_LT((q.lead - lead).norm(), 0.05 * lead.norm());
}

TEST(PredictorStageTest, FramesBeforeTheModelWaitForIt) {
  const auto motion = Motion();
  std::vector<Prediction> model_first;
  Running(*motion, Options(), 30, &model_first);

  PredictorStage late(Options());
  Feed(&late, *motion, kLearnFrames - 20, kLearnFrames);
  EXPECT_TRUE(Feed(&late, *motion, kCancelStart, kCancelStart + 20).empty()) << "predicted without a model";
  EXPECT_FALSE(late.has_model());
  auto waited = late.OnModel(Model(1));
  ASSERT_TRUE(waited.ok()) << waited.status().ToString();
  ASSERT_EQ(waited->size(), 20u);
  std::vector<Prediction> rest = Feed(&late, *motion, kCancelStart + 20, kCancelStart + 30);
  waited->insert(waited->end(), rest.begin(), rest.end());
  ASSERT_EQ(waited->size(), model_first.size());
  for (size_t i = 0; i < model_first.size(); ++i) ExpectSame((*waited)[i], model_first[i]);
  const auto log = late.TakeLog();
  ASSERT_EQ(log.size(), 1u);
  EXPECT_FALSE(log[0].trigger);
  EXPECT_EQ(log[0].text.rfind("model v1 (k = ", 0), 0u) << log[0].text;
  EXPECT_NE(log[0].text.find("; phase tracker warmed on 10 learning frames"), std::string::npos)
      << log[0].text << " (window_frames = 10)";
  EXPECT_TRUE(late.TakeLog().empty());
}

TEST(PredictorStageTest, AResendReturnsTheCachedPredictionAndOlderFramesNone) {
  const auto motion = Motion();
  std::vector<Prediction> straight;
  Running(*motion, Options(), 40, &straight);

  std::vector<Prediction> first;
  auto stage = Running(*motion, Options(), 20, &first);
  auto again = stage->OnFeatures(Frame(*motion, kCancelStart + 19));
  ASSERT_TRUE(again.ok());
  ASSERT_EQ(again->size(), 1u);
  EXPECT_TRUE((*again)[0].resend);
  EXPECT_FALSE(first.back().resend);
  ExpectSame((*again)[0], first.back());
  auto older = stage->OnFeatures(Frame(*motion, kCancelStart + 5));
  ASSERT_TRUE(older.ok());
  EXPECT_TRUE(older->empty());
  // Neither changed the state: the next frames get the uninterrupted run's answers.
  std::vector<Prediction> rest = Feed(stage.get(), *motion, kCancelStart + 20, kCancelStart + 40);
  ASSERT_EQ(rest.size(), 20u);
  for (size_t i = 0; i < rest.size(); ++i) ExpectSame(rest[i], straight[20 + i]);
}

TEST(PredictorStageTest, TheTriggerWindowIsOnePeriodByDefault) {
  const auto motion = Motion();
  PredictorStageOptions o = UpdateOptions(true);
  o.trigger.window_frames = 0;
  o.trigger.request_frames = 600;
  auto stage = Running(*motion, o, 150);
  std::vector<PredictorLogLine> log = stage->TakeLog();
  ASSERT_GE(log.size(), 2u);
  // Settled at 1 s: the trigger is made then, with one period (2 s at 100 Hz).
  EXPECT_TRUE(log[1].trigger);
  EXPECT_EQ(log[1].text, "watching the prediction error over windows of 200 frames");
}

TEST(PredictorStageTest, HoldForUpdateMakesFramesWaitForTheOutcome) {
  // The sway grows by 50 % from 10 s: the model's predictions are off by pixels.
  const auto motion = Motion(MotionChange{.at_s = 10.0, .transition_s = 0.5, .amplitude_scale = 1.5});
  for (const bool ok : {false, true}) {
    SCOPED_TRACE(ok ? "good outcome" : "failed outcome");
    auto stage = Running(*motion, UpdateOptions(true), 0);
    int64_t k = kCancelStart;
    std::optional<UpdateRequest> request;
    for (; k < kCancelStart + 1000 && !request; ++k) {
      auto p = stage->OnFeatures(Frame(*motion, k));
      ASSERT_TRUE(p.ok());
      ASSERT_EQ(p->size(), 1u) << "frame " << k;
      request = stage->TakeRequest();
    }
    ASSERT_TRUE(request.has_value()) << "no request";
    EXPECT_FALSE(stage->TakeRequest().has_value()) << "taken once";
    EXPECT_EQ(request->base_version, 1u);
    EXPECT_EQ(request->appearances.cols(), 100);
    EXPECT_EQ(request->appearances.rows(), 8);
    EXPECT_EQ(request->times.size(), 100);
    EXPECT_GT(request->error_px, 0.5);
    EXPECT_EQ(request->reason.rfind("persistent prediction error at t = ", 0), 0u) << request->reason;
    bool requested = false;
    for (const PredictorLogLine& l : stage->TakeLog())
      requested |= l.trigger && l.text.rfind("requesting an update with 100 frames", 0) == 0;
    EXPECT_TRUE(requested);

    // The frames wait for the outcome ...
    EXPECT_TRUE(Feed(stage.get(), *motion, k, k + 5).empty());
    auto released = stage->OnUpdateOutcome(ok, "reply x#1", ok ? 2 : 0);
    ASSERT_TRUE(released.ok());
    if (!ok) {
      EXPECT_EQ(released->size(), 5u) << "a failed update lets them go at once";
    } else {
      // ... and after a good one for its model.
      EXPECT_TRUE(released->empty());
      EXPECT_TRUE(Feed(stage.get(), *motion, k + 5, k + 7).empty());
      VersionedModel v2 = Model(2);
      auto with_v2 = stage->OnModel(v2);
      ASSERT_TRUE(with_v2.ok());
      ASSERT_EQ(with_v2->size(), 7u);
      EXPECT_EQ(with_v2->front().frame, static_cast<uint64_t>(k));
      EXPECT_EQ(with_v2->front().model_version, 2u);
      const auto log = stage->TakeLog();
      ASSERT_FALSE(log.empty());
      EXPECT_NE(log.back().text.find("phase tracker warmed on 10 recent frames"), std::string::npos)
          << log.back().text;
    }
    // Not held any more.
    EXPECT_EQ(Feed(stage.get(), *motion, k + 7, k + 8).size(), 1u);
  }
}

TEST(PredictorStageTest, WithoutHoldFramesGoOnDuringTheUpdate) {
  const auto motion = Motion(MotionChange{.at_s = 10.0, .transition_s = 0.5, .amplitude_scale = 1.5});
  auto stage = Running(*motion, UpdateOptions(false), 0);
  int64_t k = kCancelStart;
  std::optional<UpdateRequest> request;
  for (; k < kCancelStart + 1000 && !request; ++k) {
    ASSERT_EQ(stage->OnFeatures(Frame(*motion, k))->size(), 1u);
    request = stage->TakeRequest();
  }
  ASSERT_TRUE(request.has_value());
  EXPECT_EQ(Feed(stage.get(), *motion, k, k + 5).size(), 5u);
  auto outcome = stage->OnUpdateOutcome(false, "timeout");
  ASSERT_TRUE(outcome.ok());
  EXPECT_TRUE(outcome->empty());
}

// docs/design.md, "Two rhythms": the learner refuses to update a torus, so a
// two-rhythm model's predictor watches no error and asks nothing, however
// far off its predictions are; the one-phase model of the same learning
// frames asks (its one phase cannot hold heartbeat and respiration).
TEST(PredictorStageTest, ATwoRhythmModelRequestsNoUpdate) {
  MotionConfig config;
  config.kind = "cardiac";
  config.change = MotionChange{.at_s = 10.0, .transition_s = 0.5, .amplitude_scale = 1.5};
  auto made = MakeMotion(config, ObjectConfig{});
  ASSERT_TRUE(made.ok()) << made.status().ToString();
  const MotionModel& motion = **made;
  Eigen::MatrixXd a(2 * motion.size(), kLearnFrames);
  for (int64_t k = 0; k < kLearnFrames; ++k) a.col(k) = Appearance(motion, k * kDt);
  for (const int rhythms : {1, 2}) {
    SCOPED_TRACE("rhythms " + std::to_string(rhythms));
    LearnOptions learn;
    learn.rhythms = rhythms;
    auto model = LearnAppearanceModel(a, kDt, learn);
    ASSERT_TRUE(model.ok()) << model.status().ToString();
    ASSERT_EQ(model->torus.has_value(), rhythms == 2);
    PredictorStage stage(UpdateOptions(true));
    Feed(&stage, motion, kLearnFrames - 20, kLearnFrames);
    ASSERT_TRUE(stage.OnModel({1, Pose::Identity(), std::move(model).value()}).ok());
    int requests = 0, predictions = 0;
    for (int64_t k = kCancelStart; k < kCancelStart + 1000; ++k) {
      auto p = stage.OnFeatures(Frame(motion, k));
      ASSERT_TRUE(p.ok()) << p.status().ToString();
      predictions += static_cast<int>(p->size());
      if (stage.TakeRequest()) {
        ++requests;
        ASSERT_TRUE(stage.OnUpdateOutcome(false, "refused").ok());
      }
    }
    bool said = false;
    for (const PredictorLogLine& l : stage.TakeLog())
      said |= l.trigger && l.text == "not watching the prediction error: a two-rhythm model is not updated incrementally";
    if (rhythms == 2) {
      EXPECT_EQ(requests, 0);
      EXPECT_EQ(predictions, 1000) << "no frame waited";
      EXPECT_TRUE(said);
    } else {
      EXPECT_GE(requests, 1) << "the control: the one-phase model's error asks for an update";
      EXPECT_FALSE(said);
    }
  }
}

TEST(PredictorStageTest, TheNewestModelWinsAndASwapKeepsPredicting) {
  const auto motion = Motion();
  std::vector<Prediction> straight;
  Running(*motion, Options(), 300, &straight);

  auto stage = Running(*motion, Options(), 200);
  (void)stage->TakeLog();
  {
    // The old version's model is gone once the new one is in (the address
    // sanitizer sees a predictor left over it).
    auto swapped = stage->OnModel(Model(2));
    ASSERT_TRUE(swapped.ok());
    EXPECT_TRUE(swapped->empty());
  }
  EXPECT_EQ(stage->model_version(), 2u);
  auto log = stage->TakeLog();
  ASSERT_EQ(log.size(), 1u);
  EXPECT_NE(log[0].text.find("model v2 (k = "), std::string::npos) << log[0].text;
  EXPECT_NE(log[0].text.find("phase tracker warmed on 10 recent frames"), std::string::npos) << log[0].text;
  // A repeat is ignored; an older version is refused.
  EXPECT_TRUE(stage->OnModel(Model(2))->empty());
  auto older = stage->OnModel(Model(1));
  ASSERT_FALSE(older.ok());
  EXPECT_EQ(older.status().message(), "model v1 is older than the current v2 (a replay?)");
  EXPECT_TRUE(stage->TakeLog().empty());
  EXPECT_EQ(stage->model_version(), 2u);
  EXPECT_TRUE(stage->OnModel(Model(3))->empty());
  EXPECT_EQ(stage->model_version(), 3u);
  (void)stage->TakeLog();

  // The same model re-warmed on the last frames predicts as the unswapped run does.
  std::vector<Prediction> after = Feed(stage.get(), *motion, kCancelStart + 200, kCancelStart + 300);
  ASSERT_EQ(after.size(), 100u);
  for (size_t i = 0; i < after.size(); ++i) {
    const Prediction& a = after[i];
    const Prediction& b = straight[200 + i];
    EXPECT_EQ(a.model_version, 3u);
    ASSERT_TRUE(a.usable());
    EXPECT_LT((a.feedforward - b.feedforward).norm(), 0.02 * b.feedforward.norm() + 1e-6) << "frame " << a.frame;
    EXPECT_LT((a.predicted_reference - b.predicted_reference).norm() * 800, 0.05) << "frame " << a.frame;
  }
}

// The version policy (docs/design.md, "Model update"): after the first model
// only the next version, or the one a reply names, with what an update keeps;
// a refused sample changes nothing and never blocks the real next version.
TEST(PredictorStageTest, OnlyTheNextVersionIsAdoptedAndARefusedOneBlocksNothing) {
  const auto motion = Motion();
  auto stage = Running(*motion, Options(), 50);
  ASSERT_EQ(stage->model_version(), 1u);
  (void)stage->TakeLog();
  auto refused = [&](VersionedModel m) {
    auto r = stage->OnModel(std::move(m));
    EXPECT_FALSE(r.ok());
    EXPECT_EQ(stage->model_version(), 1u);
    return r.ok() ? std::string() : r.status().message();
  };
  // A foreign version far ahead (the probe's: it was adopted and then blocked every real version).
  EXPECT_EQ(refused(Model(100)),
            "model v100 does not follow the current v1 (expected v2 or one the learner's reply names); kept aside "
            "until a reply names it");
  EXPECT_EQ(refused(Model(3)).find("model v3 does not follow the current v1"), 0u);
  // What an update keeps: the knots and the reference pose.
  VersionedModel pose = Model(2);
  pose.reference_pose.translation()(0) += 1e-12;
  EXPECT_EQ(refused(std::move(pose)), "model v2 has another reference pose than the current v1 (an update keeps it)");
  const Subspace subspace = Model(2).model.subspace;
  auto knots = Manifold::FromControlPoints(Eigen::MatrixXd::Zero(subspace.k(), 41), 2.0);
  ASSERT_TRUE(knots.ok());
  EXPECT_EQ(refused(VersionedModel{2, Pose::Identity(), AppearanceModel{subspace, *knots, std::nullopt}}),
            "model v2 has 41 knots, the current v1 40 (an update keeps them)");
  EXPECT_TRUE(stage->TakeLog().empty()) << "nothing was swapped";
  // The real next version after all that.
  auto next = stage->OnModel(Model(2));
  ASSERT_TRUE(next.ok()) << next.status().ToString();
  EXPECT_EQ(stage->model_version(), 2u);
  const std::vector<Prediction> after = Feed(stage.get(), *motion, kCancelStart + 50, kCancelStart + 60);
  ASSERT_EQ(after.size(), 10u);
  EXPECT_EQ(after.back().model_version, 2u);
}

// A version the learner skips to (past files its store refused): refused on
// arrival, kept aside, and adopted when the reply names it; the frames held
// for the update go.
TEST(PredictorStageTest, AVersionAheadIsTakenWhenTheReplyNamesIt) {
  const auto motion = Motion(MotionChange{.at_s = 10.0, .transition_s = 0.5, .amplitude_scale = 1.5});
  auto stage = Running(*motion, UpdateOptions(true), 0);
  int64_t k = kCancelStart;
  std::optional<UpdateRequest> request;
  for (; k < kCancelStart + 1000 && !request; ++k) {
    ASSERT_TRUE(stage->OnFeatures(Frame(*motion, k)).ok());
    request = stage->TakeRequest();
  }
  ASSERT_TRUE(request.has_value());
  EXPECT_TRUE(Feed(stage.get(), *motion, k, k + 3).empty()) << "held";
  auto early = stage->OnModel(Model(5));
  ASSERT_FALSE(early.ok());
  EXPECT_EQ(stage->model_version(), 1u);
  auto released = stage->OnUpdateOutcome(true, "reply x#1: model v5", 5);
  ASSERT_TRUE(released.ok()) << released.status().ToString();
  EXPECT_EQ(stage->model_version(), 5u);
  ASSERT_EQ(released->size(), 3u) << "the held frames go with v5";
  EXPECT_EQ(released->front().model_version, 5u);
}

TEST(PredictorStageTest, AModelOfAnotherDimensionIsRefused) {
  const auto motion = Motion();
  auto stage = Running(*motion, Options(), 5);
  // A model of 6 points (dim 12) for frames of 4.
  const auto six = MakeMotion(MotionConfig{}, ObjectConfig{.num_points = 6});
  ASSERT_TRUE(six.ok());
  Eigen::MatrixXd a(12, kLearnFrames);
  for (int64_t k = 0; k < kLearnFrames; ++k)
    a.col(k) = Flatten(*ProjectNormalized(ToCamera(Pose::Identity(), (*six)->Points(k * kDt))));
  auto m = LearnAppearanceModel(a, kDt, LearnOptions{});
  ASSERT_TRUE(m.ok());
  auto r = stage->OnModel({5, Pose::Identity(), *m});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().message(), "dim 12 for 4 points");
  EXPECT_EQ(stage->model_version(), 1u);
  // A frame of another size too.
  FeatureFrame f = Frame(*motion, kCancelStart + 5);
  f.px.conservativeResize(Eigen::NoChange, 3);
  EXPECT_FALSE(stage->OnFeatures(f).ok());
}

}  // namespace
}  // namespace nrmc
