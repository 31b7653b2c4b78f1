// The launcher's verdict on lost hosts from the watchers' lines: a host is
// gone when the watchers of more than half of the other hosts lost it, so the
// cut host's own view (it loses everybody) does not condemn the others.
#include "launcher/host_watch.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace nrmc::launcher {
namespace {

bool Contains(const std::vector<std::string>& messages, const std::string& text) {
  for (const std::string& m : messages)
    if (m.find(text) != std::string::npos) return true;
  return false;
}

TEST(HostWatchTest, ParsesTheMonitorsHostLines) {
  const auto lost = ParseHostEvent("nrmc-monitor: host lost: h2 (predictor pid 12, servo-controller pid 13)");
  ASSERT_TRUE(lost.has_value());
  EXPECT_EQ(lost->kind, HostEvent::Kind::kLost);
  EXPECT_EQ(lost->host, "h2");
  EXPECT_EQ(lost->detail, "predictor pid 12, servo-controller pid 13");
  const auto back = ParseHostEvent("nrmc-monitor: host back: h-3.x (feature-tracker pid 7)");
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->kind, HostEvent::Kind::kBack);
  EXPECT_EQ(back->host, "h-3.x");
  const auto joined = ParseHostEvent("nrmc-monitor: host joined: h1");
  ASSERT_TRUE(joined.has_value());
  EXPECT_EQ(joined->kind, HostEvent::Kind::kJoined);
  EXPECT_EQ(joined->host, "h1");
  EXPECT_EQ(joined->detail, "");
  EXPECT_FALSE(ParseHostEvent("nrmc-monitor: participant joined: predictor on h2 pid 12").has_value());
  EXPECT_FALSE(ParseHostEvent("[h2/predictor] host lost: h1").has_value());
  EXPECT_FALSE(ParseHostEvent("nrmc-monitor: host lost: ").has_value());
}

TEST(HostWatchTest, ThreeHostsACutHostIsGoneOnlyWhenBothOthersLoseIt) {
  HostWatch watch({"h1", "h2", "h3"});
  // h2's link is cut: h2 loses h1 and h3, h1 and h3 lose h2.
  auto m = watch.OnLine("h2", "nrmc-monitor: host lost: h1 (camera-sim pid 1)");
  EXPECT_TRUE(Contains(m, "host h1 unreachable from h2 (camera-sim pid 1)"));
  EXPECT_FALSE(Contains(m, "is gone"));
  m = watch.OnLine("h1", "nrmc-monitor: host lost: h2 (predictor pid 2)");
  EXPECT_TRUE(Contains(m, "host h2 unreachable from h1"));
  EXPECT_FALSE(Contains(m, "is gone"));  // one of two others
  m = watch.OnLine("h2", "nrmc-monitor: host lost: h3 (servo-controller pid 3)");
  EXPECT_FALSE(Contains(m, "is gone"));
  m = watch.OnLine("h3", "nrmc-monitor: host lost: h2 (predictor pid 2)");
  EXPECT_TRUE(Contains(m, "host h2 is gone: lost from h1 and h3"));
  EXPECT_EQ(watch.gone(), (std::set<std::string>{"h2"}));
  // The same report again says nothing new.
  m = watch.OnLine("h3", "nrmc-monitor: host lost: h2 (predictor pid 2)");
  EXPECT_FALSE(Contains(m, "is gone"));
  // The link returns.
  m = watch.OnLine("h1", "nrmc-monitor: host back: h2 (predictor pid 2)");
  EXPECT_TRUE(Contains(m, "host h2 reachable again from h1"));
  EXPECT_TRUE(Contains(m, "host h2 is back: discovery recovered"));
  EXPECT_TRUE(watch.gone().empty());
  m = watch.OnLine("h3", "nrmc-monitor: host back: h2 (predictor pid 2)");
  EXPECT_FALSE(Contains(m, "is back"));
}

TEST(HostWatchTest, TwoHostsEachSideLosesTheOther) {
  HostWatch watch({"a", "b"});
  EXPECT_TRUE(Contains(watch.OnLine("a", "nrmc-monitor: host lost: b"), "host b is gone: lost from a"));
  EXPECT_TRUE(Contains(watch.OnLine("b", "nrmc-monitor: host lost: a"), "host a is gone: lost from b"));
}

TEST(HostWatchTest, IgnoresOtherLinesAndReportsAboutItself) {
  HostWatch watch({"h1", "h2", "h3"});
  EXPECT_TRUE(watch.OnLine("h1", "nrmc-monitor: participant left: predictor").empty());
  EXPECT_TRUE(watch.OnLine("h1", "nrmc-monitor: host joined: h2 (predictor pid 2)").empty());
  EXPECT_TRUE(watch.OnLine("h1", "nrmc-monitor: host lost: h1").empty());
  // A host that is no watcher (no components there) is judged by all watchers.
  HostWatch partial({"h1", "h2"});
  EXPECT_FALSE(Contains(partial.OnLine("h1", "nrmc-monitor: host lost: h9"), "is gone"));
  EXPECT_TRUE(Contains(partial.OnLine("h2", "nrmc-monitor: host lost: h9"), "host h9 is gone"));
}

}  // namespace
}  // namespace nrmc::launcher
