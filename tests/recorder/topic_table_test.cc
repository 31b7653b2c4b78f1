// runtime::KnownTopics (runtime/topic_table.h: the one table of topic ->
// type -> QoS that the nodes, the recorder, the replay and the monitor use)
// against what the five nodes say in --help: every port of every node is a
// table topic with the table's type and QoS, and every table topic is
// written by exactly one node. No DDS.
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "config.pb.h"
#include "process_util.h"
#include "runtime/raw_topic.h"
#include "runtime/types.h"

namespace nrmc::itest {
namespace {

struct HelpPort {
  std::string node, direction, topic, type, qos;
};

std::vector<HelpPort> Ports(const std::string& node) {
  const RunResult r = RunCommand({ComponentBinary(node), "--help"}, 30);
  EXPECT_EQ(r.exit_code, 0) << node << ": " << r.output;
  std::vector<HelpPort> out;
  static const std::regex re(R"(^  (in|out) +(\S+) +(\S+) +(.*)$)");
  std::istringstream in(r.output);
  bool ports = false;
  for (std::string line; std::getline(in, line);) {
    if (line == "Ports:") ports = true;
    std::smatch m;
    if (ports && std::regex_match(line, m, re)) out.push_back({node, m[1], m[2], m[3], m[4]});
  }
  EXPECT_FALSE(out.empty()) << node << " --help lists no ports:\n" << r.output;
  return out;
}

TEST(RecorderTopicTableTest, MatchesEveryNodesPorts) {
  std::set<std::string> written;
  for (const std::string& node : ComponentNames()) {
    for (const HelpPort& p : Ports(node)) {
      SCOPED_TRACE(node + " " + p.direction + " " + p.topic + ": " + p.qos);
      const runtime::TopicInfo* t = runtime::FindTopic(p.topic);
      ASSERT_NE(t, nullptr) << "not in runtime::KnownTopics()";
      EXPECT_EQ(p.type, t->type_name());
      // The QoS printed is the table's (a note in parentheses may follow).
      const std::string qos = runtime::DescribeTopicQos(*t);
      EXPECT_EQ(p.qos.substr(0, qos.size()), qos);
      if (p.direction == "out") written.insert(p.topic);
    }
  }
  for (const runtime::TopicInfo& t : runtime::KnownTopics())
    EXPECT_EQ(written.count(t.name), 1u) << t.name << " is in the table but no node writes it";
}

// The table's writer and readers (the source of the security permissions,
// docs/design.md "Security") are exactly each node's "out" and "in" ports.
TEST(RecorderTopicTableTest, WritersAndReadersAreTheNodesPorts) {
  for (const std::string& node : ComponentNames()) {
    std::set<std::string> in, out, table_in, table_out;
    for (const HelpPort& p : Ports(node)) (p.direction == "in" ? in : out).insert(p.topic);
    for (const runtime::TopicInfo& t : runtime::KnownTopics()) {
      if (runtime::ReadBy(t, node)) table_in.insert(t.name);
      if (runtime::WrittenBy(t, node)) table_out.insert(t.name);
    }
    EXPECT_EQ(in, table_in) << node << ": --help \"in\" ports against the table's read_by";
    EXPECT_EQ(out, table_out) << node << ": --help \"out\" ports against the table's written_by";
  }
  EXPECT_FALSE(runtime::ReadBy(*runtime::FindTopic(runtime::topics::kTwist), "servo-controller"));
  EXPECT_TRUE(runtime::ReadBy(*runtime::FindTopic(runtime::topics::kFeatures), "predictor"));
}

// The twist is the one topic whose QoS depends on the run beyond the clock:
// its realtime deadline is the run's stale_twist_s; every other realtime
// port is the table's as it stands.
TEST(RecorderTopicTableTest, PortForSetsTheRunsDeadline) {
  runtime::RunQos realtime{true, 0.125};
  auto twist = runtime::PortFor(runtime::topics::kTwist, realtime);
  ASSERT_TRUE(twist.ok()) << twist.status().ToString();
  EXPECT_EQ(twist->params.deadline_s, 0.125);
  auto lockstep = runtime::PortFor(runtime::topics::kTwist, runtime::RunQos{});
  ASSERT_TRUE(lockstep.ok());
  EXPECT_EQ(lockstep->params.deadline_s, 0);
  auto image = runtime::PortFor(runtime::topics::kImage, realtime);
  ASSERT_TRUE(image.ok());
  EXPECT_EQ(image->qos, runtime::QosProfile::kStreamLatest);
  EXPECT_FALSE(runtime::PortFor("nrmc/no/such", realtime).ok());
  // A typed endpoint on a topic of another type is refused, naming both.
  const Status wrong = runtime::CheckTopicType<nrmc_control_Twist>(runtime::topics::kImage);
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.message().find("nrmc::camera::Image"), std::string::npos) << wrong.message();
  EXPECT_TRUE(runtime::CheckTopicType<nrmc_camera_Image>(runtime::topics::kImage).ok());
}

// The docs show the table: README.md's and docs/design.md's topic tables
// have one row per topic with the table's IDL type, QoS and writer, so a
// change to the table that the docs do not follow fails here.
TEST(RecorderTopicTableTest, TheDocsShowTheTable) {
  for (const std::string doc : {"README.md", "docs/design.md"}) {
    const std::string text = ReadFile(SourceDir() + "/" + doc);
    ASSERT_FALSE(text.empty()) << doc;
    for (const runtime::TopicInfo& t : runtime::KnownTopics()) {
      const std::string row_start = std::string("| `") + t.name + "` | `" + t.type_name() + "`";
      const size_t at = text.find(row_start);
      ASSERT_NE(at, std::string::npos) << doc << " has no row " << row_start;
      const std::string row = text.substr(at, text.find('\n', at) - at);
      EXPECT_NE(row.find("| " + runtime::DescribeTopicQos(t) + " |"), std::string::npos)
          << doc << ": " << row << "\nexpected the QoS | " << runtime::DescribeTopicQos(t) << " |";
      EXPECT_NE(row.find(std::string("| ") + t.written_by + " |"), std::string::npos)
          << doc << ": " << row << "\nexpected the writer " << t.written_by;
      const std::string writer_cell = std::string("| ") + t.written_by + " |";
      const std::string readers = row.substr(row.find(writer_cell) + writer_cell.size() - 1);
      for (const std::string& node : ComponentNames())
        EXPECT_EQ(readers.find(node) != std::string::npos, runtime::ReadBy(t, node))
            << doc << ": " << row << "\nthe readers column against the table's read_by for " << node;
    }
  }
}

TEST(RecorderTopicTableTest, NamesAreUniqueAndFound) {
  std::set<std::string> names;
  for (const runtime::TopicInfo& t : runtime::KnownTopics()) {
    EXPECT_TRUE(names.insert(t.name).second) << t.name;
    EXPECT_EQ(runtime::FindTopic(t.name), &t);
  }
  EXPECT_EQ(runtime::FindTopic("nrmc/no/such"), nullptr);
  for (auto p : {runtime::QosProfile::kStream, runtime::QosProfile::kStreamLatest, runtime::QosProfile::kState,
                 runtime::QosProfile::kLatched, runtime::QosProfile::kCommand, runtime::QosProfile::kStatus}) {
    auto back = runtime::QosProfileFromName(runtime::QosProfileName(p));
    ASSERT_TRUE(back.ok());
    EXPECT_EQ(*back, p);
  }
  EXPECT_FALSE(runtime::QosProfileFromName("fast").ok());
}

}  // namespace
}  // namespace nrmc::itest
