// nrmc-launch end to end with stand-in components: /bin/sh scripts named
// nrmc-camera-sim, nrmc-feature-tracker, ... in a temporary bin dir. They record their
// arguments and pids; camera-sim writes summary.json/summary.txt at the
// summary_path of its configuration, as the real one does.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "launch_util.h"

namespace {

namespace fs = std::filesystem;

const char* const kComponents[] = {"camera-sim", "feature-tracker", "manifold-learner", "predictor",
                                   "servo-controller"};

using nrmc::launch_test::Launched;
using nrmc::launch_test::ReadFile;

void WriteFile(const fs::path& path, const std::string& text) {
  std::ofstream(path) << text;
}

// Every stand-in: records "$$" in <out>/pids and its argv in <out>/<name>.args
// (the config is <out>/<name>.pbtxt, so <out> is dirname of $2).
std::string Prologue(const std::string& name) {
  return "#!/bin/sh\nout=$(dirname \"$2\")\necho $$ >> \"$out/pids\"\necho \"$*\" > \"$out/" + name +
         ".args\"\necho \"uri=$CYCLONEDDS_URI\" >> \"$out/" + name + ".args\"\n";
}

constexpr const char* kCameraSim = R"sh(echo "camera-sim: rendering"
sp=$(sed -n 's/^summary_path: "\(.*\)"$/\1/p' "$2")
sleep 0.3
printf '{"frames": 10}\n' > "$sp"
printf 'frames: 10\nresidual motion: 0.1 px\n' > "${sp%.json}.txt"
echo "camera-sim: done" >&2
)sh";
constexpr const char* kLearner = R"(echo "learning: period=1.0 progress=0.25"
echo "learning: period=1.0 progress=0.50"
echo "learning: period=1.0 progress=0.50"
echo "learning: done progress=1.00"
exec sleep 100
)";
constexpr const char* kIdle = "exec sleep 100\n";

class LaunchTest : public testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::path(testing::TempDir()) /
            ("launch_" + std::string(testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(root_);
    fs::create_directories(root_ / "bin");
    for (const char* name : kComponents) {
      const std::string body = std::string(name) == "camera-sim"         ? kCameraSim
                               : std::string(name) == "manifold-learner" ? kLearner
                                                                         : kIdle;
      SetComponent(name, body);
    }
    WriteFile(root_ / "compose.pbtxt", R"(name: "e2e"
domain_id: 3
servo_controller { control { mode: FEEDBACK } }
component { name: "feature-tracker" }
component { name: "manifold-learner" }
component { name: "predictor" restart { when: ON_FAILURE max_restarts: 1 backoff_s: 0.05 } }
component { name: "servo-controller" }
component { name: "camera-sim" start_delay_s: 0.1 }
)");
  }

  void SetComponent(const std::string& name, const std::string& body) {
    const fs::path path = root_ / "bin" / ("nrmc-" + name);
    WriteFile(path, Prologue(name) + body);
    fs::permissions(path, fs::perms::owner_all);
  }

  // Runs nrmc-launch to completion with stdout/stderr captured.
  Launched Launch(std::vector<std::string> args, const std::string& binary = NRMC_LAUNCH_BINARY,
                  const std::string& cwd = "") {
    return nrmc::launch_test::RunCaptured(binary, std::move(args), root_, nullptr, cwd);
  }

  static pid_t Spawn(const std::string& binary, std::vector<std::string>* args, posix_spawn_file_actions_t* actions) {
    args->insert(args->begin(), binary);
    std::vector<char*> argv;
    for (std::string& a : *args) argv.push_back(a.data());
    argv.push_back(nullptr);
    pid_t pid = -1;
    EXPECT_EQ(posix_spawn(&pid, binary.c_str(), actions, nullptr, argv.data(), environ), 0);
    return pid;
  }

  static int Wait(pid_t pid) {
    int status = 0;
    while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }

  std::vector<std::string> Args(std::vector<std::string> extra = {}) const {
    std::vector<std::string> args = {(root_ / "compose.pbtxt").string(), "--out", out().string(), "--bin-dir",
                                     (root_ / "bin").string()};
    args.insert(args.end(), extra.begin(), extra.end());
    return args;
  }

  fs::path out() const { return root_ / "out"; }

  // Every stand-in that ran is gone (reaped by nrmc-launch before it exited).
  void ExpectNoComponentRemains(const fs::path& out_dir) const {
    std::ifstream pids(out_dir / "pids");
    int count = 0;
    for (pid_t pid; pids >> pid; ++count) {
      errno = 0;
      EXPECT_EQ(kill(pid, 0), -1) << "pid " << pid << " still exists";
      EXPECT_EQ(errno, ESRCH);
    }
    EXPECT_GT(count, 0);
  }

  fs::path root_;
};

TEST_F(LaunchTest, RunsTheGraphAndPrintsTheSummary) {
  WriteFile(root_ / "cyclone.xml", "<CycloneDDS/>\n");
  const Launched r = Launch(Args({"--domain", "7", "--cyclone-config", (root_ / "cyclone.xml").string()}));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("[camera-sim] camera-sim: rendering\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("[camera-sim] camera-sim: done\n"), std::string::npos) << r.out;  // stderr too
  EXPECT_NE(r.out.find("[manifold-learner] learning: period=1.0 progress=0.25\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("launcher: learning 25%\n"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("launcher: learning 50%\n"), r.out.rfind("launcher: learning 50%\n")) << r.out;
  EXPECT_NE(r.out.find("launcher: learning 100%\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("frames: 10\nresidual motion: 0.1 px\n"), std::string::npos) << r.out;
  const std::string summary = fs::absolute(out() / "summary.json").lexically_normal().string();
  EXPECT_NE(r.out.find("launcher: summary written to " + summary + "\n"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(summary));
  // Configs, arguments, environment, logs.
  for (const char* name : kComponents) {
    EXPECT_TRUE(fs::exists(out() / (std::string(name) + ".pbtxt"))) << name;
    EXPECT_TRUE(fs::exists(out() / (std::string(name) + ".log"))) << name;
    const std::string args = ReadFile(out() / (std::string(name) + ".args"));
    EXPECT_NE(args.find("--config " + (out() / name).string() + ".pbtxt --domain 7\n"), std::string::npos) << args;
    EXPECT_NE(args.find("uri=file://" + (root_ / "cyclone.xml").string()), std::string::npos) << args;
  }
  EXPECT_NE(ReadFile(out() / "camera-sim.pbtxt").find("summary_path: \"" + summary + "\""), std::string::npos);
  EXPECT_NE(ReadFile(out() / "camera-sim.log").find("camera-sim: done\n"), std::string::npos);
  // Compose order: camera-sim (last, with a delay) starts after the others.
  EXPECT_LT(r.out.find("launcher: started servo-controller"), r.out.find("launcher: started camera-sim"));
  ExpectNoComponentRemains(out());
}

TEST_F(LaunchTest, QuietHidesComponentOutputButKeepsTheLogs) {
  const Launched r = Launch(Args({"--quiet"}));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_EQ(r.out.find("[camera-sim]"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("launcher: learning 100%"), std::string::npos) << r.out;
  EXPECT_NE(ReadFile(out() / "camera-sim.log").find("camera-sim: rendering"), std::string::npos);
  EXPECT_NE(ReadFile(out() / "camera-sim.args").find("--domain 3\n"), std::string::npos);  // the compose's
}

TEST_F(LaunchTest, CrashingComponentFailsTheRunAfterItsRestarts) {
  SetComponent("predictor", "echo 'predictor: model v1'\nkill -9 $$\n");
  SetComponent("camera-sim", kIdle);
  const Launched r = Launch(Args());
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_NE(r.out.find("launcher: restarting predictor (1/1)\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("launcher: run failed: predictor killed by signal 9 (Killed) after 1 restart\n"),
            std::string::npos)
      << r.out;
  ExpectNoComponentRemains(out());
}

// Failing fast: a component that fails (exit 1, its cause last on stderr, as
// NodeMain does) is not restarted despite ON_FAILURE; the run stops at once
// and the launcher's last line names the component and the cause.
TEST_F(LaunchTest, ComponentThatFailsWithItsCauseStopsTheRunWithoutRestart) {
  WriteFile(root_ / "compose.pbtxt", R"(name: "e2e"
domain_id: 3
component { name: "feature-tracker" restart { when: ON_FAILURE max_restarts: 3 backoff_s: 0.05 } }
component { name: "manifold-learner" }
component { name: "predictor" restart { when: ON_FAILURE max_restarts: 3 } }
component { name: "servo-controller" }
component { name: "camera-sim" }
)");
  SetComponent("feature-tracker",
               "sleep 0.2\necho 'feature-tracker: frame 122: no blob near feature 1' >&2\n"
               "echo 'feature-tracker: failed: frame 123: feature 1 lost for 11 frames (out of the image or "
               "occluded?)' >&2\nexit 1\n");
  SetComponent("camera-sim", kIdle);
  const auto start = std::chrono::steady_clock::now();
  const Launched r = Launch(Args({"--quiet"}));
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_LT(seconds, 5.0) << r.out;
  EXPECT_NE(r.out.find("launcher: not restarting feature-tracker: exit status 1 says the run cannot work\n"),
            std::string::npos)
      << r.out;
  EXPECT_EQ(r.out.find("launcher: restarting"), std::string::npos) << r.out;
  const std::string failed =
      "launcher: run failed: feature-tracker failed: frame 123: feature 1 lost for 11 frames (out of the image or "
      "occluded?); exited with status 1\n";
  EXPECT_NE(r.out.find(failed), std::string::npos) << r.out;
  EXPECT_EQ(r.out.size() - r.out.rfind(failed), failed.size()) << "not the last line:\n" << r.out;
  ExpectNoComponentRemains(out());
}

// Exit 2 (bad configuration) is not restarted either.
TEST_F(LaunchTest, ComponentWithABadConfigurationIsNotRestarted) {
  SetComponent("predictor", "echo 'predictor: bad.pbtxt:3: field x is out of range' >&2\nexit 2\n");
  SetComponent("camera-sim", kIdle);
  const Launched r = Launch(Args());
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_EQ(r.out.find("launcher: restarting predictor"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("launcher: run failed: predictor failed: bad.pbtxt:3: field x is out of range; exited with "
                       "status 2\n"),
            std::string::npos)
      << r.out;
  ExpectNoComponentRemains(out());
}

// The compose file's warnings are printed before the run, which still runs.
TEST_F(LaunchTest, PrintsTheComposeWarningsBeforeTheRun) {
  WriteFile(root_ / "compose.pbtxt", R"(name: "e2e"
domain_id: 3
camera_sim { motion { kind: "oscillatory" amplitude_deg: 80 } }
)");
  const Launched r = Launch(Args({"--quiet"}));
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  const size_t warning = r.out.find("launcher: warning: camera_sim.motion: point ");
  ASSERT_NE(warning, std::string::npos) << r.out;
  EXPECT_NE(r.out.find("seen from the reference pose", warning), std::string::npos) << r.out;
  EXPECT_LT(warning, r.out.find("launcher: started ")) << r.out;
}

TEST_F(LaunchTest, TimeoutFailsTheRun) {
  SetComponent("camera-sim", kIdle);
  const Launched r = Launch(Args({"--timeout", "0.5"}));
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_NE(r.out.find("launcher: run failed: timed out after 0.5 s"), std::string::npos) << r.out;
  ExpectNoComponentRemains(out());
}

TEST_F(LaunchTest, SigintStopsEverythingWithExitCode130) {
  SetComponent("camera-sim", kIdle);
  std::vector<std::string> args = Args();
  int pipe_fds[2];
  ASSERT_EQ(pipe2(pipe_fds, O_CLOEXEC), 0);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, pipe_fds[1], STDOUT_FILENO);
  const pid_t pid = Spawn(NRMC_LAUNCH_BINARY, &args, &actions);
  posix_spawn_file_actions_destroy(&actions);
  close(pipe_fds[1]);
  FILE* out = fdopen(pipe_fds[0], "r");
  std::string text;
  char line[4096];
  bool interrupted = false;
  while (std::fgets(line, sizeof line, out) != nullptr) {
    text += line;
    if (!interrupted && text.find("launcher: started camera-sim") != std::string::npos) {
      kill(pid, SIGINT);  // every component is running now
      interrupted = true;
    }
  }
  std::fclose(out);
  EXPECT_EQ(Wait(pid), 130) << text;
  EXPECT_TRUE(interrupted) << text;
  EXPECT_NE(text.find("launcher: run failed: interrupted by SIGINT\n"), std::string::npos) << text;
  ExpectNoComponentRemains(this->out());
}

TEST_F(LaunchTest, DefaultsFindExecutablesNextToTheLauncherAndNameTheOutputDir) {
  fs::copy_file(NRMC_LAUNCH_BINARY, root_ / "bin" / "nrmc-launch");
  fs::create_directories(root_ / "cwd");
  const Launched r = Launch({(root_ / "compose.pbtxt").string()}, (root_ / "bin" / "nrmc-launch").string(),
                            (root_ / "cwd").string());
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  std::vector<fs::path> runs;
  for (const auto& entry : fs::directory_iterator(root_ / "cwd" / "out")) runs.push_back(entry.path());
  ASSERT_EQ(runs.size(), 1u);
  const std::string dir = runs[0].filename().string();
  EXPECT_EQ(dir.rfind("run-e2e-", 0), 0u) << dir;
  EXPECT_EQ(dir.size(), std::string("run-e2e-YYYYmmdd-HHMMSS").size()) << dir;
  EXPECT_TRUE(fs::exists(runs[0] / "summary.json"));
}

// Installed layout (docs/design.md, "Installed layout"): a relative compose path that is not
// under the working directory is found in <bin>/../share/nrmc/compose, as /usr/share/nrmc/compose
// for /usr/bin/nrmc-launch; one found nowhere is named with every path tried.
TEST_F(LaunchTest, RelativeComposeIsFoundInTheShareDirectoryNextToTheExecutables) {
  fs::copy_file(NRMC_LAUNCH_BINARY, root_ / "bin" / "nrmc-launch");
  fs::create_directories(root_ / "share" / "nrmc" / "compose");
  fs::create_directories(root_ / "cwd");
  fs::rename(root_ / "compose.pbtxt", root_ / "share" / "nrmc" / "compose" / "e2e.pbtxt");
  const std::string launch = (root_ / "bin" / "nrmc-launch").string();
  for (const std::string given : {"e2e.pbtxt", "compose/e2e.pbtxt"}) {
    fs::remove_all(out());
    const Launched r = Launch({given, "--out", out().string()}, launch, (root_ / "cwd").string());
    ASSERT_EQ(r.exit_code, 0) << given << "\n" << r.out << r.err;
    EXPECT_TRUE(fs::exists(out() / "summary.json")) << given;
  }
  const Launched missing = Launch({"no-such.pbtxt", "--out", out().string()}, launch, (root_ / "cwd").string());
  EXPECT_EQ(missing.exit_code, 2) << missing.out << missing.err;
  EXPECT_NE(missing.err.find("no compose file no-such.pbtxt (tried " + (root_ / "cwd" / "no-such.pbtxt").string() +
                             ", " + (root_ / "share" / "nrmc" / "no-such.pbtxt").string() + ", " +
                             (root_ / "share" / "nrmc" / "compose" / "no-such.pbtxt").string()),
            std::string::npos)
      << missing.err;
}

TEST_F(LaunchTest, MissingExecutableIsASetupErrorNamingThePaths) {
  fs::remove(root_ / "bin" / "nrmc-predictor");
  const Launched r = Launch(Args());
  EXPECT_EQ(r.exit_code, 2) << r.out << r.err;
  EXPECT_NE(r.err.find("no executable nrmc-predictor (tried " + (root_ / "bin" / "nrmc-predictor").string()),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(out()));  // nothing written before the setup is known good
}

TEST_F(LaunchTest, InvalidComposeIsRejectedWithItsLocation) {
  WriteFile(root_ / "compose.pbtxt", "name: \"e2e\"\ncomponent { name: \"camera-simulator\" }\n");
  const Launched r = Launch(Args());
  EXPECT_EQ(r.exit_code, 2) << r.out << r.err;
  EXPECT_NE(r.err.find((root_ / "compose.pbtxt").string() + ":2"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("camera-simulator"), std::string::npos) << r.err;
}

TEST_F(LaunchTest, UsageAndHelp) {
  Launched r = Launch({"--help"});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("usage: nrmc-launch COMPOSE.pbtxt"), std::string::npos) << r.out;
  r = Launch({(root_ / "compose.pbtxt").string(), "--frobnicate"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("unknown option '--frobnicate'"), std::string::npos) << r.err;
  r = Launch({});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("no compose file given"), std::string::npos) << r.err;
  r = Launch({(root_ / "compose.pbtxt").string(), "--domain", "231"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--domain needs an integer in 0..230"), std::string::npos) << r.err;
  r = Launch({(root_ / "compose.pbtxt").string(), "--timeout=-1"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--timeout needs seconds >= 0"), std::string::npos) << r.err;
}

}  // namespace

// A component's scheduling reaches its node as --cpus / --rt-priority (docs/design.md,
// "Real-time scheduling"); components without one get neither flag.
TEST_F(LaunchTest, SchedulingBecomesTheNodesFlags) {
  std::string compose = ReadFile(root_ / "compose.pbtxt");
  const std::string predictor = "component { name: \"predictor\" ";
  compose.replace(compose.find(predictor), predictor.size(),
                  predictor + "scheduling { cpus: 1 cpus: 0 rt_priority: 20 keep_awake: true } ");
  WriteFile(root_ / "compose.pbtxt", compose);
  const Launched r = Launch(Args());
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const std::string args = ReadFile(out() / "predictor.args");
  EXPECT_NE(args.find("--domain 3 --cpus 1,0 --rt-priority 20 --keep-awake\n"), std::string::npos) << args;
  EXPECT_EQ(ReadFile(out() / "servo-controller.args").find("--keep-awake"), std::string::npos);
  EXPECT_EQ(ReadFile(out() / "servo-controller.args").find("--cpus"), std::string::npos);
  EXPECT_EQ(ReadFile(out() / "servo-controller.args").find("--rt-priority"), std::string::npos);
}

// camera_sim.frame_trace_path: a relative path lands in the run's output directory; an
// absolute one is left alone.
TEST_F(LaunchTest, ARelativeFrameTraceIsInTheOutputDirectory) {
  const std::string compose = ReadFile(root_ / "compose.pbtxt");
  for (const std::string& given : {std::string("frames.csv"), (root_ / "elsewhere.csv").string()}) {
    WriteFile(root_ / "compose.pbtxt", compose + "camera_sim { frame_trace_path: \"" + given + "\" }\n");
    fs::remove_all(out());
    const Launched r = Launch(Args());
    ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
    const std::string expected =
        given == "frames.csv" ? fs::absolute(out() / "frames.csv").lexically_normal().string() : given;
    const std::string config = ReadFile(out() / "camera-sim.pbtxt");
    EXPECT_NE(config.find("frame_trace_path: \"" + expected + "\""), std::string::npos) << config;
  }
}

TEST_F(LaunchTest, SchedulingOutOfRangeIsRefusedWithItsField) {
  std::string compose = ReadFile(root_ / "compose.pbtxt");
  const std::string predictor = "component { name: \"predictor\" ";
  compose.replace(compose.find(predictor), predictor.size(), predictor + "scheduling { rt_priority: 100 } ");
  WriteFile(root_ / "compose.pbtxt", compose);
  const Launched r = Launch(Args());
  EXPECT_EQ(r.exit_code, 2) << r.out << r.err;
  EXPECT_NE(r.err.find("component[2].scheduling.rt_priority = 100 is out of range"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out() / "pids"));
}
