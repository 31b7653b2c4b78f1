// runtime/scheduling: CPU lists, and pinning / SCHED_FIFO applied to a forked
// child (docs/design.md, "Real-time scheduling").
#include "runtime/scheduling.h"

#include <gtest/gtest.h>
#include <sched.h>
#include <sys/wait.h>
#include <unistd.h>

#include <sys/syscall.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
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

// The policy and the CPUs of thread `tid` of this process.
std::pair<int, std::vector<unsigned>> ThreadScheduling(int tid) {
  cpu_set_t set;
  CPU_ZERO(&set);
  std::vector<unsigned> cpus;
  if (sched_getaffinity(tid, sizeof(set), &set) == 0)
    for (unsigned c = 0; c < CPU_SETSIZE; ++c)
      if (CPU_ISSET(c, &set)) cpus.push_back(c);
  return {sched_getscheduler(tid), cpus};
}

double ThreadCpuSeconds(int tid) {
  // utime + stime of /proc/self/task/TID/stat, in clock ticks.
  FILE* f = std::fopen(("/proc/self/task/" + std::to_string(tid) + "/stat").c_str(), "r");
  if (f == nullptr) return -1;
  char buf[1024] = {};
  const size_t n = std::fread(buf, 1, sizeof(buf) - 1, f);
  std::fclose(f);
  const std::string s(buf, n);
  const size_t close = s.rfind(')');
  if (close == std::string::npos) return -1;
  std::vector<std::string> fields;
  size_t pos = close + 2;
  while (pos < s.size()) {
    const size_t sp = s.find(' ', pos);
    fields.push_back(s.substr(pos, sp == std::string::npos ? std::string::npos : sp - pos));
    if (sp == std::string::npos) break;
    pos = sp + 1;
  }
  if (fields.size() < 13) return -1;  // fields[11], [12]: utime, stime (the 14th and 15th of the line)
  return (std::stod(fields[11]) + std::stod(fields[12])) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

TEST(KeepAwakeTest, OneIdleSpinnerPinnedToEachCpuUntilItIsGone) {
  auto awake = KeepAwake::Start({0});
  ASSERT_TRUE(awake.ok()) << awake.status().message();
  ASSERT_EQ((*awake)->thread_ids().size(), 1u);
  const int tid = (*awake)->thread_ids()[0];
  ASSERT_GT(tid, 0);
  const auto [policy, cpus] = ThreadScheduling(tid);
  EXPECT_EQ(policy, SCHED_IDLE);
  EXPECT_EQ(cpus, std::vector<unsigned>{0});
  awake->reset();  // joins: the thread is gone
  EXPECT_NE(access(("/proc/self/task/" + std::to_string(tid)).c_str(), F_OK), 0);
}

TEST(KeepAwakeTest, WithoutCpusEveryCpuTheCallerMayUse) {
  cpu_set_t set;
  CPU_ZERO(&set);
  ASSERT_EQ(sched_getaffinity(0, sizeof(set), &set), 0);
  auto awake = KeepAwake::Start({});
  ASSERT_TRUE(awake.ok()) << awake.status().message();
  EXPECT_EQ(static_cast<int>((*awake)->cpus().size()), CPU_COUNT(&set));
}

// It takes only idle time: a busy normal thread on the same CPU keeps nearly all of it.
TEST(KeepAwakeTest, ABusyThreadOnTheSameCpuKeepsTheCpu) {
  auto awake = KeepAwake::Start({0});
  ASSERT_TRUE(awake.ok()) << awake.status().message();
  const int spinner = (*awake)->thread_ids()[0];
  std::atomic<int> busy_tid{0};
  std::atomic<bool> stop{false};
  std::thread busy([&] {
    cpu_set_t one;
    CPU_ZERO(&one);
    CPU_SET(0, &one);
    sched_setaffinity(0, sizeof(one), &one);
    busy_tid = static_cast<int>(syscall(SYS_gettid));
    while (!stop.load(std::memory_order_relaxed)) {
    }
  });
  while (busy_tid == 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const double spin0 = ThreadCpuSeconds(spinner), busy0 = ThreadCpuSeconds(busy_tid);
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  const double spin1 = ThreadCpuSeconds(spinner), busy1 = ThreadCpuSeconds(busy_tid);
  stop = true;
  busy.join();
  ASSERT_GE(spin0, 0);
  ASSERT_GE(busy0, 0);
  // SCHED_IDLE's weight is 3 against a normal thread's 1024: about 0.3 % of the CPU.
  EXPECT_GT(busy1 - busy0, 0.05) << "the busy thread never ran";
  EXPECT_LT(spin1 - spin0, 0.05 * (busy1 - busy0)) << "spinner " << spin1 - spin0 << " s, busy " << busy1 - busy0 << " s";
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
