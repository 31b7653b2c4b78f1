// SIGINT to nrmc-launch in the middle of a realtime run stops the whole graph:
// it exits 130, says it stopped its children, and none of the five processes
// is left (tests/integration/data/realtime-short.pbtxt).
//
// DDS domains (one per test; every integration test has its own, 100..229):
//   140 LauncherSigintLeavesNoChild
#include <signal.h>

#include <cstdio>
#include <set>
#include <string>

#include <gtest/gtest.h>

#include "process_util.h"

namespace nrmc::itest {
namespace {

constexpr unsigned kDomainSigint = 140;

TEST(SigintTest, LauncherSigintLeavesNoChild) {
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  std::string error;
  std::unique_ptr<Process> launch =
      Process::Start({LaunchBinary(), DataFile("realtime-short.pbtxt"), "--domain", std::to_string(kDomainSigint),
                      "--out", tmp / "out", "--timeout", "90"},
                     &error);
  ASSERT_NE(launch, nullptr) << error;
  // All five started, and the run is under way (learning).
  std::set<std::string> names;
  const auto start = Clock::now();
  while (names.size() < 5 && SecondsSince(start) < 30) {
    const std::optional<std::string> line = launch->ReadLine(30 - SecondsSince(start));
    if (!line) break;
    for (const Started& s : StartedPids({*line})) names.insert(s.name);
  }
  ASSERT_EQ(names.size(), 5u) << Tail(launch->lines());
  ASSERT_TRUE(launch->WaitForLine("camera-sim: graph ready", 30).has_value()) << Tail(launch->lines());
  launch->ReadFor(3.0);
  ASSERT_TRUE(launch->Running()) << "the run ended before SIGINT\n" << Tail(launch->lines());
  const std::vector<Started> children = StartedPids(launch->lines());
  ASSERT_EQ(children.size(), 5u);
  for (const Started& s : children) ASSERT_FALSE(ProcessGone(s.pid)) << s.name << " died before SIGINT";

  const auto interrupted = Clock::now();
  ASSERT_EQ(launch->Signal(SIGINT), 0);
  ASSERT_TRUE(launch->Wait(15)) << "nrmc-launch did not exit within 15 s of SIGINT\n" << Tail(launch->lines());
  std::printf("[integration] nrmc-launch exited %.2f s after SIGINT\n", SecondsSince(interrupted));
  const std::vector<std::string>& lines = launch->lines();
  EXPECT_EQ(launch->exit_code(), 130) << Tail(lines, 60);
  EXPECT_GE(FindLine(lines, "launcher: stopping: interrupted by SIGINT"), 0) << Tail(lines, 60);
  EXPECT_GE(FindLine(lines, "launcher: stopping camera-sim"), 0) << Tail(lines, 60);
  for (const Started& s : children) {
    EXPECT_TRUE(ProcessGone(s.pid)) << s.name << " (pid " << s.pid << ") is still there";
    const bool reported = FindLine(lines, "launcher: " + s.name + " exited") >= 0 ||
                          FindLine(lines, "launcher: " + s.name + " killed") >= 0;
    EXPECT_TRUE(reported) << s.name << ": no exit reported\n" << Tail(lines, 60);
  }
  // Every child reported stopped; no restart was attempted while stopping.
  EXPECT_EQ(CountLines(lines, "launcher: restarting"), 0) << Tail(lines, 60);
  EXPECT_EQ(CountLines(lines, "launcher: started"), 5);
  EXPECT_GE(FindLine(lines, "launcher: run failed: interrupted by SIGINT"), 0) << Tail(lines, 60);
}

}  // namespace
}  // namespace nrmc::itest
