// A realtime run survives the servo being killed: the launcher restarts it
// (ON_FAILURE), and while no fresh command arrives the camera stops instead
// of moving on a stale twist (tests/integration/data/realtime-short.pbtxt).
// Every component killed (and stopped) in lockstep: fault_test.cc.
//
// DDS domains (one per test; every integration test has its own, 100..229):
//   120 KillServoInRealtimeRestartsAndCameraStops
#include <signal.h>

#include <cstdio>
#include <regex>
#include <string>

#include <gtest/gtest.h>

#include "process_util.h"

namespace nrmc::itest {
namespace {

constexpr unsigned kDomainKillServo = 120;

TEST(RestartTest, KillServoInRealtimeRestartsAndCameraStops) {
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  const auto start = Clock::now();
  std::string error;
  std::unique_ptr<Process> launch =
      Process::Start({LaunchBinary(), DataFile("realtime-short.pbtxt"), "--domain", std::to_string(kDomainKillServo),
                      "--out", tmp / "out", "--timeout", "90"},
                     &error);
  ASSERT_NE(launch, nullptr) << error;

  const std::optional<std::string> started = launch->WaitForLine("launcher: started servo-controller (pid", 30);
  ASSERT_TRUE(started.has_value()) << Tail(launch->lines());
  std::smatch m;
  ASSERT_TRUE(std::regex_search(*started, m, std::regex("\\(pid ([0-9]+)\\)"))) << *started;
  const pid_t servo = static_cast<pid_t>(std::stol(m[1].str()));

  // Cancelling has begun when the servo captures s_d; kill it 2 s into cancelling.
  ASSERT_TRUE(launch->WaitForLine("servo-controller: s_d captured", 60).has_value()) << Tail(launch->lines());
  launch->ReadFor(2.0);
  ASSERT_TRUE(launch->Running()) << Tail(launch->lines());
  ASSERT_EQ(kill(servo, SIGKILL), 0) << "servo-controller (pid " << servo << ") is not running";
  std::printf("[integration] killed servo-controller (pid %d) at %.1f s\n", static_cast<int>(servo),
              SecondsSince(start));

  ASSERT_TRUE(launch->Wait(120)) << "nrmc-launch still running\n" << Tail(launch->lines());
  std::printf("[integration] realtime run with a servo restart: %.1f s\n", SecondsSince(start));
  const std::vector<std::string>& lines = launch->lines();
  EXPECT_EQ(launch->exit_code(), 0) << Tail(lines, 80);
  EXPECT_GE(FindLine(lines, "launcher: servo-controller killed by signal 9"), 0) << Tail(lines, 80);
  EXPECT_GE(FindLine(lines, "launcher: restarting servo-controller (1/3)"), 0) << Tail(lines, 80);
  EXPECT_EQ(CountLines(lines, "launcher: started servo-controller (pid"), 2) << Tail(lines, 80);
  const std::vector<Started> pids = StartedPids(lines);
  pid_t restarted = 0;
  for (const Started& s : pids)
    if (s.name == "servo-controller" && s.pid != servo) restarted = s.pid;
  EXPECT_NE(restarted, 0) << "no second servo-controller pid";
  for (const Started& s : pids) EXPECT_TRUE(ProcessGone(s.pid)) << s.name << " (pid " << s.pid << ") left behind";

  const std::string summary = ReadFile(tmp / "out/summary.json");
  ASSERT_FALSE(summary.empty()) << Tail(lines, 80);
  const double stops = JsonNumber(summary, "stale_twist_stops").value_or(-1);
  const double max_age = JsonNumber(summary, "max_applied_command_age_ms").value_or(-1);
  const double stale_s = JsonNumber(summary, "stale_twist_s").value_or(-1);
  const double without = JsonNumber(summary, "frames_without_twist").value_or(-1);
  std::printf("[integration] stale_twist_stops %.0f, frames_without_twist %.0f, max_applied_command_age_ms %.3f, "
              "ratio %.4f\n",
              stops, without, max_age, JsonNumber(summary, "ratio").value_or(-1));
  EXPECT_NEAR(stale_s, 0.05, 1e-12);
  EXPECT_GT(stops, 0) << "the camera never stopped while the servo was down";
  EXPECT_GT(without, 0);
  EXPECT_GT(max_age, 0) << "no command was applied while cancelling";
  EXPECT_LE(max_age, stale_s * 1000) << "the camera moved on a stale command";
  EXPECT_NE(summary.find("\"clock\": \"realtime\""), std::string::npos);
  // The restarted servo resumes the original target (s_d latched by the tracker):
  // only the ~0.25 s without commands costs (measured 0.12; a new s_d gave 0.84-1.02).
  const int restart_line = FindLine(lines, "launcher: restarting servo-controller (1/3)");
  bool resumed = false;
  for (size_t i = restart_line < 0 ? lines.size() : static_cast<size_t>(restart_line); i < lines.size(); ++i)
    resumed = resumed || (lines[i].find("s_d captured at frame") != std::string::npos &&
                          lines[i].find("latched reference") != std::string::npos);
  EXPECT_TRUE(resumed) << "the restarted servo did not take s_d from the latched reference\n" << Tail(lines, 80);
  EXPECT_LT(JsonNumber(summary, "ratio").value_or(1), 0.3);
}

}  // namespace
}  // namespace nrmc::itest
