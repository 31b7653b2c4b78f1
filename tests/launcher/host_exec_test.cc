// The command lines nrmc-launch --inventory builds per host kind (netns, ssh,
// scp), shell quoting of the remote command, and the tool lookup.
#include "launcher/host_exec.h"

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace nrmc::launcher {
namespace {

using Argv = std::vector<std::string>;

TEST(HostExecTest, ComponentArgv) {
  EXPECT_EQ(ComponentArgv("/b/predictor", "/out/predictor.pbtxt", 160),
            (Argv{"/b/predictor", "--config", "/out/predictor.pbtxt", "--domain", "160"}));
}

TEST(HostExecTest, NetnsExecsEnvThenTheComponent) {
  EXPECT_EQ(NetnsArgv("/usr/sbin/ip", "nrmc-t-h2", HostEnv("file:///out/cyclonedds-h2.xml", "h2"),
                      ComponentArgv("/b/predictor", "/out/predictor.pbtxt", 160)),
            (Argv{"/usr/sbin/ip", "netns", "exec", "nrmc-t-h2", "env", "CYCLONEDDS_URI=file:///out/cyclonedds-h2.xml",
                  "NRMC_HOST=h2", "/b/predictor", "--config", "/out/predictor.pbtxt", "--domain", "160"}));
}

TEST(HostExecTest, SshRunsOneQuotedRemoteCommandOnATerminal) {
  EXPECT_EQ(SshArgv("/usr/bin/ssh", "nrmc@m2", HostEnv("file:///tmp/nrmc-run/cyclonedds-m2.xml", "m2"),
                    ComponentArgv("/opt/nrmc/bin/camera-sim", "/tmp/nrmc-run/camera-sim.pbtxt", 5)),
            (Argv{"/usr/bin/ssh", "-tt", "-o", "BatchMode=yes", "-o", "ConnectTimeout=10", "nrmc@m2",
                  "exec env CYCLONEDDS_URI=file:///tmp/nrmc-run/cyclonedds-m2.xml NRMC_HOST=m2 /opt/nrmc/bin/camera-sim "
                  "--config /tmp/nrmc-run/camera-sim.pbtxt --domain 5"}));
  // Words a shell would split or expand are quoted.
  const Argv argv = SshArgv("ssh", "m2", HostEnv("file:///a b/x.xml", "m2"), {"/opt/my bin/predictor", "--config", "$HOME/c"});
  EXPECT_EQ(argv.back(),
            "exec env 'CYCLONEDDS_URI=file:///a b/x.xml' NRMC_HOST=m2 '/opt/my bin/predictor' --config '$HOME/c'");
}

TEST(HostExecTest, CopiesAndFetchesWithScp) {
  EXPECT_EQ(
      SshMkdirArgv("/usr/bin/ssh", "me@m2", "/tmp/nrmc-run"),
      (Argv{"/usr/bin/ssh", "-o", "BatchMode=yes", "-o", "ConnectTimeout=10", "me@m2", "mkdir -p /tmp/nrmc-run"}));
  EXPECT_EQ(ScpToArgv("/usr/bin/scp", {"/out/cyclonedds-m2.xml", "/out/predictor.pbtxt"}, "me@m2", "/tmp/nrmc-run"),
            (Argv{"/usr/bin/scp", "-q", "-o", "BatchMode=yes", "-o", "ConnectTimeout=10", "/out/cyclonedds-m2.xml",
                  "/out/predictor.pbtxt", "me@m2:/tmp/nrmc-run/"}));
  EXPECT_EQ(ScpFromArgv("/usr/bin/scp", "me@m2", "/tmp/nrmc-run/summary.json", "/out/summary.json"),
            (Argv{"/usr/bin/scp", "-q", "-o", "BatchMode=yes", "-o", "ConnectTimeout=10",
                  "me@m2:/tmp/nrmc-run/summary.json", "/out/summary.json"}));
}

TEST(HostExecTest, ShellQuoteRoundTripsThroughSh) {
  EXPECT_EQ(ShellQuote("plain/path-1.2_x:y=z@h%+,"), "plain/path-1.2_x:y=z@h%+,");
  EXPECT_EQ(ShellQuote(""), "''");
  EXPECT_EQ(ShellQuote("it's"), "'it'\\''s'");
  EXPECT_EQ(ShellJoin({"echo", "a b", "~"}), "echo 'a b' '~'");
  // What sh makes of the joined words is the words.
  const Argv words = {"printf", "[%s]", "a b", "it's", "$HOME", "`x`", "\\n", "*", ""};
  FILE* p = popen(ShellJoin(words).c_str(), "r");
  ASSERT_NE(p, nullptr);
  char buf[256] = {};
  const size_t n = fread(buf, 1, sizeof buf - 1, p);
  EXPECT_EQ(WEXITSTATUS(pclose(p)), 0);
  EXPECT_EQ(std::string(buf, n), "[a b][it's][$HOME][`x`][\\n][*][]");
}

TEST(HostExecTest, FindToolSearchesPathThenSbin) {
  const Result<std::string> sh = FindTool("sh");
  ASSERT_TRUE(sh.ok()) << sh.status().message();
  EXPECT_EQ(sh->front(), '/');
  const char* saved = std::getenv("PATH");
  const std::string path = saved != nullptr ? saved : "";
  setenv("PATH", "/nonexistent", 1);
  const Result<std::string> sh2 = FindTool("sh");  // found in the fallback directories
  const Result<std::string> none = FindTool("no-such-tool-nrmc");
  setenv("PATH", path.c_str(), 1);
  EXPECT_TRUE(sh2.ok());
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.status().message().find("no executable 'no-such-tool-nrmc' in /nonexistent:/usr/sbin"),
            std::string::npos);
  EXPECT_EQ(FileUri("/out/x.xml"), "file:///out/x.xml");
}

}  // namespace
}  // namespace nrmc::launcher
