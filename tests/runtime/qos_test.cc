// runtime/qos: each named profile, read back from the dds_qos_t MakeQos
// builds, means what qos.h documents, and DescribeQos says so.
#include "runtime/qos.h"
#include "runtime/topic_table.h"

#include <string>

#include <dds/dds.h>
#include <gtest/gtest.h>

namespace nrmc::runtime {
namespace {

struct Read {
  bool has_reliability = false, has_durability = false, has_history = false, has_deadline = false,
       has_liveliness = false;
  dds_reliability_kind_t reliability{};
  dds_duration_t max_blocking = 0;
  dds_durability_kind_t durability{};
  dds_history_kind_t history{};
  int32_t depth = 0;
  dds_duration_t deadline = 0;
  dds_liveliness_kind_t liveliness{};
  dds_duration_t lease = 0;
};

Read ReadBack(QosProfile profile, const QosParams& params = {}) {
  Qos q = MakeQos(profile, params);
  EXPECT_NE(q.get(), nullptr);
  Read r;
  r.has_reliability = dds_qget_reliability(q.get(), &r.reliability, &r.max_blocking);
  r.has_durability = dds_qget_durability(q.get(), &r.durability);
  r.has_history = dds_qget_history(q.get(), &r.history, &r.depth);
  r.has_deadline = dds_qget_deadline(q.get(), &r.deadline);
  r.has_liveliness = dds_qget_liveliness(q.get(), &r.liveliness, &r.lease);
  return r;
}

bool Contains(const std::string& s, const std::string& needle) { return s.find(needle) != std::string::npos; }

// Durability unset means volatile (the DDS default).
bool IsVolatile(const Read& r) { return !r.has_durability || r.durability == DDS_DURABILITY_VOLATILE; }

TEST(QosTest, StreamIsReliableKeepLastDepth) {
  const Read r = ReadBack(QosProfile::kStream, QosParams{.depth = 7});
  ASSERT_TRUE(r.has_reliability);
  EXPECT_EQ(r.reliability, DDS_RELIABILITY_RELIABLE);
  EXPECT_GT(r.max_blocking, 0);
  ASSERT_TRUE(r.has_history);
  EXPECT_EQ(r.history, DDS_HISTORY_KEEP_LAST);
  EXPECT_EQ(r.depth, 7);
  EXPECT_TRUE(IsVolatile(r));
  EXPECT_FALSE(r.has_deadline);  // deadline_s = 0: none
  const Read d = ReadBack(QosProfile::kStream);
  EXPECT_EQ(d.depth, QosParams{}.depth);

  const Read with_deadline = ReadBack(QosProfile::kStream, QosParams{.depth = 4, .deadline_s = 0.25});
  ASSERT_TRUE(with_deadline.has_deadline);
  EXPECT_EQ(with_deadline.deadline, DDS_MSECS(250));
  EXPECT_EQ(with_deadline.depth, 4);

  EXPECT_EQ(DescribeQos(QosProfile::kStream, QosParams{.depth = 7}), "reliable, keep-last 7");
  const std::string desc = DescribeQos(QosProfile::kStream, QosParams{.depth = 4, .deadline_s = 0.25});
  EXPECT_TRUE(Contains(desc, "reliable")) << desc;
  EXPECT_TRUE(Contains(desc, "keep-last 4")) << desc;
  EXPECT_TRUE(Contains(desc, "deadline 0.25 s")) << desc;
}

TEST(QosTest, StreamLatestIsBestEffortKeepLastDepth) {
  const Read r = ReadBack(QosProfile::kStreamLatest, QosParams{.depth = 2});
  ASSERT_TRUE(r.has_reliability);
  EXPECT_EQ(r.reliability, DDS_RELIABILITY_BEST_EFFORT);
  ASSERT_TRUE(r.has_history);
  EXPECT_EQ(r.history, DDS_HISTORY_KEEP_LAST);
  EXPECT_EQ(r.depth, 2);
  EXPECT_EQ(HistoryDepth(QosProfile::kStreamLatest, QosParams{.depth = 2}), 2);
  EXPECT_TRUE(IsVolatile(r));
  EXPECT_FALSE(r.has_deadline);
  const std::string desc = DescribeQos(QosProfile::kStreamLatest, QosParams{.depth = 2});
  EXPECT_TRUE(Contains(desc, "best-effort")) << desc;
  EXPECT_TRUE(Contains(desc, "keep-last 2")) << desc;
}

// The realtime image keeps two frames: one late tick (the next frame right
// behind it) or one late wake-up of the tracker costs no frame.
TEST(QosTest, TheRealtimeImageKeepsTwoFrames) {
  RunQos run;
  run.realtime = true;
  const Result<Port> p = PortFor(topics::kImage, run);
  ASSERT_TRUE(p.ok()) << p.status().message();
  EXPECT_EQ(p->qos, QosProfile::kStreamLatest);
  EXPECT_EQ(HistoryDepth(p->qos, p->params), 2);
  EXPECT_EQ(DescribeTopicQos(*FindTopic(topics::kImage)),
            "lockstep: reliable, keep-last 16; realtime: best-effort, keep-last 2");
}

TEST(QosTest, StateIsReliableKeepLastOneVolatile) {
  const Read r = ReadBack(QosProfile::kState);
  ASSERT_TRUE(r.has_reliability);
  EXPECT_EQ(r.reliability, DDS_RELIABILITY_RELIABLE);
  ASSERT_TRUE(r.has_history);
  EXPECT_EQ(r.history, DDS_HISTORY_KEEP_LAST);
  EXPECT_EQ(r.depth, 1);
  EXPECT_TRUE(IsVolatile(r));
  EXPECT_EQ(DescribeQos(QosProfile::kState), "reliable, keep-last 1");
}

TEST(QosTest, LatchedIsTransientLocal) {
  const Read r = ReadBack(QosProfile::kLatched);
  ASSERT_TRUE(r.has_reliability);
  EXPECT_EQ(r.reliability, DDS_RELIABILITY_RELIABLE);
  ASSERT_TRUE(r.has_durability);
  EXPECT_EQ(r.durability, DDS_DURABILITY_TRANSIENT_LOCAL);
  ASSERT_TRUE(r.has_history);
  EXPECT_EQ(r.history, DDS_HISTORY_KEEP_LAST);
  EXPECT_EQ(r.depth, 1);
  const std::string desc = DescribeQos(QosProfile::kLatched);
  EXPECT_TRUE(Contains(desc, "transient-local")) << desc;
  EXPECT_TRUE(Contains(desc, "reliable")) << desc;
  EXPECT_TRUE(Contains(desc, "keep-last 1")) << desc;
}

TEST(QosTest, CommandHasADeadlineWhenAsked) {
  const Read r = ReadBack(QosProfile::kCommand, QosParams{.deadline_s = 0.1});
  ASSERT_TRUE(r.has_reliability);
  EXPECT_EQ(r.reliability, DDS_RELIABILITY_RELIABLE);
  ASSERT_TRUE(r.has_history);
  EXPECT_EQ(r.history, DDS_HISTORY_KEEP_LAST);
  EXPECT_EQ(r.depth, 1);
  ASSERT_TRUE(r.has_deadline);
  EXPECT_EQ(r.deadline, DDS_MSECS(100));
  EXPECT_TRUE(IsVolatile(r));
  const std::string desc = DescribeQos(QosProfile::kCommand, QosParams{.deadline_s = 0.1});
  EXPECT_TRUE(Contains(desc, "reliable, keep-last 1")) << desc;
  EXPECT_TRUE(Contains(desc, "deadline 0.1 s")) << desc;

  // No deadline without deadline_s > 0 (the default is infinite).
  const Read none = ReadBack(QosProfile::kCommand);
  EXPECT_TRUE(!none.has_deadline || none.deadline == DDS_INFINITY);
  EXPECT_FALSE(Contains(DescribeQos(QosProfile::kCommand), "deadline"));
  const Read negative = ReadBack(QosProfile::kCommand, QosParams{.deadline_s = -1});
  EXPECT_FALSE(negative.has_deadline);
}

TEST(QosTest, StatusHasAutomaticLivelinessWithTheLease) {
  const Read r = ReadBack(QosProfile::kStatus);
  ASSERT_TRUE(r.has_reliability);
  EXPECT_EQ(r.reliability, DDS_RELIABILITY_RELIABLE);
  ASSERT_TRUE(r.has_durability);
  EXPECT_EQ(r.durability, DDS_DURABILITY_TRANSIENT_LOCAL);
  ASSERT_TRUE(r.has_history);
  EXPECT_EQ(r.history, DDS_HISTORY_KEEP_LAST);
  EXPECT_EQ(r.depth, 1);
  ASSERT_TRUE(r.has_liveliness);
  EXPECT_EQ(r.liveliness, DDS_LIVELINESS_AUTOMATIC);
  EXPECT_EQ(r.lease, DDS_SECS(3));  // QosParams{}.liveliness_lease_s

  const Read custom = ReadBack(QosProfile::kStatus, QosParams{.liveliness_lease_s = 1.5});
  ASSERT_TRUE(custom.has_liveliness);
  EXPECT_EQ(custom.liveliness, DDS_LIVELINESS_AUTOMATIC);
  EXPECT_EQ(custom.lease, DDS_MSECS(1500));

  const std::string desc = DescribeQos(QosProfile::kStatus);
  EXPECT_TRUE(Contains(desc, "automatic liveliness")) << desc;
  EXPECT_TRUE(Contains(desc, "transient-local")) << desc;
  EXPECT_TRUE(Contains(desc, "reliable")) << desc;
}

TEST(QosTest, OnlyStatusSetsLiveliness) {
  for (QosProfile p : {QosProfile::kStream, QosProfile::kStreamLatest, QosProfile::kState, QosProfile::kLatched,
                       QosProfile::kCommand}) {
    const Read r = ReadBack(p);
    EXPECT_FALSE(r.has_liveliness) << QosProfileName(p);
  }
}

TEST(QosTest, ProfileNames) {
  EXPECT_STREQ(QosProfileName(QosProfile::kStream), "stream");
  EXPECT_STREQ(QosProfileName(QosProfile::kStreamLatest), "stream-latest");
  EXPECT_STREQ(QosProfileName(QosProfile::kState), "state");
  EXPECT_STREQ(QosProfileName(QosProfile::kLatched), "latched");
  EXPECT_STREQ(QosProfileName(QosProfile::kCommand), "command");
  EXPECT_STREQ(QosProfileName(QosProfile::kStatus), "status");
}

}  // namespace
}  // namespace nrmc::runtime
