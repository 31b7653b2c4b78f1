// nrmc-simulate's command line: a bad value exits 2 naming the option; the
// options reach the run (--rhythms 2 learns the two-rhythm torus, which a
// motion of one rhythm cannot give: docs/design.md, "Two rhythms").
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

namespace nrmc {
namespace {

struct CliRun {
  int exit_code = -1;
  std::string output;  // stdout and stderr
};

CliRun Simulate(const std::string& args) {
  CliRun r;
  FILE* pipe = popen((std::string(NRMC_SIMULATE_BINARY) + " " + args + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return r;
  std::array<char, 4096> buffer;
  for (size_t n; (n = fread(buffer.data(), 1, buffer.size(), pipe)) > 0;) r.output.append(buffer.data(), n);
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

TEST(SimulateCliTest, RhythmsIsOneOrTwo) {
  const CliRun bad = Simulate("--rhythms 3");
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_NE(bad.output.find("nrmc-simulate: option --rhythms: bad value '3' (1 | 2)"), std::string::npos)
      << bad.output;
  const CliRun help = Simulate("--help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.output.find("--rhythms N"), std::string::npos) << help.output;
  const CliRun with_compose = Simulate("--compose compose/cardiac.pbtxt --rhythms 2");
  EXPECT_EQ(with_compose.exit_code, 2) << with_compose.output;
}

// The sway has one rhythm: with --rhythms 2 learning fails naming why (exit
// 1, the run cannot work); the same run with one rhythm cancels.
TEST(SimulateCliTest, RhythmsReachesTheLearner) {
  const std::string run = "--motion oscillatory --learn-seconds 10 --seconds 1 --settle-seconds 0.5";
  const CliRun two = Simulate(run + " --rhythms 2");
  EXPECT_EQ(two.exit_code, 1) << two.output;
  EXPECT_NE(two.output.find("one rhythm only"), std::string::npos) << two.output;
  const CliRun one = Simulate(run + " --rhythms 1");
  EXPECT_EQ(one.exit_code, 0) << one.output;
  EXPECT_NE(one.output.find("rho = "), std::string::npos) << one.output;
}

}  // namespace
}  // namespace nrmc
