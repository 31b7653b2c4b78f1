// Failing fast (docs/design.md, "Failing fast"): a run that cannot work stops
// within seconds with its cause in the launcher's output. The oscillatory run
// of tests/integration/data/oscillatory-out-of-view.pbtxt sways a feature out
// of the image early in learning: compose validation warns before the run,
// feature-tracker publishes FAILED and exits 1 once the feature is lost for
// good, the launcher does not restart it (exit 1 is a failure of the run, not
// a crash) and stops every component.
//
// DDS domains (one per test; every integration test has its own, 100..229):
//   177 OutOfViewRunFailsWithinSecondsNamingTheTrackerAndTheCause
#include <string>

#include <gtest/gtest.h>

#include "process_util.h"

namespace nrmc::itest {
namespace {

constexpr unsigned kDomainOutOfView = 177;

TEST(FailFastTest, OutOfViewRunFailsWithinSecondsNamingTheTrackerAndTheCause) {
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  const auto start = Clock::now();
  // The --timeout is a safety net only: the run must end long before it.
  const LaunchResult r = Launch(DataFile("oscillatory-out-of-view.pbtxt"), kDomainOutOfView, tmp / "out", 60,
                                {"--quiet"});
  const double seconds = SecondsSince(start);
  std::printf("[integration] out-of-view run failed after %.1f s\n", seconds);
  ASSERT_TRUE(r.run.started) << r.run.output;
  EXPECT_FALSE(r.run.timed_out) << Tail(r.lines);
  EXPECT_EQ(r.run.exit_code, 1) << Tail(r.lines);
  EXPECT_LT(seconds, 10.0) << Tail(r.lines);

  // The warning, before anything started.
  const long warning = FindLine(r.lines, "launcher: warning: camera_sim.motion: point ");
  ASSERT_GE(warning, 0) << Tail(r.lines);
  EXPECT_NE(r.lines[warning].find("leaves the image"), std::string::npos) << r.lines[warning];
  const std::vector<Started> started = StartedPids(r.lines);
  ASSERT_FALSE(started.empty()) << Tail(r.lines);
  EXPECT_LT(static_cast<size_t>(warning), started.front().line) << Tail(r.lines);

  // The launcher's verdict names the component and the cause; no restart was tried.
  const long failed = FindLine(r.lines, "launcher: run failed: ");
  ASSERT_GE(failed, 0) << Tail(r.lines);
  EXPECT_NE(r.lines[failed].find("run failed: feature-tracker failed: "), std::string::npos) << r.lines[failed];
  EXPECT_NE(r.lines[failed].find("lost"), std::string::npos) << r.lines[failed];
  EXPECT_EQ(FindLine(r.lines, "launcher: restarting feature-tracker"), -1) << Tail(r.lines);

  // Every component is gone (nrmc-launch reaped them before it exited).
  for (const Started& s : started) EXPECT_TRUE(ProcessGone(s.pid)) << s.name << " (pid " << s.pid << ") remains";
}

}  // namespace
}  // namespace nrmc::itest
