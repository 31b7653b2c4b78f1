// runtime/scheduling: CPU lists, and pinning / SCHED_FIFO applied to a forked
// child (docs/design.md, "Real-time scheduling").
#include "runtime/scheduling.h"

#include <gtest/gtest.h>
#include <sched.h>
#include <sys/wait.h>
#include <unistd.h>

#include <functional>
#include <thread>

namespace nrmc::runtime {
namespace {

TEST(CpuListTest, ParsesNumbersAndRanges) {
  std::vector<unsigned> cpus;
  ASSERT_TRUE(ParseCpuList("0", &cpus).ok());
  EXPECT_EQ(cpus, (std::vector<unsigned>{0}));
  ASSERT_TRUE(ParseCpuList("3,0-2,1", &cpus).ok());
  EXPECT_EQ(cpus, (std::vector<unsigned>{3, 0, 1, 2}));
  EXPECT_EQ(FormatCpuList(cpus), "3,0,1,2");
}

TEST(CpuListTest, RefusesMalformedListsNamingTheText) {
  std::vector<unsigned> cpus;
  for (const char* bad : {"", "a", "1,,2", "3-1", "-1", "1-", "99999", "1 2"}) {
    const Status s = ParseCpuList(bad, &cpus);
    EXPECT_FALSE(s.ok()) << bad;
    EXPECT_NE(s.message().find(std::string("'") + bad + "'"), std::string::npos) << s.message();
  }
}

// Runs f in a forked child and returns what it wrote (the parent stays as it was).
std::string InChild(const std::function<std::string()>& f) {
  int fds[2];
  if (pipe(fds) != 0) return "pipe failed";
  const pid_t pid = fork();
  if (pid == 0) {
    close(fds[0]);
    const std::string out = f();
    (void)!write(fds[1], out.data(), out.size());
    _exit(0);
  }
  close(fds[1]);
  std::string out;
  char buf[512];
  for (ssize_t n; (n = read(fds[0], buf, sizeof buf)) > 0;) out.append(buf, static_cast<size_t>(n));
  close(fds[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  return out;
}

TEST(ApplySchedulingTest, PinsTheProcessAndTheThreadsItStartsLater) {
  const std::string out = InChild([] {
    const Status s = ApplyScheduling({{0}, 0});
    if (!s.ok()) return s.message();
    std::string thread_view;
    std::thread([&] { thread_view = DescribeScheduling(); }).join();
    return DescribeScheduling() + "|" + thread_view;
  });
  EXPECT_EQ(out, "cpus 0 SCHED_OTHER 0|cpus 0 SCHED_OTHER 0");
}

TEST(ApplySchedulingTest, RealTimePriorityAsRootOrAClearRefusal) {
  const std::string out = InChild([] {
    const Status s = ApplyScheduling({{}, 10});
    if (!s.ok()) return s.message();
    std::string thread_view;
    std::thread([&] { thread_view = DescribeScheduling(); }).join();
    return thread_view;
  });
  if (geteuid() == 0) {
    EXPECT_NE(out.find("SCHED_FIFO 10"), std::string::npos) << out;  // the later thread inherited it
  } else {
    EXPECT_NE(out.find("--rt-priority 10: sched_setscheduler(SCHED_FIFO)"), std::string::npos) << out;
    EXPECT_NE(out.find("CAP_SYS_NICE"), std::string::npos) << out;
  }
}

TEST(ApplySchedulingTest, RefusesACpuTheMachineDoesNotHave) {
  const std::string out = InChild([] {
    const Status s = ApplyScheduling({{1000}, 0});
    return s.ok() ? std::string("applied") : s.message();
  });
  EXPECT_NE(out.find("--cpus 1000: this machine has CPUs 0.."), std::string::npos) << out;
}

TEST(ApplySchedulingTest, RefusesAnOutOfRangePriority) {
  const Status s = ApplyScheduling({{}, 100});
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("SCHED_FIFO priorities are 1..99"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace nrmc::runtime
