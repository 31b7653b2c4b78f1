// recorder/replay's Pacer: which records a replay writes, which of the
// original run's answers are due before each write (by source time, whatever
// the reception order), answers that are not expected, the settle before a
// non-step sample, the original timing. No DDS.
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "recorder/replay.h"

namespace nrmc::recorder {
namespace {

// Header topics of the pacer tests.
constexpr int kImage = 0, kFeatures = 1, kPrediction = 2, kModel = 3, kObject = 4;

recording::Sample At(int topic, int64_t source_ns, int64_t received_ns,
                     recording::SampleState state = recording::VALID) {
  recording::Sample s;
  s.set_topic(static_cast<uint32_t>(topic));
  s.set_source_ns(source_ns);
  s.set_received_mono_ns(received_ns);
  s.set_state(state);
  return s;
}

Pacer::Config LockstepConfig() {
  Pacer::Config c;
  c.replayed = {true, false, false, true, true};
  c.step = kImage;
  c.answers = {kFeatures, kPrediction};
  return c;
}

// A lockstep run as the recorder saw it: frame k's image at source time
// 100k, its features at 100k + 30, from frame 6 on (cancelling) a
// prediction at 100k + 50; the model at 590 (after features 5). Reception
// order is not causal: the features of frames 3 and 7 were received before
// their image (a large image is reassembled after the small features).
std::vector<recording::Sample> LockstepRun() {
  std::vector<recording::Sample> r;
  r.push_back(At(kObject, -50, -40));
  for (int k = 0; k < 10; ++k) {
    const int64_t t = 100 * k;
    recording::Sample image = At(kImage, t, t + 20), features = At(kFeatures, t + 30, t + 20);
    if (k == 3 || k == 7) {
      r.push_back(features);
      r.push_back(image);
    } else {
      r.push_back(image);
      r.push_back(features);
    }
    if (k >= 6) r.push_back(At(kPrediction, t + 50, t + 55));
    if (k == 5) r.push_back(At(kModel, 590, 595));
  }
  return r;
}

// Drives a pacer over `records` as the replay does (scan ahead, then the
// written stream), with a system under test that answers on demand; returns
// the expected answer counts at each write, as "topic:features/predictions".
std::vector<std::string> Drive(Pacer* p, const std::vector<recording::Sample>& records) {
  for (const recording::Sample& s : records) p->Scanned(s);  // the scan ahead covers everything here
  std::vector<std::string> log;
  int64_t now = 0;
  for (const recording::Sample& s : records) {
    if (!p->Replays(s)) continue;
    Pacer::Wait w = p->Before(s, now);
    for (int guard = 0; w.answers || w.until_ns > now; ++guard) {
      if (guard > 10) {
        ADD_FAILURE() << "the pacer never lets sample " << s.ShortDebugString() << " go";
        return log;
      }
      if (w.answers)
        for (size_t a = 0; a < p->expected().size(); ++a) p->Received(a, p->expected()[a] - p->received()[a]);
      if (w.until_ns > now) now = w.until_ns;
      w = p->Before(s, now);
    }
    log.push_back(std::to_string(s.topic()) + ":" + std::to_string(p->expected()[0]) + "/" +
                  std::to_string(p->expected()[1]));
    p->Written(s, true, now);
  }
  return log;
}

TEST(RecorderPacerTest, AnswersDueBeforeEachWriteFollowSourceTime) {
  Pacer p(LockstepConfig());
  const std::vector<std::string> log = Drive(&p, LockstepRun());
  const std::vector<std::string> want = {
      "4:0/0",                                   // the object model: before any step
      "0:0/0", "0:1/0", "0:2/0", "0:3/0", "0:4/0", "0:5/0",
      "3:6/0",                                   // the model: after features 0..5, no prediction (learning)
      "0:6/0", "0:7/1", "0:8/2", "0:9/3"};      // cancelling: a prediction per frame too
  EXPECT_EQ(log, want);
  EXPECT_EQ(p.steps(), 10u);
  const Pacer::Wait end = p.BeforeEnd();  // frame 9's answers are due at the end
  EXPECT_TRUE(end.answers);
  EXPECT_EQ(p.expected()[0], 10u);
  EXPECT_EQ(p.expected()[1], 4u);
  EXPECT_NE(p.Missing({"features", "predictions"}).find("features (9 of 10 received)"), std::string::npos)
      << p.Missing({"features", "predictions"});
}

// In file order (what a naive counter would use) frame 3's features come
// before image 3: they must not be due before image 3 is written.
TEST(RecorderPacerTest, ReceptionOrderDoesNotMatter) {
  std::vector<recording::Sample> run = LockstepRun();
  Pacer p(LockstepConfig());
  for (const recording::Sample& s : run) p.Scanned(s);
  int64_t now = 0;
  for (const recording::Sample& s : run) {
    if (!p.Replays(s)) continue;
    if (s.topic() == kImage && s.source_ns() == 300) {
      EXPECT_FALSE(p.Before(s, now).answers && p.expected()[0] > 3) << "features 3 due before image 3";
      EXPECT_EQ(p.expected()[0], 3u);
      return;
    }
    (void)p.Before(s, now);
    for (size_t a = 0; a < 2; ++a) p.Received(a, p.expected()[a] - p.received()[a]);
    ASSERT_FALSE(p.Before(s, now).answers);
    p.Written(s, true, now);
  }
  FAIL() << "image 3 not reached";
}

TEST(RecorderPacerTest, MissingAnswersHoldTheNextWrite) {
  Pacer p(LockstepConfig());
  const auto run = LockstepRun();
  for (const auto& s : run) p.Scanned(s);
  ASSERT_TRUE(p.Replays(run[0]));
  p.Written(run[0], true, 0);  // the object model
  ASSERT_TRUE(p.Replays(run[1]));
  EXPECT_FALSE(p.Before(run[1], 0).answers);
  p.Written(run[1], true, 0);  // image 0
  const recording::Sample& image1 = run[3];
  ASSERT_EQ(image1.source_ns(), 100);
  EXPECT_TRUE(p.Before(image1, 0).answers) << "features 0 have not come";
  p.Received(0, 1);
  EXPECT_FALSE(p.Before(image1, 0).answers);
  EXPECT_TRUE(p.AnswersComplete());
}

// Answers written before the first step (a recorder that started late) are
// not expected; the answers to an undecodable (skipped) step are not either.
TEST(RecorderPacerTest, AnswersBeforeTheFirstStepAndToSkippedStepsAreNotExpected) {
  Pacer p(LockstepConfig());
  std::vector<recording::Sample> run = {At(kFeatures, 5, 5), At(kFeatures, 6, 6), At(kImage, 10, 11),
                                        At(kFeatures, 15, 16), At(kImage, 20, 21), At(kFeatures, 25, 26),
                                        At(kImage, 30, 31), At(kFeatures, 35, 36), At(kImage, 40, 41)};
  for (const auto& s : run) p.Scanned(s);
  int64_t now = 0;
  std::vector<uint64_t> due;
  for (const auto& s : run) {
    if (!p.Replays(s)) continue;
    (void)p.Before(s, now);
    due.push_back(p.expected()[0]);
    for (size_t a = 0; a < 2; ++a) p.Received(a, p.expected()[a] - p.received()[a]);
    p.Written(s, /*decoded=*/s.source_ns() != 20, now);  // image 20 did not decode
  }
  // image 10: nothing due (5, 6 precede the first step); image 20: features 15;
  // image 30: features 25 answered the skipped image 20 -> not due; image 40: 35.
  EXPECT_EQ(due, (std::vector<uint64_t>{0, 1, 1, 2}));
}

TEST(RecorderPacerTest, AnAnswerTopicNotRecordedMeansOnePerStep) {
  Pacer::Config c = LockstepConfig();
  c.answers = {kFeatures, -1};
  Pacer p(c);
  const auto run = LockstepRun();
  (void)Drive(&p, run);
  EXPECT_EQ(p.expected()[1], 10u);  // one per image written
}

TEST(RecorderPacerTest, SettleOnceBeforeANonStepSampleAfterTheSteps) {
  Pacer::Config c = LockstepConfig();
  c.settle_ns = 1000;
  Pacer p(c);
  for (const auto& s : LockstepRun()) p.Scanned(s);
  const recording::Sample object = At(kObject, -50, -40), image0 = At(kImage, 0, 20),
                          model = At(kModel, 590, 595), model2 = At(kModel, 591, 596), image6 = At(kImage, 600, 620);
  EXPECT_EQ(p.Before(object, 0).until_ns, 0) << "no settle before the first step";
  p.Written(object, true, 0);
  EXPECT_EQ(p.Before(image0, 0).until_ns, 0);
  p.Written(image0, true, 0);
  p.Received(0, 6);  // as if frames 0..5 had been answered
  Pacer::Wait w = p.Before(model, 50);
  EXPECT_FALSE(w.answers);
  EXPECT_EQ(w.until_ns, 1050);
  EXPECT_EQ(p.Before(model, 700).until_ns, 1050) << "the settle is measured from its start";
  EXPECT_EQ(p.Before(model, 1050).until_ns, 0);
  p.Written(model, true, 1050);
  EXPECT_EQ(p.Before(model2, 1050).until_ns, 0) << "once per gap between steps";
  p.Written(model2, true, 1050);
  EXPECT_EQ(p.Before(image6, 1050).until_ns, 0) << "steps do not settle";
}

TEST(RecorderPacerTest, OriginalRateKeepsTheRecordedGaps) {
  Pacer::Config c;
  c.replayed = {true, true};
  c.original_rate = true;
  Pacer p(c);
  const recording::Sample a = At(0, 0, 1000), b = At(1, 0, 1700), d = At(0, 0, 1650);
  EXPECT_EQ(p.Before(a, 50).until_ns, 0) << "the first sample goes at once";
  p.Written(a, true, 50);
  EXPECT_EQ(p.Before(b, 60).until_ns, 750);  // 700 after the previous write
  p.Written(b, true, 900);                   // written late (e.g. an ack wait)
  EXPECT_EQ(p.Before(d, 900).until_ns, 0) << "a recorded gap below zero is no gap";
  Pacer::Config m = c;
  m.original_rate = false;
  Pacer max(m);
  max.Written(a, true, 50);
  EXPECT_EQ(max.Before(b, 60).until_ns, 0) << "max: no delays";
}

TEST(RecorderPacerTest, DisposeRecordsAreNotReplayed) {
  Pacer p(LockstepConfig());
  EXPECT_TRUE(p.Replays(At(kImage, 0, 0)));
  EXPECT_FALSE(p.Replays(At(kImage, 0, 0, recording::UNREGISTERED)));
  EXPECT_FALSE(p.Replays(At(kModel, 0, 0, recording::DISPOSED)));
  EXPECT_FALSE(p.Replays(At(kFeatures, 0, 0)));
  EXPECT_EQ(p.dropped_invalid(), 2u);
}

}  // namespace
}  // namespace nrmc::recorder
