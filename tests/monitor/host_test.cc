// The host-level lines of `nrmc-monitor watch`, in the exact format
// nrmc-launch parses (components/launcher/host_watch.h): node executables started directly
// with NRMC_HOST=hA (manifold-learner) and NRMC_HOST=hB (predictor and
// servo-controller), the monitor with NRMC_HOST=hM. SIGKILLing both hB
// processes gives, once their leases expired,
//   nrmc-monitor: host lost: hB (predictor pid P, servo-controller pid S)
// and a new hB process gives "host back: hB (predictor pid Q)"; a
// participant of this test process on hC that deletes itself "left", and
// hC is lost with it. The monitor's own host hM is never reported.
//
// DDS domains (tests/monitor: 180..189, one per test):
//   182 HostLostAndBack
#include <signal.h>

#include <algorithm>
#include <cstdio>
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "monitor_util.h"
#include "runtime/participant.h"
#include "runtime/status_reporter.h"

namespace nrmc::itest {
namespace {

constexpr unsigned kDomainHosts = 182;

std::unique_ptr<Process> StartNode(const std::string& host, const std::string& component) {
  std::string error;
  std::unique_ptr<Process> p =
      StartOnHost(host, {ComponentBinary(component), "--domain", std::to_string(kDomainHosts)}, &error);
  EXPECT_NE(p, nullptr) << component << ": " << error;
  return p;
}

std::string Pid(const std::unique_ptr<Process>& p) { return std::to_string(p->pid()); }

TEST(MonitorHostTest, HostLostAndBack) {
  std::string error;
  std::unique_ptr<Process> watch =
      StartOnHost("hM", {MonitorBinary(), "watch", "--domain", std::to_string(kDomainHosts)}, &error);
  ASSERT_NE(watch, nullptr) << error;
  ASSERT_TRUE(watch->WaitForLine("nrmc-monitor: watching domain 182 from host hM", 10).has_value()) << watch->output();

  std::unique_ptr<Process> learner = StartNode("hA", "manifold-learner");
  std::unique_ptr<Process> predictor = StartNode("hB", "predictor");
  std::unique_ptr<Process> servo = StartNode("hB", "servo-controller");
  ASSERT_TRUE(learner && predictor && servo);
  for (const auto& [name, host, p] : {std::tuple{"manifold-learner", "hA", learner.get()},
                                      std::tuple{"predictor", "hB", predictor.get()},
                                      std::tuple{"servo-controller", "hB", servo.get()}}) {
    const std::string joined = std::string("nrmc-monitor: participant joined: ") + name + " on " + host + " (pid " +
                               std::to_string(p->pid()) + ")";
    if (FindLine(watch->lines(), joined) < 0) {
      ASSERT_TRUE(watch->WaitForLine(joined, 15).has_value()) << joined << "\n" << watch->output();
    }
  }
  watch->ReadFor(0.5);
  EXPECT_GE(FindLine(watch->lines(), "nrmc-monitor: host joined: hA (manifold-learner pid " + Pid(learner) + ")"), 0)
      << watch->output();
  EXPECT_EQ(CountLines(watch->lines(), "nrmc-monitor: host joined: hB ("), 1) << watch->output();
  EXPECT_EQ(CountLines(watch->lines(), "hM"), 1) << "only the 'watching' line names the monitor's host\n"
                                                 << watch->output();

  // hB goes down hard: both of its processes.
  ASSERT_EQ(kill(predictor->pid(), SIGKILL), 0);
  ASSERT_EQ(kill(servo->pid(), SIGKILL), 0);
  const auto killed = Clock::now();
  const std::optional<std::string> lost = watch->WaitForLine("nrmc-monitor: host lost: hB (", 25);
  ASSERT_TRUE(lost.has_value()) << "no 'host lost: hB' within 25 s of SIGKILL\n" << watch->output();
  std::printf("[monitor] '%s' %.1f s after SIGKILL\n", lost->c_str(), SecondsSince(killed));
  // Exactly the two processes of hB, in the order their leases expired.
  const std::regex format("^nrmc-monitor: host lost: hB \\(([a-z-]+ pid [0-9]+)(, [a-z-]+ pid [0-9]+)*\\)$");
  EXPECT_TRUE(std::regex_match(*lost, format)) << *lost;
  EXPECT_NE(lost->find("predictor pid " + Pid(predictor)), std::string::npos) << *lost;
  EXPECT_NE(lost->find("servo-controller pid " + Pid(servo)), std::string::npos) << *lost;
  EXPECT_EQ(std::count(lost->begin(), lost->end(), ','), 1) << *lost;
  // Each participant's own line came first, as a lease expiry.
  const long host_line = FindLine(watch->lines(), "nrmc-monitor: host lost: hB (");
  for (const auto& [name, p] : {std::pair{"predictor", predictor.get()}, std::pair{"servo-controller", servo.get()}}) {
    const long l = FindLine(watch->lines(), std::string("nrmc-monitor: participant lost (lease expired): ") + name +
                                                " on hB (pid " + std::to_string(p->pid()) + ")");
    EXPECT_GE(l, 0) << name << "\n" << watch->output();
    EXPECT_LT(l, host_line) << name;
  }

  // hB comes back with a new predictor.
  std::unique_ptr<Process> predictor2 = StartNode("hB", "predictor");
  ASSERT_NE(predictor2, nullptr);
  const std::optional<std::string> back = watch->WaitForLine("nrmc-monitor: host back: hB (", 15);
  ASSERT_TRUE(back.has_value()) << watch->output();
  EXPECT_EQ(*back, "nrmc-monitor: host back: hB (predictor pid " + Pid(predictor2) + ")");

  // hA's only process stops on SIGINT: hA is lost too (left or lost both count).
  // Whether its own line says "left" depends on Cyclone getting its disposes
  // out before the process exits, which a node does not wait for.
  ASSERT_EQ(learner->Signal(SIGINT), 0);
  ASSERT_TRUE(learner->Wait(10));
  const std::optional<std::string> a_lost = watch->WaitForLine("nrmc-monitor: host lost: hA (", 25);
  ASSERT_TRUE(a_lost.has_value()) << watch->output();
  EXPECT_EQ(*a_lost, "nrmc-monitor: host lost: hA (manifold-learner pid " + Pid(learner) + ")");
  const std::string on_a = "manifold-learner on hA (pid " + Pid(learner) + ")";
  EXPECT_GE(std::max(FindLine(watch->lines(), "nrmc-monitor: participant left: " + on_a),
                     FindLine(watch->lines(), "nrmc-monitor: participant lost (lease expired): " + on_a)),
            0)
      << watch->output();

  // A participant that leaves cleanly and whose process lives on (this test's
  // own, on host hC): its endpoints are withdrawn first, so it "left".
  {
    setenv("NRMC_HOST", "hC", 1);
    auto helper = runtime::Participant::Create(kDomainHosts, "host-test-helper");
    unsetenv("NRMC_HOST");
    ASSERT_TRUE(helper.ok()) << helper.status().message();
    // A status writer: the monitor reads its sample only once it has discovered it.
    auto status = runtime::StatusReporter::Create(*helper, "host-test-helper");
    ASSERT_TRUE(status.ok()) << status.status().message();
    const std::string me = "host-test-helper on hC (pid " + std::to_string(getpid()) + ")";
    ASSERT_TRUE(watch->WaitForLine("nrmc-monitor: participant joined: " + me, 15).has_value()) << watch->output();
    ASSERT_TRUE(watch->WaitForLine("nrmc-monitor: status: " + me + ": STARTING", 15).has_value()) << watch->output();
  }  // the status writer, then the participant deleted; the process goes on
  const std::optional<std::string> left = watch->WaitForLine("nrmc-monitor: participant ", 15);
  ASSERT_TRUE(left.has_value()) << watch->output();
  EXPECT_EQ(*left, "nrmc-monitor: participant left: host-test-helper on hC (pid " + std::to_string(getpid()) + ")");
  EXPECT_GE(FindLine(watch->lines(), "nrmc-monitor: host joined: hC (host-test-helper pid "), 0);
  const std::optional<std::string> c_lost = watch->WaitForLine("nrmc-monitor: host lost: hC (", 5);
  ASSERT_TRUE(c_lost.has_value()) << watch->output();
  EXPECT_EQ(*c_lost, "nrmc-monitor: host lost: hC (host-test-helper pid " + std::to_string(getpid()) + ")");
  EXPECT_EQ(CountLines(watch->lines(), "host lost: hM"), 0);
  EXPECT_EQ(CountLines(watch->lines(), "host lost: hB"), 1);

  ASSERT_EQ(watch->Signal(SIGTERM), 0);
  ASSERT_TRUE(watch->Wait(10));
  EXPECT_EQ(watch->exit_code(), 0);
  std::printf("[monitor] nrmc-monitor watch (NRMC_HOST=hM):\n%s", watch->output().c_str());
}

}  // namespace
}  // namespace nrmc::itest
