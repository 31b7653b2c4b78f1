// runtime::KnownTopics (the one table of topic -> type -> writer QoS the
// recorder and the replay use) against what the five nodes declare: every
// "out" port of every node's --help must be in the table with the same type
// and the same QoS (lockstep and realtime variants), and every table topic
// must be written by some node. The nodes' Ports structs are the source;
// this test is what keeps the table from drifting. No DDS.
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "config.pb.h"
#include "process_util.h"
#include "runtime/raw_topic.h"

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
      if (p.direction != "out") continue;
      SCOPED_TRACE(node + " out " + p.topic + ": " + p.qos);
      const runtime::TopicInfo* t = runtime::FindTopic(p.topic);
      ASSERT_NE(t, nullptr) << "not in runtime::KnownTopics()";
      written.insert(p.topic);
      EXPECT_EQ(p.type, t->descriptor->m_typename);
      const std::string lockstep = runtime::DescribeQos(t->lockstep.qos, t->lockstep.params);
      const std::string realtime = runtime::DescribeQos(t->realtime.qos, t->realtime.params);
      const size_t rt = p.qos.find("realtime: ");
      if (rt == std::string::npos) {
        // One QoS for both clocks (a comment in parentheses may follow).
        EXPECT_EQ(p.qos.substr(0, lockstep.size()), lockstep);
        EXPECT_EQ(realtime, lockstep) << "the node has no realtime variant";
        continue;
      }
      std::string first = p.qos.substr(0, p.qos.find(';'));
      if (first.rfind("lockstep: ", 0) == 0) first = first.substr(10);
      EXPECT_EQ(first, lockstep);
      const std::string second = p.qos.substr(rt + 10);
      if (second.rfind("deadline = run.stale_twist_s", 0) == 0) {
        // The twist: the same profile with the stale-twist deadline (its default).
        EXPECT_EQ(t->realtime.qos, t->lockstep.qos);
        EXPECT_EQ(t->realtime.params.deadline_s, config::Run().stale_twist_s());
        EXPECT_EQ(t->lockstep.params.deadline_s, 0);
      } else {
        EXPECT_EQ(second, realtime);
      }
    }
  }
  for (const runtime::TopicInfo& t : runtime::KnownTopics())
    EXPECT_EQ(written.count(t.name), 1u) << t.name << " is in the table but no node writes it";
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
