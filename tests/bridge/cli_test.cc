// nrmc-bridge's command line: usage errors (exit 2), an address that is not
// one and a port in use (exit 1, named). DDS domain 72.
#include <gtest/gtest.h>

#include <memory>
#include <regex>
#include <string>
#include <vector>

#include "process_util.h"

namespace nrmc::itest {
namespace {

constexpr unsigned kDomainCli = 72;

std::string BridgeBinary() { return NRMC_BRIDGE_BINARY; }

TEST(BridgeCliTest, BadArgumentsAndABusyPortAreErrors) {
  const std::string domain = std::to_string(kDomainCli);
  for (const std::vector<std::string>& args : std::vector<std::vector<std::string>>{
           {"--listen", "8765"}, {"--listen", "127.0.0.1:65536"}, {"--queue", "0"}, {"--domain", "999"}, {"--bogus"}}) {
    std::vector<std::string> argv = {BridgeBinary(), "--domain", domain};
    argv.insert(argv.end(), args.begin(), args.end());
    const RunResult r = RunCommand(argv, 20);
    EXPECT_EQ(r.exit_code, 2) << args[0] << ": " << r.output;
    EXPECT_NE(r.output.find("usage: nrmc-bridge"), std::string::npos) << r.output;
  }
  std::unique_ptr<Process> first = Process::Start({BridgeBinary(), "--domain", domain, "--listen", "127.0.0.1:0"});
  ASSERT_TRUE(first);
  const std::optional<std::string> serving = first->WaitForLine("nrmc-bridge: serving domain", 20);
  ASSERT_TRUE(serving) << first->output();
  std::smatch m;
  ASSERT_TRUE(std::regex_search(*serving, m, std::regex("ws://127\\.0\\.0\\.1:([0-9]+)"))) << *serving;
  const std::string port = m[1].str();
  const RunResult busy = RunCommand({BridgeBinary(), "--domain", domain, "--listen", "127.0.0.1:" + port}, 20);
  EXPECT_EQ(busy.exit_code, 1) << busy.output;
  EXPECT_NE(busy.output.find("listen on 127.0.0.1:" + port), std::string::npos) << busy.output;
  const RunResult bad = RunCommand({BridgeBinary(), "--domain", domain, "--listen", "not-an-address:1"}, 20);
  EXPECT_EQ(bad.exit_code, 1) << bad.output;
  EXPECT_NE(bad.output.find("not an IP address"), std::string::npos) << bad.output;
}

}  // namespace
}  // namespace nrmc::itest
