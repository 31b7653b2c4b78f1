// Faults while the lockstep graph cancels (docs/design.md, "Supervision";
// tests/integration/data/faults.pbtxt): each component SIGSTOPped for
// 2 s and resumed, then SIGKILLed; and the launcher SIGKILLed, also while a
// child is stopped. The run recovers (the restart policy; a stopped component
// only delays lockstep) or fails naming the component, within a bound; no
// process of the run is left (checked by pid: other tests run beside); the
// model store holds the same versions before and after.
//
// DDS domains (one per test; every integration test has its own, 100..229):
//   223 camera-sim  224 feature-tracker  225 manifold-learner  226 predictor
//   227 servo-controller  228 LauncherKilled  229 LauncherKilledWhileAChildIsStopped
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>

#include <cstdio>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "in_process.h"
#include "process_util.h"

namespace nrmc::itest {
namespace {

constexpr int kFrames = 4600;  // 6 s learning + 40 s cancelling at 100 Hz

// The model store's files (model-<version>.nrmcm).
std::set<std::string> StoredVersions(const std::string& dir) {
  std::set<std::string> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("model-", 0) == 0 && e.path().extension() == ".nrmcm") out.insert(name);
  }
  return out;
}

// The state letter of /proc/<pid>/stat (R, S, T, Z, ...), or 0 when gone.
char ProcState(pid_t pid) {
  const std::string stat = ReadFile("/proc/" + std::to_string(pid) + "/stat");
  const size_t paren = stat.rfind(')');
  return paren != std::string::npos && paren + 2 < stat.size() ? stat[paren + 2] : 0;
}

// Waits (reading the launcher's output) until `pid` is in `state`; at most 5 s.
bool ReachesState(Process* launch, pid_t pid, char state) {
  for (int i = 0; i < 100 && ProcState(pid) != state; ++i) launch->ReadFor(0.05);
  return ProcState(pid) == state;
}

// Every pid dead (gone or a zombie), waiting at most timeout_s.
bool AllDead(const std::vector<Started>& started, double timeout_s) {
  const auto start = Clock::now();
  auto dead = [&] {
    for (const Started& s : started)
      if (!Dead(s.pid)) return false;
    return true;
  };
  while (!dead() && SecondsSince(start) < timeout_s) usleep(20 * 1000);
  return dead();
}

// A launched faults run, cancelling: the five started, the model stored.
struct Cancelling {
  std::unique_ptr<Process> launch;
  std::map<std::string, pid_t> pid;
  std::set<std::string> versions;  // the store's files once cancelling began
  std::string store;
};

void StartCancelling(unsigned domain, const TempDir& tmp, Cancelling* run) {
  std::string error;
  run->launch = Process::Start({LaunchBinary(), DataFile("faults.pbtxt"), "--domain", std::to_string(domain),
                                "--out", tmp / "out", "--timeout", "150"},
                               &error);
  ASSERT_NE(run->launch, nullptr) << error;
  // Cancelling has begun when the servo captures s_d; the model is stored before it is published.
  ASSERT_TRUE(run->launch->WaitForLine("servo-controller: s_d captured", 90).has_value())
      << Tail(run->launch->lines());
  for (const Started& s : StartedPids(run->launch->lines())) run->pid[s.name] = s.pid;
  ASSERT_EQ(run->pid.size(), 5u) << Tail(run->launch->lines());
  run->store = tmp / "out/models";
  run->versions = StoredVersions(run->store);
  ASSERT_EQ(run->versions, std::set<std::string>{"model-0000000001.nrmcm"}) << run->store;
}

struct FaultCase {
  std::string component;
  unsigned domain;
};
std::ostream& operator<<(std::ostream& os, const FaultCase& c) { return os << c.component; }

class ComponentFaultTest : public testing::TestWithParam<FaultCase> {};

// SIGSTOP for 2 s then SIGCONT: lockstep waits (camera-sim re-sends the
// frame), nothing is restarted. Then SIGKILL: camera-sim (no restart policy:
// the world and the judge cannot resume) fails the run naming it; any other
// is restarted and the run completes, the learner from the store with the
// same version (so the run's numbers equal the in-process driver's).
TEST_P(ComponentFaultTest, StoppedForTwoSecondsThenKilled) {
  const FaultCase& c = GetParam();
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  Cancelling run;
  ASSERT_NO_FATAL_FAILURE(StartCancelling(c.domain, tmp, &run));
  Process* launch = run.launch.get();
  const pid_t pid = run.pid.at(c.component);

  launch->ReadFor(0.5);
  ASSERT_EQ(kill(pid, SIGSTOP), 0) << c.component;
  ASSERT_TRUE(ReachesState(launch, pid, 'T')) << c.component << " (pid " << pid << ") did not stop";
  launch->ReadFor(2.0);
  EXPECT_EQ(ProcState(pid), 'T');
  ASSERT_EQ(kill(pid, SIGCONT), 0);
  launch->ReadFor(1.0);
  ASSERT_TRUE(launch->Running()) << "the run ended while " << c.component << " was stopped\n" << Tail(launch->lines());
  EXPECT_EQ(CountLines(launch->lines(), "launcher: restarting"), 0) << Tail(launch->lines());
  EXPECT_FALSE(Dead(pid)) << c.component << " died of a 2 s stop";

  ASSERT_EQ(kill(pid, SIGKILL), 0);
  const auto killed = Clock::now();
  ASSERT_TRUE(launch->Wait(120)) << "nrmc-launch still running 120 s after the kill\n" << Tail(launch->lines());
  std::printf("[integration] %s stopped 2 s, then killed: nrmc-launch exit %d %.1f s after the kill\n",
              c.component.c_str(), launch->exit_code(), SecondsSince(killed));
  const std::vector<std::string>& lines = launch->lines();
  const std::vector<Started> started = StartedPids(lines);
  for (const Started& s : started) EXPECT_TRUE(Dead(s.pid)) << s.name << " (pid " << s.pid << ") left behind";
  EXPECT_EQ(StoredVersions(run.store), run.versions) << "model versions lost or added in " << run.store;
  EXPECT_GE(FindLine(lines, "launcher: " + c.component + " killed by signal 9"), 0) << Tail(lines, 80);
  const std::string summary = ReadFile(tmp / "out/summary.json");

  if (c.component == "camera-sim") {
    EXPECT_EQ(launch->exit_code(), 1) << Tail(lines, 80);
    EXPECT_GE(FindLine(lines, "launcher: run failed: camera-sim killed by signal 9"), 0) << Tail(lines, 80);
    EXPECT_EQ(CountLines(lines, "launcher: restarting"), 0) << Tail(lines, 80);
    EXPECT_EQ(started.size(), 5u);
    EXPECT_TRUE(summary.empty()) << summary;
    return;
  }
  EXPECT_EQ(launch->exit_code(), 0) << Tail(lines, 80);
  EXPECT_GE(FindLine(lines, "launcher: restarting " + c.component + " (1/3)"), 0) << Tail(lines, 80);
  EXPECT_EQ(started.size(), 6u) << Tail(lines, 80);
  ASSERT_FALSE(summary.empty()) << Tail(lines, 80);
  const double ratio = JsonNumber(summary, "ratio").value_or(1);
  std::printf("[integration] %s restarted: ratio %.11g, lockstep_resends %.0f, feedforward_skipped %.0f\n",
              c.component.c_str(), ratio, JsonNumber(summary, "lockstep_resends").value_or(-1),
              JsonNumber(summary, "feedforward_skipped").value_or(-1));
  EXPECT_EQ(JsonNumber(summary, "frames"), kFrames);
  EXPECT_EQ(JsonNumber(summary, "model_version"), 1.0);
  EXPECT_EQ(JsonNumber(summary, "model_updates"), 0.0);
  EXPECT_LT(ratio, 0.2) << "no cancelling after the restart";
  if (c.component != "manifold-learner") {
    // Its twist for the current frame never came: camera-sim sent the frame again, and the
    // restarted component answered it (the others from their caches).
    EXPECT_GE(JsonNumber(summary, "lockstep_resends").value_or(0), 1) << "the stalled frame was never sent again";
  }
  if (c.component == "predictor") {
    EXPECT_EQ(CountLines(lines, "predictor: model v1"), 2) << "the restarted predictor did not get the latched model\n"
                                                            << Tail(lines, 80);
  }
  if (c.component == "manifold-learner") {
    // The restarted learner re-published v1 from the store (latched); the
    // predictor kept its model and never stopped predicting: every number of
    // the summary is the undisturbed run's.
    const long restart = FindLine(lines, "launcher: restarting manifold-learner");
    EXPECT_GE(FindLine(lines, "model v1 restored from the model store", restart < 0 ? 0 : restart), 0)
        << Tail(lines, 80);
    EXPECT_EQ(CountLines(lines, "learning failed"), 0);
    const Result<SimulationResult> ref = InProcess(DataFile("faults.pbtxt"));
    ASSERT_TRUE(ref.ok()) << ref.status().ToString();
    const std::vector<std::string> graph = KeyLines(summary);
    for (const std::string& line : KeyLines(SummaryJson(*ref).ToString()))
      EXPECT_NE(std::find(graph.begin(), graph.end(), line), graph.end())
          << "in-process " << line << " is not in the graph's summary:\n"
          << summary;
  }
}

INSTANTIATE_TEST_SUITE_P(EachComponent, ComponentFaultTest,
                         testing::Values(FaultCase{"camera-sim", 223}, FaultCase{"feature-tracker", 224},
                                         FaultCase{"manifold-learner", 225}, FaultCase{"predictor", 226},
                                         FaultCase{"servo-controller", 227}),
                         [](const testing::TestParamInfo<FaultCase>& info) {
                           std::string name = info.param.component;
                           for (char& ch : name)
                             if (ch == '-') ch = '_';
                           return name;
                         });

// The launcher SIGKILLed (it can do nothing more): every component dies
// with it, a stopped one too (PR_SET_PDEATHSIG is SIGKILL, which a stopped
// process acts on; SIGTERM would wait for a SIGCONT that never comes). This
// process is the orphans' subreaper, in the launcher's session: their process
// group is then not orphaned, so the kernel's SIGHUP + SIGCONT to a stopped
// member of an orphaned group cannot hide the gap (as when a script, not an
// interactive shell, ran the launcher).
void KillLauncher(unsigned domain, const std::string& stop) {
  ASSERT_EQ(prctl(PR_SET_CHILD_SUBREAPER, 1), 0);
  struct Reaper {  // the orphans' zombies, and the subreaper role, whatever the outcome
    ~Reaper() {
      while (waitpid(-1, nullptr, WNOHANG) > 0) {
      }
      prctl(PR_SET_CHILD_SUBREAPER, 0);
    }
  } reaper;
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  Cancelling run;
  ASSERT_NO_FATAL_FAILURE(StartCancelling(domain, tmp, &run));
  if (!stop.empty()) {
    ASSERT_EQ(kill(run.pid.at(stop), SIGSTOP), 0);
    ASSERT_TRUE(ReachesState(run.launch.get(), run.pid.at(stop), 'T')) << stop << " did not stop";
  }
  const std::vector<Started> started = StartedPids(run.launch->lines());
  ASSERT_EQ(kill(run.launch->pid(), SIGKILL), 0);  // the launcher only, not its process group
  ASSERT_TRUE(run.launch->Wait(10));
  const auto killed = Clock::now();
  const bool gone = AllDead(started, 10);
  std::printf("[integration] launcher killed%s: components gone after %.2f s\n",
              stop.empty() ? "" : (" while " + stop + " was stopped").c_str(), SecondsSince(killed));
  for (const Started& s : started)
    EXPECT_TRUE(Dead(s.pid)) << s.name << " (pid " << s.pid << ", state " << ProcState(s.pid) << ") outlived the launcher";
  EXPECT_TRUE(gone);
  EXPECT_EQ(StoredVersions(run.store), run.versions) << "model versions lost or added in " << run.store;
}

TEST(FaultTest, LauncherKilled) { KillLauncher(228, ""); }

TEST(FaultTest, LauncherKilledWhileAChildIsStopped) { KillLauncher(229, "predictor"); }

}  // namespace
}  // namespace nrmc::itest
