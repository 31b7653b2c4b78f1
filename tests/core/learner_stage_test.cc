// The learner stage: learning from a synthetic periodic series (the core
// functions' numbers exactly, the true period), lost frames interpolated and
// counted, a frame with a lost feature refused, a failed learn not retried,
// bad updates and failing commits changing nothing, restore.
#include "core/stages/learner_stage.h"

#include <cmath>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "core/appearance_model.h"
#include "core/camera.h"
#include "core/motion.h"

namespace nrmc {
namespace {

constexpr double kRate = 100, kDt = 1 / kRate;
constexpr int64_t kLearnFrames = 1000;  // 10 s: five periods of the 0.5 Hz sway

std::unique_ptr<MotionModel> Motion() {
  auto motion = MakeMotion(MotionConfig{}, ObjectConfig{});  // oscillatory, 0.5 Hz: period 2 s
  EXPECT_TRUE(motion.ok()) << motion.status().ToString();
  return std::move(motion).value();
}

// Frame k seen from the reference pose (identity) with the default camera.
FeatureFrame Frame(const MotionModel& motion, int64_t k, RunPhase phase = RunPhase::kLearning) {
  FeatureFrame f;
  f.camera.frame = static_cast<uint64_t>(k);
  f.camera.t = k * kDt;
  f.camera.phase = phase;
  const Eigen::Matrix3Xd pc = ToCamera(Pose::Identity(), motion.Points(f.camera.t));
  f.camera.depth = pc.row(2).transpose();
  f.px = NormalizedToPixels(f.camera.intrinsics, *ProjectNormalized(pc));
  f.measured.assign(f.px.cols(), true);
  return f;
}

// The reference-view appearance the stage must keep for frame k.
Eigen::VectorXd Appearance(const MotionModel& motion, int64_t k) { return Flatten(Frame(motion, k).Normalized()); }

LearnerStageOptions Options() {
  LearnerStageOptions o;
  o.learn_frames = kLearnFrames;
  o.rate_hz = kRate;
  o.update.pca.forgetting = 0.5;
  o.min_update_frames = 50;
  o.max_update_frames = 2000;
  return o;
}

// Records what was committed; fails when told to.
struct Committer {
  std::vector<uint32_t> versions;
  bool fail = false;
  LearnerStage::Commit commit() {
    return [this](const ModelVersion& v) {
      if (fail) return Status::Io("disk full");
      versions.push_back(v.version);
      return Status::Ok();
    };
  }
};

void AddAll(LearnerStage* stage, const MotionModel& motion, int64_t from, int64_t to) {
  for (int64_t k = from; k < to; ++k) ASSERT_TRUE(stage->Add(Frame(motion, k)).ok());
}

// A stage with version 1 learned from the full learning phase.
std::unique_ptr<LearnerStage> Learned(const MotionModel& motion, Committer* c) {
  auto stage = std::make_unique<LearnerStage>(Options());
  AddAll(stage.get(), motion, 0, kLearnFrames);
  EXPECT_TRUE(stage->ready_to_learn());
  auto learned = stage->Learn(c->commit());
  EXPECT_TRUE(learned.ok()) << learned.status().ToString();
  return stage;
}

UpdateBatch Batch(const MotionModel& motion, int64_t first, int frames, uint32_t base_version = 1) {
  UpdateBatch b;
  b.base_version = base_version;
  b.appearances.resize(2 * motion.size(), frames);
  b.times.resize(frames);
  for (int j = 0; j < frames; ++j) {
    b.appearances.col(j) = Appearance(motion, first + j);
    b.times(j) = (first + j) * kDt;
  }
  b.who = "test#1";
  return b;
}

TEST(LearnerStageTest, LearnsTheCoreModelAndTheTruePeriod) {
  const auto motion = Motion();
  Committer c;
  LearnerStage stage(Options());
  AddAll(&stage, *motion, 0, kLearnFrames - 1);
  EXPECT_EQ(stage.collected(), kLearnFrames - 1);
  EXPECT_FALSE(stage.ready_to_learn()) << "the last learning frame is not in yet";
  ASSERT_TRUE(stage.Add(Frame(*motion, kLearnFrames - 1)).ok());
  ASSERT_TRUE(stage.ready_to_learn());

  auto report = stage.Learn(c.commit());
  ASSERT_TRUE(report.ok()) << report.status().ToString();
  EXPECT_EQ(report->frames, kLearnFrames);
  EXPECT_EQ(report->interpolated, 0);
  EXPECT_EQ(report->first_frame, 0);
  EXPECT_EQ(c.versions, std::vector<uint32_t>({1}));
  ASSERT_NE(stage.current(), nullptr);
  const ModelVersion& v = *stage.current();
  EXPECT_EQ(v.version, 1u);
  EXPECT_EQ(v.learned_frames, static_cast<uint64_t>(kLearnFrames));
  EXPECT_EQ(v.origin, "learned from 1000 frames");
  EXPECT_NEAR(v.model.manifold.period(), 2.0, 2e-3) << "the sway's period is 2 s";

  // Exactly the core functions' results on the same frames.
  Eigen::MatrixXd a(2 * motion->size(), kLearnFrames);
  for (int64_t k = 0; k < kLearnFrames; ++k) a.col(k) = Appearance(*motion, k);
  EXPECT_EQ(stage.training(), a);
  auto direct = LearnAppearanceModel(a, kDt, LearnOptions{});
  ASSERT_TRUE(direct.ok());
  EXPECT_EQ(v.model.subspace.k(), direct->subspace.k());
  EXPECT_EQ(v.model.subspace.basis, direct->subspace.basis);
  EXPECT_EQ(v.model.manifold.period(), direct->manifold.period());
  // The running PCA: all training frames in one batch, this run's forgetting.
  EXPECT_EQ(v.pca.count(), kLearnFrames);
  EXPECT_EQ(v.pca.options().forgetting, 0.5);

  EXPECT_FALSE(stage.ready_to_learn()) << "learned: never again";
  EXPECT_FALSE(stage.Learn(c.commit()).ok());
  // Frames after learning are ignored.
  ASSERT_TRUE(stage.Add(Frame(*motion, 3)).ok());
  EXPECT_EQ(stage.current()->version, 1u);
}

TEST(LearnerStageTest, MissingFramesAreInterpolatedAndCounted) {
  const auto motion = Motion();
  Committer c;
  LearnerStage stage(Options());
  for (int64_t k = 0; k < kLearnFrames; ++k)
    if (k != 100 && k != 101 && k != 500) {
      ASSERT_TRUE(stage.Add(Frame(*motion, k)).ok());
    }
  EXPECT_FALSE(stage.ready_to_learn()) << "frames are missing: learned when the phase is over";
  ASSERT_TRUE(stage.Add(Frame(*motion, kLearnFrames, RunPhase::kWaiting)).ok());
  ASSERT_TRUE(stage.ready_to_learn());
  auto report = stage.Learn(c.commit());
  ASSERT_TRUE(report.ok()) << report.status().ToString();
  EXPECT_EQ(report->frames, kLearnFrames);
  EXPECT_EQ(report->interpolated, 3);
  const Eigen::VectorXd a99 = Appearance(*motion, 99), a102 = Appearance(*motion, 102);
  EXPECT_LT((stage.training().col(100) - (2 * a99 + a102) / 3).norm(), 1e-15);
  EXPECT_LT((stage.training().col(101) - (a99 + 2 * a102) / 3).norm(), 1e-15);
  EXPECT_LT((stage.training().col(500) - (Appearance(*motion, 499) + Appearance(*motion, 501)) / 2).norm(), 1e-15);
  EXPECT_EQ(stage.training().col(99), a99);
}

TEST(LearnerStageTest, TheEndOfTheLearningPhaseLearnsFromWhatCame) {
  const auto motion = Motion();
  Committer c;
  LearnerStage stage(Options());
  AddAll(&stage, *motion, 10, 900);
  EXPECT_FALSE(stage.ready_to_learn());
  // A frame of another phase (or past learn_frames) ends the phase.
  ASSERT_TRUE(stage.Add(Frame(*motion, 1001, RunPhase::kCancelling)).ok());
  EXPECT_EQ(stage.collected(), 890);
  ASSERT_TRUE(stage.ready_to_learn());
  auto report = stage.Learn(c.commit());
  ASSERT_TRUE(report.ok()) << report.status().ToString();
  EXPECT_EQ(report->first_frame, 10);
  EXPECT_EQ(report->frames, 890);
  EXPECT_EQ(stage.current()->origin, "learned from 890 frames");

  LearnerStage none(Options());
  ASSERT_TRUE(none.Add(Frame(*motion, kLearnFrames)).ok());  // frame >= learn_frames: the phase is over
  EXPECT_FALSE(none.ready_to_learn()) << "no frames";
}

TEST(LearnerStageTest, AFrameWithALostFeatureIsRefused) {
  const auto motion = Motion();
  LearnerStage stage(Options());
  FeatureFrame f = Frame(*motion, 5);
  f.all_valid = false;
  const Status st = stage.Add(f);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "features frame 5: a feature is lost");
  EXPECT_EQ(stage.collected(), 0);
  // The same frame again, valid: taken; repeated: ignored.
  ASSERT_TRUE(stage.Add(Frame(*motion, 5)).ok());
  ASSERT_TRUE(stage.Add(Frame(*motion, 5)).ok());
  EXPECT_EQ(stage.collected(), 1);
}

TEST(LearnerStageTest, AFailedLearnIsNotRetried) {
  const auto motion = Motion();
  Committer c;
  c.fail = true;
  LearnerStage stage(Options());
  AddAll(&stage, *motion, 0, kLearnFrames);
  auto report = stage.Learn(c.commit());
  ASSERT_FALSE(report.ok());
  EXPECT_EQ(report.status().message(), "disk full");
  EXPECT_FALSE(stage.learned());
  EXPECT_EQ(stage.current(), nullptr) << "an uncommitted version is not current";
  EXPECT_FALSE(stage.ready_to_learn());
  c.fail = false;
  EXPECT_FALSE(stage.Learn(c.commit()).ok());
  EXPECT_TRUE(c.versions.empty());
}

TEST(LearnerStageTest, BadUpdatesAreRefusedAndChangeNothing) {
  const auto motion = Motion();
  Committer c;
  {
    LearnerStage empty(Options());
    auto r = empty.Update(Batch(*motion, 1000, 100), c.commit());
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().message(), "no model yet");
  }
  auto stage = Learned(*motion, &c);
  ASSERT_TRUE(stage->learned());
  const Eigen::MatrixXd basis = stage->current()->model.subspace.basis;
  auto refused = [&](const UpdateBatch& b) {
    auto r = stage->Update(b, c.commit());
    EXPECT_FALSE(r.ok());
    EXPECT_EQ(stage->current()->version, 1u);
    EXPECT_EQ(stage->current()->learned_frames, static_cast<uint64_t>(kLearnFrames));
    EXPECT_EQ(stage->current()->pca.count(), kLearnFrames);
    EXPECT_EQ(stage->current()->model.subspace.basis, basis);
    return r.ok() ? std::string() : r.status().message();
  };
  UpdateBatch wide = Batch(*motion, 1000, 100);
  wide.appearances.conservativeResize(10, Eigen::NoChange);
  wide.appearances.bottomRows(2).setZero();
  EXPECT_EQ(refused(wide), "dimension 10 does not match the model's 8");
  EXPECT_EQ(refused(Batch(*motion, 1000, 49)), "49 frames, outside [50, 2000]");
  EXPECT_EQ(refused(Batch(*motion, 1000, 2001)), "2001 frames, outside [50, 2000]");
  UpdateBatch backwards = Batch(*motion, 1000, 100);
  backwards.times(50) = backwards.times(10);
  EXPECT_NE(refused(backwards), "");
  UpdateBatch nan = Batch(*motion, 1000, 100);
  nan.appearances(3, 7) = std::nan("");
  EXPECT_NE(refused(nan), "");
  EXPECT_EQ(c.versions, std::vector<uint32_t>({1})) << "a refused update committed";
  EXPECT_EQ(stage->CheckUpdate(8, 100).ok(), true);
  EXPECT_EQ(stage->CheckUpdate(6, 100).message(), "dimension 6 does not match the model's 8");
}

// A request's content against the model and the clock (docs/design.md, "Model
// update"): each bound just inside (accepted) and just outside (refused, nothing committed).
TEST(LearnerStageTest, UpdateRequestsAreCheckedAgainstTheModelAndTheClock) {
  const auto motion = Motion();
  Committer c;
  auto stage = Learned(*motion, &c);
  auto refused = [&](const UpdateBatch& b) {
    const uint32_t before = stage->current()->version;
    auto r = stage->Update(b, c.commit());
    EXPECT_FALSE(r.ok());
    EXPECT_EQ(stage->current()->version, before);
    return r.ok() ? std::string() : r.status().message();
  };
  // Base version: the current one only (1).
  EXPECT_EQ(refused(Batch(*motion, 1000, 100, 0)), "base version 0 is not the current version 1 (a stale, replayed or foreign request)");
  EXPECT_EQ(refused(Batch(*motion, 1000, 100, 2)), "base version 2 is not the current version 1 (a stale, replayed or foreign request)");
  // error_px finite and >= 0.
  UpdateBatch bad_error = Batch(*motion, 1000, 100);
  bad_error.error_px = std::nan("");
  EXPECT_EQ(refused(bad_error), "error_px = nan is not finite and >= 0");
  bad_error.error_px = -1e-9;
  EXPECT_EQ(refused(bad_error), "error_px = -1e-09 is not finite and >= 0");
  // Times: >= 0, finite, at least half a frame apart.
  UpdateBatch negative = Batch(*motion, 1000, 100);
  negative.times(0) = -1e-9;
  EXPECT_EQ(refused(negative), "times[0] = -1e-09 s is not finite and >= 0");
  UpdateBatch inf = Batch(*motion, 1000, 100);
  inf.times(99) = INFINITY;
  EXPECT_EQ(refused(inf), "times[99] = inf s is not finite and >= 0");
  UpdateBatch close = Batch(*motion, 1000, 100);
  close.times(10) = close.times(9) + 0.5 * kDt * (1 - 1e-9);
  EXPECT_EQ(refused(close), "times[10] = 10.095 s is not half a frame after times[9] = 10.09 s");
  // Not more than 1 s after the newest frame seen.
  UpdateBatch late = Batch(*motion, 1000, 100);
  const double end = late.times(99);
  stage->NoteFrameTime(end - 1.0 - 1e-6);
  EXPECT_NE(refused(late).find("is after the newest frame seen"), std::string::npos);
  stage->NoteFrameTime(end - 1.0 + 1e-6);
  // Just inside every bound: half a frame apart somewhere, error 0.
  UpdateBatch inside = late;
  inside.times(10) = inside.times(9) + 0.5 * kDt;
  inside.error_px = 0;
  auto v2 = stage->Update(inside, c.commit());
  ASSERT_TRUE(v2.ok()) << v2.status().ToString();
  EXPECT_EQ(v2->version, 2u);
  // A replay of the same request: its base is no longer current.
  EXPECT_EQ(refused(inside), "base version 1 is not the current version 2 (a stale, replayed or foreign request)");
  // One update per min_update_interval_s (1 s) of simulation time after the last one's last frame.
  stage->NoteFrameTime(end + 10);
  UpdateBatch next = Batch(*motion, 1200, 100, 2);
  for (int j = 0; j < 100; ++j) next.times(j) = end + 1.0 + j * kDt;
  UpdateBatch early = next;
  early.times(0) -= 1e-6;
  EXPECT_NE(refused(early).find("after the last update's last frame (10.99 s): one update per min_interval_s"),
            std::string::npos)
      << refused(early);
  auto v3 = stage->Update(next, c.commit());
  ASSERT_TRUE(v3.ok()) << v3.status().ToString();
  EXPECT_EQ(v3->version, 3u);
  EXPECT_EQ(c.versions, std::vector<uint32_t>({1, 2, 3}));
}

TEST(LearnerStageTest, UpdateCommitsTheNextVersionAndAFailedCommitKeepsThePrevious) {
  const auto motion = Motion();
  Committer c;
  auto stage = Learned(*motion, &c);
  auto r = stage->Update(Batch(*motion, 1000, 600), c.commit());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->version, 2u);
  EXPECT_EQ(r->updates, 1);
  EXPECT_EQ(r->frames, 600);
  EXPECT_GE(r->elapsed_ms, 0);
  EXPECT_EQ(r->model.frames, 600);
  EXPECT_NEAR(r->model.new_period_s, 2.0, 2e-3);
  const ModelVersion& v2 = *stage->current();
  EXPECT_EQ(v2.version, 2u);
  EXPECT_EQ(v2.learned_frames, static_cast<uint64_t>(kLearnFrames + 600));
  EXPECT_EQ(v2.origin, "update 1 from test#1");
  EXPECT_DOUBLE_EQ(v2.pca.count(), 0.5 * kLearnFrames + 600) << "forgetting 0.5 once, then the batch";

  // A failing commit: the error is returned and v2 stays current.
  const Eigen::MatrixXd basis = v2.model.subspace.basis;
  c.fail = true;
  auto failed = stage->Update(Batch(*motion, 1700, 600, 2), c.commit());
  ASSERT_FALSE(failed.ok());
  EXPECT_EQ(failed.status().message(), "disk full");
  EXPECT_EQ(stage->current()->version, 2u);
  EXPECT_EQ(stage->current()->model.subspace.basis, basis);
  EXPECT_DOUBLE_EQ(stage->current()->pca.count(), 0.5 * kLearnFrames + 600);

  // At least min_version (past a store's newest file); the update count goes on.
  c.fail = false;
  auto r3 = stage->Update(Batch(*motion, 1700, 600, 2), c.commit(), 7);
  ASSERT_TRUE(r3.ok()) << r3.status().ToString();
  EXPECT_EQ(r3->version, 7u);
  EXPECT_EQ(stage->current()->origin, "update 2 from test#1");
  EXPECT_EQ(c.versions, std::vector<uint32_t>({1, 2, 7}));
}

TEST(LearnerStageTest, RestoreGoesOnFromTheStoredStateWithThisRunsForgetting) {
  const auto motion = Motion();
  Committer c;
  auto learned = Learned(*motion, &c);
  const ModelVersion& v1 = *learned->current();
  StoredVersion stored{.version = 4,
                       .model = v1.model,
                       .reference_pose = v1.reference_pose,
                       .learned_frames = 1234,
                       .pca = v1.pca.state(),
                       .pca_options = {0.9, 0, 1e-12},
                       .origin = "update 3 from x#3"};
  LearnerStageOptions options = Options();
  options.update.pca.forgetting = 0.25;
  LearnerStage stage(options);
  ASSERT_TRUE(stage.Restore(stored).ok());
  ASSERT_TRUE(stage.learned());
  EXPECT_EQ(stage.current()->version, 4u);
  EXPECT_EQ(stage.current()->origin, "update 3 from x#3");
  EXPECT_EQ(stage.current()->pca.options().forgetting, 0.25);
  // A restored learner does not learn again.
  AddAll(&stage, *motion, 0, kLearnFrames);
  EXPECT_EQ(stage.collected(), 0);
  EXPECT_FALSE(stage.ready_to_learn());
  auto r = stage.Update(Batch(*motion, 1000, 100, 4), c.commit());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->version, 5u);
  EXPECT_EQ(stage.current()->learned_frames, 1334u);
  EXPECT_DOUBLE_EQ(stage.current()->pca.count(), 0.25 * kLearnFrames + 100);

  // A state that does not fit the model: refused, nothing current.
  StoredVersion bad = stored;
  bad.pca.basis.conservativeResize(6, Eigen::NoChange);
  LearnerStage broken(options);
  EXPECT_FALSE(broken.Restore(bad).ok());
  EXPECT_FALSE(broken.learned());
}

}  // namespace
}  // namespace nrmc
