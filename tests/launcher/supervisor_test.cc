// Supervisor with /bin/sh children: output prefixing, exit reports, restart
// policies, run completion, timeouts, SIGTERM→SIGKILL escalation, interrupts,
// and that no child process outlives Run().
#include "launcher/supervisor.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>
#include <vector>

namespace nrmc::launcher {
namespace {

using Clock = std::chrono::steady_clock;

// Collects what the supervisor writes (its output sink) in memory.
class Capture {
 public:
  Capture() : file_(open_memstream(&buffer_, &size_)) {}
  ~Capture() {
    std::fclose(file_);
    std::free(buffer_);
  }
  FILE* file() const { return file_; }
  std::string text() {
    std::fflush(file_);
    return std::string(buffer_, size_);
  }

 private:
  char* buffer_ = nullptr;
  size_t size_ = 0;
  FILE* file_;
};

ChildSpec Sh(const std::string& name, const std::string& script, bool ends_run = false) {
  ChildSpec spec;
  spec.name = name;
  spec.argv = {"/bin/sh", "-c", script};
  spec.ends_run = ends_run;
  return spec;
}

ChildSpec OnFailure(ChildSpec spec, int max_restarts, double backoff_s = 0.05) {
  spec.restart.when = RestartPolicy::When::kOnFailure;
  spec.restart.max_restarts = max_restarts;
  spec.restart.backoff_s = backoff_s;
  return spec;
}

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

int Count(const std::string& text, const std::string& needle) {
  int n = 0;
  for (size_t at = text.find(needle); at != std::string::npos; at = text.find(needle, at + 1)) ++n;
  return n;
}

void ExpectNoChildRemains(const Supervisor& supervisor) {
  EXPECT_FALSE(supervisor.spawned_pids().empty());
  for (pid_t pid : supervisor.spawned_pids()) {
    errno = 0;
    EXPECT_EQ(kill(pid, 0), -1) << "pid " << pid << " still exists";
    EXPECT_EQ(errno, ESRCH) << "pid " << pid;
  }
}

SupervisorOptions Options(const Capture& capture) {
  SupervisorOptions options;
  options.out = capture.file();
  options.stop_grace_s = 2.0;
  options.timeout_s = 20;  // a safety net; no test should get near it
  return options;
}

TEST(SupervisorTest, PrefixesStdoutAndStderrLinesAndTeesThemToLogs) {
  Capture capture;
  const std::string log_dir = testing::TempDir() + "/supervisor_logs";
  std::filesystem::remove_all(log_dir);
  SupervisorOptions options = Options(capture);
  options.log_dir = log_dir;
  std::vector<std::string> seen;
  options.on_line = [&](const std::string& name, const std::string& line) { seen.push_back(name + ":" + line); };
  Supervisor supervisor(options);
  ASSERT_TRUE(supervisor.Add(Sh("talker", "echo hello; echo oops >&2; printf 'no newline'", true)).ok());
  const Status st = supervisor.Run();
  ASSERT_TRUE(st.ok()) << st.ToString();
  const std::string out = capture.text();
  EXPECT_NE(out.find("[talker] hello\n"), std::string::npos) << out;
  EXPECT_NE(out.find("[talker] oops\n"), std::string::npos) << out;
  EXPECT_NE(out.find("[talker] no newline\n"), std::string::npos) << out;
  EXPECT_NE(out.find("launcher: talker exited with status 0\n"), std::string::npos) << out;
  // The child's lines come before its exit report.
  EXPECT_LT(out.find("[talker] no newline"), out.find("launcher: talker exited"));
  EXPECT_EQ(seen.size(), 3u);
  EXPECT_NE(std::find(seen.begin(), seen.end(), "talker:hello"), seen.end());
  std::ifstream log(log_dir + "/talker.log");
  std::stringstream log_text;
  log_text << log.rdbuf();
  EXPECT_NE(log_text.str().find("hello\n"), std::string::npos);
  EXPECT_NE(log_text.str().find("oops\n"), std::string::npos);
  EXPECT_NE(log_text.str().find("no newline\n"), std::string::npos);
  ExpectNoChildRemains(supervisor);
}

TEST(SupervisorTest, PassesEnvironmentAdditions) {
  Capture capture;
  Supervisor supervisor(Options(capture));
  ChildSpec spec = Sh("env", "echo \"value=$NRMC_TEST_VAR\"; echo \"home=${HOME:+set}\"", true);
  spec.env = {{"NRMC_TEST_VAR", "42"}};
  ASSERT_TRUE(supervisor.Add(spec).ok());
  ASSERT_TRUE(supervisor.Run().ok());
  const std::string out = capture.text();
  EXPECT_NE(out.find("[env] value=42\n"), std::string::npos) << out;
  if (std::getenv("HOME") != nullptr) {
    EXPECT_NE(out.find("[env] home=set\n"), std::string::npos) << out;  // the rest is inherited
  }
}

TEST(SupervisorTest, ReportsExitStatusAndFailsTheRun) {
  Capture capture;
  Supervisor supervisor(Options(capture));
  ASSERT_TRUE(supervisor.Add(Sh("crasher", "echo bye; exit 3", true)).ok());
  const Status st = supervisor.Run();
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "crasher exited with status 3");
  EXPECT_NE(capture.text().find("launcher: crasher exited with status 3\n"), std::string::npos) << capture.text();
  EXPECT_EQ(supervisor.interrupted_by(), 0);
  ExpectNoChildRemains(supervisor);
}

TEST(SupervisorTest, ReportsDeathBySignal) {
  Capture capture;
  Supervisor supervisor(Options(capture));
  ASSERT_TRUE(supervisor.Add(Sh("victim", "kill -9 $$", true)).ok());
  const Status st = supervisor.Run();
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "victim killed by signal 9 (Killed)");
  EXPECT_NE(capture.text().find("launcher: victim killed by signal 9 (Killed)\n"), std::string::npos)
      << capture.text();
  ExpectNoChildRemains(supervisor);
}

TEST(SupervisorTest, OnFailureRestartsUpToMaxThenFails) {
  Capture capture;
  Supervisor supervisor(Options(capture));
  ASSERT_TRUE(supervisor.Add(Sh("sim", "exec sleep 100", true)).ok());
  ASSERT_TRUE(supervisor.Add(OnFailure(Sh("predictor", "echo attempt; exit 2"), 3)).ok());
  const auto start = Clock::now();
  const Status st = supervisor.Run();
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "predictor exited with status 2 after 3 restarts");
  const std::string out = capture.text();
  EXPECT_EQ(Count(out, "[predictor] attempt\n"), 4) << out;
  EXPECT_NE(out.find("launcher: restarting predictor (1/3)\n"), std::string::npos) << out;
  EXPECT_NE(out.find("launcher: restarting predictor (3/3)\n"), std::string::npos) << out;
  EXPECT_EQ(out.find("(4/3)"), std::string::npos) << out;
  EXPECT_EQ(supervisor.spawned_pids().size(), 5u);  // sim once, predictor 1 + 3 restarts
  EXPECT_GE(SecondsSince(start), 3 * 0.05);         // the backoffs were waited for
  EXPECT_LT(SecondsSince(start), 3.0);
  ExpectNoChildRemains(supervisor);
}

TEST(SupervisorTest, RestartedChildThatSucceedsCompletesTheRun) {
  Capture capture;
  const std::string marker = testing::TempDir() + "/supervisor_restart_marker";
  std::filesystem::remove(marker);
  Supervisor supervisor(Options(capture));
  ASSERT_TRUE(
      supervisor.Add(OnFailure(Sh("flaky", "if [ -e " + marker + " ]; then exit 0; fi; touch " + marker + "; exit 1",
                                  true),
                               1))
          .ok());
  const Status st = supervisor.Run();
  EXPECT_TRUE(st.ok()) << st.ToString() << "\n" << capture.text();
  EXPECT_EQ(supervisor.spawned_pids().size(), 2u);
  EXPECT_NE(capture.text().find("launcher: restarting flaky (1/1)"), std::string::npos);
  ExpectNoChildRemains(supervisor);
}

TEST(SupervisorTest, EndsRunChildExitingZeroStopsTheOthersQuickly) {
  Capture capture;
  Supervisor supervisor(Options(capture));
  ASSERT_TRUE(supervisor.Add(Sh("sleeper", "exec sleep 100")).ok());
  ASSERT_TRUE(supervisor.Add(Sh("sim", "sleep 0.2; echo done", true)).ok());
  const auto start = Clock::now();
  const Status st = supervisor.Run();
  EXPECT_TRUE(st.ok()) << st.ToString();
  EXPECT_LT(SecondsSince(start), 2.0);
  const std::string out = capture.text();
  EXPECT_NE(out.find("launcher: sim finished: run complete\n"), std::string::npos) << out;
  EXPECT_NE(out.find("launcher: sleeper killed by signal 15 (Terminated)\n"), std::string::npos) << out;
  ExpectNoChildRemains(supervisor);
}

TEST(SupervisorTest, ChildExitingZeroEarlyIsReportedAndNotRestarted) {
  Capture capture;
  Supervisor supervisor(Options(capture));
  ASSERT_TRUE(supervisor.Add(OnFailure(Sh("oneshot", "exit 0"), 3)).ok());
  ASSERT_TRUE(supervisor.Add(Sh("sim", "sleep 0.3", true)).ok());
  const Status st = supervisor.Run();
  EXPECT_TRUE(st.ok()) << st.ToString();
  EXPECT_EQ(supervisor.spawned_pids().size(), 2u);
  EXPECT_NE(capture.text().find("launcher: oneshot exited with status 0\n"), std::string::npos);
  EXPECT_EQ(capture.text().find("restarting"), std::string::npos);
  ExpectNoChildRemains(supervisor);
}

TEST(SupervisorTest, PermanentFailureStopsEveryOtherChild) {
  Capture capture;
  Supervisor supervisor(Options(capture));
  ASSERT_TRUE(supervisor.Add(Sh("a", "exec sleep 100")).ok());
  ASSERT_TRUE(supervisor.Add(Sh("b", "sleep 0.1; exit 5")).ok());
  ASSERT_TRUE(supervisor.Add(Sh("sim", "exec sleep 100", true)).ok());
  const auto start = Clock::now();
  const Status st = supervisor.Run();
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "b exited with status 5");
  EXPECT_LT(SecondsSince(start), 2.0);
  ExpectNoChildRemains(supervisor);
}

// A final exit status (the launcher's 1 and 2: the run cannot work) is not
// restarted whatever the policy, and the run's failure names the child's cause.
TEST(SupervisorTest, FinalExitStatusIsNotRestartedAndNamesTheCause) {
  Capture capture;
  Supervisor supervisor(Options(capture));
  ASSERT_TRUE(supervisor.Add(Sh("sim", "exec sleep 100", true)).ok());
  ChildSpec tracker = OnFailure(Sh("tracker", "echo 'tracking' >&2; sleep 0.1\n"
                                              "echo 'tracker: failed: frame 12: feature 1 lost for 11 frames' >&2\n"
                                              "echo 'bye'; exit 1"),
                                3);
  tracker.restart.final_exit_statuses = {1, 2};
  ASSERT_TRUE(supervisor.Add(tracker).ok());
  const auto start = Clock::now();
  const Status st = supervisor.Run();
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "tracker failed: frame 12: feature 1 lost for 11 frames; exited with status 1");
  const std::string out = capture.text();
  EXPECT_NE(out.find("launcher: not restarting tracker: exit status 1 says the run cannot work\n"), std::string::npos)
      << out;
  EXPECT_EQ(out.find("restarting tracker ("), std::string::npos) << out;
  EXPECT_EQ(supervisor.spawned_pids().size(), 2u);
  EXPECT_LT(SecondsSince(start), 2.0);
  ExpectNoChildRemains(supervisor);
}

// Other statuses are still crashes: restarted, and the cause is the last run's.
TEST(SupervisorTest, OtherExitStatusesAreStillRestarted) {
  Capture capture;
  Supervisor supervisor(Options(capture));
  ASSERT_TRUE(supervisor.Add(Sh("sim", "exec sleep 100", true)).ok());
  ChildSpec predictor = OnFailure(Sh("predictor", "echo \"predictor: attempt $$\" >&2; exit 3"), 1);
  predictor.restart.final_exit_statuses = {1, 2};
  ASSERT_TRUE(supervisor.Add(predictor).ok());
  const Status st = supervisor.Run();
  ASSERT_FALSE(st.ok());
  ASSERT_EQ(supervisor.spawned_pids().size(), 3u);
  EXPECT_EQ(st.message(), "predictor failed: attempt " + std::to_string(supervisor.spawned_pids()[2]) +
                              "; exited with status 3 after 1 restart");
  EXPECT_NE(capture.text().find("launcher: restarting predictor (1/1)\n"), std::string::npos) << capture.text();
  ExpectNoChildRemains(supervisor);
}

// Through ssh -tt a remote child's stderr arrives on stdout: its last word still names the cause.
TEST(SupervisorTest, LastWordOnStdoutNamesTheCause) {
  Capture capture;
  Supervisor supervisor(Options(capture));
  ASSERT_TRUE(supervisor.Add(Sh("sim", "exec sleep 100", true)).ok());
  ChildSpec tracker = Sh("feature-tracker", "echo 'feature-tracker: failed: feature 1 lost'; echo 'Connection closed'; exit 1");
  tracker.label = "h2/feature-tracker";
  tracker.restart.final_exit_statuses = {1};
  ASSERT_TRUE(supervisor.Add(tracker).ok());
  const Status st = supervisor.Run();
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "h2/feature-tracker failed: feature 1 lost; exited with status 1");
  ExpectNoChildRemains(supervisor);
}

// A signal's last stderr line may be any line: it is quoted, not called the cause.
TEST(SupervisorTest, DeathBySignalQuotesTheLastStderrLine) {
  Capture capture;
  Supervisor supervisor(Options(capture));
  ASSERT_TRUE(supervisor.Add(Sh("victim", "echo 'victim: warning: slow frame' >&2; echo out; kill -9 $$", true)).ok());
  const Status st = supervisor.Run();
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "victim killed by signal 9 (Killed); its last stderr line: victim: warning: slow frame");
  ExpectNoChildRemains(supervisor);
}

TEST(SupervisorTest, OverallTimeoutFailsTheRun) {
  Capture capture;
  SupervisorOptions options = Options(capture);
  options.timeout_s = 0.3;
  Supervisor supervisor(options);
  ASSERT_TRUE(supervisor.Add(Sh("sim", "exec sleep 100", true)).ok());
  const auto start = Clock::now();
  const Status st = supervisor.Run();
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "timed out after 0.3 s (still running: sim)");
  EXPECT_GE(SecondsSince(start), 0.3);
  EXPECT_LT(SecondsSince(start), 2.0);
  ExpectNoChildRemains(supervisor);
}

TEST(SupervisorTest, ChildIgnoringSigtermIsKilledAfterTheGracePeriod) {
  Capture capture;
  SupervisorOptions options = Options(capture);
  options.stop_grace_s = 0.3;
  Supervisor supervisor(options);
  // The loop's sleeps are short so nothing outlives the killed shell for long.
  ASSERT_TRUE(supervisor.Add(Sh("stubborn", "trap '' TERM; echo ready; while :; do sleep 0.05; done")).ok());
  ASSERT_TRUE(supervisor.Add(Sh("sim", "sleep 0.2", true)).ok());
  const auto start = Clock::now();
  const Status st = supervisor.Run();
  EXPECT_TRUE(st.ok()) << st.ToString();
  EXPECT_GE(SecondsSince(start), 0.2 + 0.3);
  EXPECT_LT(SecondsSince(start), 2.0);
  const std::string out = capture.text();
  EXPECT_NE(out.find("launcher: grace period of 0.3 s over, killing stubborn\n"), std::string::npos) << out;
  EXPECT_NE(out.find("launcher: stubborn killed by signal 9 (Killed)\n"), std::string::npos) << out;
  ExpectNoChildRemains(supervisor);
}

// A stopped child (SIGSTOP) does not act on SIGTERM until continued: stopping
// the run continues it, so it ends on the SIGTERM, not on the grace period's SIGKILL.
TEST(SupervisorTest, StoppingContinuesAStoppedChild) {
  Capture capture;
  SupervisorOptions options = Options(capture);
  options.stop_grace_s = 5.0;
  Supervisor supervisor(options);
  ASSERT_TRUE(supervisor.Add(Sh("frozen", "kill -STOP $$; exec sleep 100")).ok());
  ASSERT_TRUE(supervisor.Add(Sh("sim", "sleep 0.5", true)).ok());
  const Status st = supervisor.Run();
  EXPECT_TRUE(st.ok()) << st.ToString();
  const std::string out = capture.text();
  EXPECT_NE(out.find("launcher: frozen killed by signal 15 (Terminated)\n"), std::string::npos) << out;
  EXPECT_EQ(out.find("grace period"), std::string::npos) << out;
  ExpectNoChildRemains(supervisor);
}

// The launcher SIGKILLed (nothing of it runs any more) with one child stopped
// and one running: both die (PR_SET_PDEATHSIG is SIGKILL, which a stopped
// process acts on at once). This process is their subreaper, so it sees them.
// The launcher leads a process group of its own and this process stays in the
// same session: the children's group is not orphaned when the launcher dies,
// so the kernel does not rescue the stopped one with SIGHUP + SIGCONT (it does
// when an interactive shell ran the launcher; not when a script did).
TEST(SupervisorTest, KilledSupervisorLeavesNoChildEvenAStoppedOne) {
  ASSERT_EQ(prctl(PR_SET_CHILD_SUBREAPER, 1), 0);
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const pid_t launcher = fork();
  ASSERT_GE(launcher, 0);
  if (launcher == 0) {
    setpgid(0, 0);
    close(fds[0]);
    SupervisorOptions options;
    options.out = fdopen(fds[1], "w");
    options.timeout_s = 60;
    Supervisor supervisor(options);
    (void)supervisor.Add(Sh("frozen", "exec sleep 100"));
    (void)supervisor.Add(Sh("sim", "exec sleep 100", true));
    (void)supervisor.Run();
    _exit(0);
  }
  close(fds[1]);
  FILE* in = fdopen(fds[0], "r");
  std::vector<pid_t> children;
  char line[512];
  while (children.size() < 2 && std::fgets(line, sizeof line, in) != nullptr) {
    int pid = 0;
    if (std::sscanf(line, "launcher: started %*s (pid %d)", &pid) == 1) children.push_back(pid);
  }
  std::fclose(in);
  ASSERT_EQ(children.size(), 2u);
  ASSERT_EQ(kill(children[0], SIGSTOP), 0);
  auto state = [](pid_t pid) {
    std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
    std::string stat((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const size_t paren = stat.rfind(')');
    return paren != std::string::npos && paren + 2 < stat.size() ? stat[paren + 2] : '?';
  };
  for (int i = 0; i < 500 && state(children[0]) != 'T'; ++i) usleep(10 * 1000);
  ASSERT_EQ(state(children[0]), 'T');
  int status = 0;
  ASSERT_EQ(kill(launcher, SIGKILL), 0);
  ASSERT_EQ(waitpid(launcher, &status, 0), launcher);
  // Orphans now, reparented to this process; each must die, not wait in state T.
  for (pid_t pid : children) {
    const auto start = Clock::now();
    pid_t r = 0;
    while ((r = waitpid(pid, &status, WNOHANG)) == 0 && SecondsSince(start) < 10) usleep(10 * 1000);
    EXPECT_EQ(r, pid) << "pid " << pid << " outlived the killed launcher";
    if (r == pid) {
      EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << DescribeWaitStatus(status);
    } else {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
    }
  }
  prctl(PR_SET_CHILD_SUBREAPER, 0);
}

TEST(SupervisorTest, StartsChildrenInOrderAfterTheirDelays) {
  Capture capture;
  Supervisor supervisor(Options(capture));
  ChildSpec first = Sh("first", "exec sleep 100");
  ChildSpec second = Sh("second", "exec sleep 100");
  second.start_delay_s = 0.2;
  ChildSpec third = Sh("third", "exit 0", true);
  third.start_delay_s = 0.2;  // after the second's start: 0.4 s in all
  ASSERT_TRUE(supervisor.Add(first).ok());
  ASSERT_TRUE(supervisor.Add(second).ok());
  ASSERT_TRUE(supervisor.Add(third).ok());
  const auto start = Clock::now();
  ASSERT_TRUE(supervisor.Run().ok());
  EXPECT_GE(SecondsSince(start), 0.4);
  EXPECT_LT(SecondsSince(start), 2.0);
  const std::string out = capture.text();
  EXPECT_LT(out.find("launcher: started first"), out.find("launcher: started second"));
  EXPECT_LT(out.find("launcher: started second"), out.find("launcher: started third"));
  ExpectNoChildRemains(supervisor);
}

TEST(SupervisorTest, MissingExecutableIsAStatusNamingIt) {
  Capture capture;
  Supervisor supervisor(Options(capture));
  ASSERT_TRUE(supervisor.Add(Sh("sim", "exec sleep 100", true)).ok());
  ChildSpec missing;
  missing.name = "ghost";
  missing.argv = {"/nonexistent/ghost", "--flag"};
  ASSERT_TRUE(supervisor.Add(missing).ok());
  const Status st = supervisor.Run();
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "cannot start ghost: execve /nonexistent/ghost: No such file or directory");
  ExpectNoChildRemains(supervisor);
}

TEST(SupervisorTest, AddRejectsBadSpecs) {
  Supervisor supervisor;
  EXPECT_FALSE(supervisor.Add(ChildSpec{}).ok());
  ChildSpec no_argv;
  no_argv.name = "x";
  EXPECT_EQ(supervisor.Add(no_argv).message(), "child x: empty argv");
  ASSERT_TRUE(supervisor.Add(Sh("x", "true")).ok());
  EXPECT_EQ(supervisor.Add(Sh("x", "true")).message(), "duplicate child name x");
  ChildSpec bad_env = Sh("y", "true");
  bad_env.env = {{"A=B", "c"}};
  EXPECT_FALSE(supervisor.Add(bad_env).ok());
}

TEST(SupervisorTest, RunTwiceIsAnError) {
  Capture capture;
  Supervisor supervisor(Options(capture));
  ASSERT_TRUE(supervisor.Add(Sh("sim", "exit 0", true)).ok());
  ASSERT_TRUE(supervisor.Run().ok());
  EXPECT_EQ(supervisor.Run().code(), Code::kFailedPrecondition);
}

// The launcher interrupted (Ctrl-C or kill): the run stops, the signal is named.
void ExpectInterruptedBy(int signo, const std::string& name) {
  Capture capture;
  Supervisor supervisor(Options(capture));
  ASSERT_TRUE(supervisor.Add(Sh("worker", "exec sleep 100")).ok());
  ASSERT_TRUE(supervisor.Add(Sh("sim", "exec sleep 100", true)).ok());
  std::thread interrupter([signo] {
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    if (signo == SIGINT) {
      raise(SIGINT);  // to this thread: the handler runs here
    } else {
      kill(getpid(), signo);  // to the process: any thread
    }
  });
  const auto start = Clock::now();
  const Status st = supervisor.Run();
  interrupter.join();
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "interrupted by " + name);
  EXPECT_EQ(supervisor.interrupted_by(), signo);
  EXPECT_LT(SecondsSince(start), 3.0);
  EXPECT_NE(capture.text().find("launcher: stopping: interrupted by " + name + "\n"), std::string::npos)
      << capture.text();
  ExpectNoChildRemains(supervisor);
  // The previous disposition is back.
  struct sigaction now {};
  sigaction(signo, nullptr, &now);
  EXPECT_EQ(now.sa_handler, SIG_DFL);
}

TEST(SupervisorTest, InterruptedBySigint) { ExpectInterruptedBy(SIGINT, "SIGINT"); }

TEST(SupervisorTest, InterruptedBySigterm) { ExpectInterruptedBy(SIGTERM, "SIGTERM"); }

TEST(SupervisorTest, EmptyRunCompletesAtOnce) {
  Capture capture;
  Supervisor supervisor(Options(capture));
  EXPECT_TRUE(supervisor.Run().ok());
}

TEST(SupervisorTest, DescribesWaitStatuses) {
  EXPECT_EQ(DescribeWaitStatus(3 << 8), "exited with status 3");
  EXPECT_EQ(DescribeWaitStatus(SIGKILL), "killed by signal 9 (Killed)");
}

}  // namespace
}  // namespace nrmc::launcher
