// nrmc-monitor's command line end to end: bad usage exits 2 with a message
// naming the bad argument (before any DDS), --help exits 0, and commands on
// an empty domain: ps and topics succeed with nothing to list, commands that
// need data (echo --count, hz) exit 1 saying what was missing.
//
// DDS domains (tests/monitor: 180..189, one per test):
//   183 EmptyDomain
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "monitor_util.h"

namespace nrmc::itest {
namespace {

constexpr unsigned kDomainEmpty = 183;

RunResult Monitor(std::vector<std::string> args) {
  args.insert(args.begin(), MonitorBinary());
  return RunCommand(args, 30);
}

TEST(MonitorUsageTest, BadUsageExits2NamingTheArgument) {
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{"ps", "--domain", "231"}, "nrmc-monitor: --domain 231: not an integer in [0, 230]"},
      {{"topics", "--domain", "seven"}, "nrmc-monitor: --domain seven: not an integer in [0, 230]"},
      {{"hz", "nrmc/camera/imag"}, "nrmc-monitor: unknown topic 'nrmc/camera/imag' (known: nrmc/camera/image, "},
      {{"echo", "nrmc/nope", "--count", "1"}, "nrmc-monitor: unknown topic 'nrmc/nope' (known: "},
      {{"latency", "nrmc/camera/image", "bogus"}, "nrmc-monitor: unknown topic 'bogus'"},
      {{"hz"}, "nrmc-monitor: 'hz' needs a TOPIC"},
      {{"ps", "--verbose"}, "nrmc-monitor: '--verbose' is not an option of 'ps'"},
      {{"frob"}, "nrmc-monitor: unknown subcommand 'frob'"},
      {{}, "nrmc-monitor: no subcommand"},
      {{"watch", "--duration", "0"}, "nrmc-monitor: --duration 0: not a number of seconds in (0, "},
  };
  for (const Case& c : cases) {
    const RunResult r = Monitor(c.args);
    ASSERT_TRUE(r.started) << r.output;
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_EQ(r.output.rfind(c.message, 0), 0u) << "got: " << r.output;
    EXPECT_LT(r.seconds, 5) << "usage errors come before DDS";
  }
  // The known topics are all listed.
  const RunResult r = Monitor({"hz", "x"});
  for (const char* t : {"nrmc/camera/image", "nrmc/vision/features", "nrmc/control/twist", "nrmc/system/status"})
    EXPECT_NE(r.output.find(t), std::string::npos) << t;
}

TEST(MonitorUsageTest, HelpExits0) {
  const RunResult r = Monitor({"--help"});
  EXPECT_EQ(r.exit_code, 0);
  for (const char* sub : {"  ps ", "  topics ", "  hz TOPIC", "  echo TOPIC", "  latency ", "  watch "})
    EXPECT_NE(r.output.find(sub), std::string::npos) << sub << "\n" << r.output;
}

TEST(MonitorUsageTest, EmptyDomain) {
  const std::string d = std::to_string(kDomainEmpty);
  const RunResult ps = Monitor({"ps", "--domain", d, "--wait", "0.5"});
  EXPECT_EQ(ps.exit_code, 0) << ps.output;
  EXPECT_EQ(SplitLines(ps.output).size(), 1u) << "only the header\n" << ps.output;
  const RunResult topics = Monitor({"topics", "--domain", d, "--wait", "0.5"});
  EXPECT_EQ(topics.exit_code, 0) << topics.output;
  EXPECT_EQ(topics.output, "(no topics discovered)\nWARNINGS\n  none\n");
  const RunResult echo = Monitor({"echo", "nrmc/control/twist", "--domain", d, "--count", "1", "--duration", "1"});
  EXPECT_EQ(echo.exit_code, 1) << echo.output;
  EXPECT_NE(echo.output.find("nrmc-monitor: echo: 0 of 1 samples on nrmc/control/twist"), std::string::npos)
      << echo.output;
  const RunResult hz = Monitor({"hz", "nrmc/camera/image", "--domain", d, "--duration", "1.5"});
  EXPECT_EQ(hz.exit_code, 1) << hz.output;
  EXPECT_NE(hz.output.find("nrmc/camera/image: no rate yet (0 samples in the window)"), std::string::npos) << hz.output;
  EXPECT_NE(hz.output.find("nrmc-monitor hz: nrmc/camera/image: no rate: 0 samples received"), std::string::npos)
      << hz.output;
  const RunResult watch = Monitor({"watch", "--domain", d, "--duration", "1"});
  EXPECT_EQ(watch.exit_code, 0) << watch.output;
  EXPECT_EQ(SplitLines(watch.output).size(), 1u) << watch.output;
}

}  // namespace
}  // namespace nrmc::itest
