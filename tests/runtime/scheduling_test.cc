// runtime/scheduling: CPU lists, and pinning / SCHED_FIFO applied to a forked
// child (docs/design.md, "Real-time scheduling").
#include "runtime/scheduling.h"

#include <gtest/gtest.h>
#include <sched.h>
#include <sys/wait.h>
#include <unistd.h>

#include <condition_variable>
#include <functional>
#include <mutex>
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
    EXPECT_NE(out.find("SCHED_FIFO 11"), std::string::npos) << out;  // the later thread inherited N + 1
  } else {
    EXPECT_NE(out.find("--rt-priority 10: sched_setscheduler(SCHED_FIFO)"), std::string::npos) << out;
    EXPECT_NE(out.find("CAP_SYS_NICE"), std::string::npos) << out;
  }
}

// The loop thread drops to N; the threads started before (Cyclone's, at N + 1) stay above it,
// so a busy loop cannot hold back its own receive thread (docs/design.md, "Real-time scheduling").
TEST(ApplySchedulingTest, TheLoopThreadRunsOneBelowTheThreadsStartedBefore) {
  if (geteuid() != 0) GTEST_SKIP() << "SCHED_FIFO needs root (CI runs as root)";
  const std::string out = InChild([] {
    if (Status s = ApplyScheduling({{}, 20}); !s.ok()) return s.message();
    std::mutex m;
    std::condition_variable cv;
    bool asked = false, answered = false;
    std::string thread_view;
    std::thread t([&] {  // a "receive thread": started before the loop, asked after
      std::unique_lock<std::mutex> lock(m);
      cv.wait(lock, [&] { return asked; });
      thread_view = DescribeScheduling();
      answered = true;
      cv.notify_all();
    });
    if (Status s = EnterLoopScheduling(); !s.ok()) {
      { std::lock_guard<std::mutex> lock(m); asked = true; }
      cv.notify_all();
      t.join();
      return s.message();
    }
    const std::string loop_view = DescribeScheduling();
    {
      std::unique_lock<std::mutex> lock(m);
      asked = true;
      cv.notify_all();
      cv.wait(lock, [&] { return answered; });
    }
    t.join();
    std::string later_view;  // a thread the loop starts itself inherits the loop's priority
    std::thread([&] { later_view = DescribeScheduling(); }).join();
    return loop_view + "|" + thread_view + "|" + later_view;
  });
  EXPECT_NE(out.find("SCHED_FIFO 20|"), std::string::npos) << out;
  EXPECT_NE(out.find("|cpus"), std::string::npos) << out;
  const size_t first = out.find('|'), second = out.find('|', first + 1);
  ASSERT_NE(second, std::string::npos) << out;
  EXPECT_NE(out.substr(first, second - first).find("SCHED_FIFO 21"), std::string::npos) << out;
  EXPECT_NE(out.substr(second).find("SCHED_FIFO 20"), std::string::npos) << out;
}

TEST(ApplySchedulingTest, WithoutAPriorityTheLoopIsLeftAlone) {
  const std::string out = InChild([] {
    const std::string before = DescribeScheduling();
    const Status s = EnterLoopScheduling();
    return (s.ok() ? std::string("ok ") : s.message()) + (before == DescribeScheduling() ? "same" : "changed");
  });
  EXPECT_EQ(out, "ok same");
}

TEST(ApplySchedulingTest, RefusesACpuTheMachineDoesNotHave) {
  const std::string out = InChild([] {
    const Status s = ApplyScheduling({{1000}, 0});
    return s.ok() ? std::string("applied") : s.message();
  });
  EXPECT_NE(out.find("--cpus 1000: this machine has CPUs 0.."), std::string::npos) << out;
}

TEST(ApplySchedulingTest, RefusesAnOutOfRangePriority) {
  for (int p : {99, 100}) {  // 99 leaves nothing above the loop for the DDS threads
    const Status s = ApplyScheduling({{}, p});
    ASSERT_FALSE(s.ok()) << p;
    EXPECT_NE(s.message().find("the loop's SCHED_FIFO priority is 1..98"), std::string::npos) << s.message();
  }
}

}  // namespace
}  // namespace nrmc::runtime
