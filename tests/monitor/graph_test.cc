// nrmc-monitor against a real realtime graph on loopback (nrmc-launch
// compose/oscillatory-realtime.pbtxt): while the graph learns or cancels,
// ps lists the five components with the launcher's pids, topics shows every
// topic with its writer and reader components and no incompatible QoS, hz
// measures the image rate within 5 % of run.rate_hz, echo prints twists,
// latency prints the image's p50; watch sees the components join and, after
// servo-controller is SIGKILLed (the launcher restarts it), its lease expire.
//
// DDS domains (tests/monitor: 180..189, one per test):
//   180 SubcommandsOnARealtimeRun
//   181 WatchSeesJoinsAndAKilledComponentLost
#include <signal.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "monitor_util.h"

namespace nrmc::itest {
namespace {

constexpr unsigned kDomainSubcommands = 180;
constexpr unsigned kDomainWatch = 181;

const char* kCompose = "oscillatory-realtime.pbtxt";

// run.rate_hz of a compose file.
double ComposeRateHz(const std::string& path) {
  std::smatch m;
  const std::string text = ReadFile(path);
  static const std::regex re("rate_hz:\\s*([0-9.]+)");
  return std::regex_search(text, m, re) ? std::stod(m[1].str()) : -1;
}

std::map<std::string, pid_t> PidsByName(const std::vector<std::string>& lines) {
  std::map<std::string, pid_t> pids;
  for (const Started& s : StartedPids(lines)) pids[s.name] = s.pid;
  return pids;
}

// Starts the graph and waits until camera-sim has begun learning.
std::unique_ptr<Process> StartGraph(unsigned domain, const TempDir& tmp) {
  std::string error;
  std::unique_ptr<Process> launch = Process::Start(
      {LaunchBinary(), ComposeFile(kCompose), "--domain", std::to_string(domain), "--out", tmp / "out", "--timeout", "120"},
      &error);
  EXPECT_NE(launch, nullptr) << error;
  if (!launch) return nullptr;
  EXPECT_TRUE(launch->WaitForLine("camera-sim: graph ready", 60).has_value()) << Tail(launch->lines());
  return launch;
}

// The topics of the realtime predictive graph and who writes and reads them
// (the nodes' port lists: components/*/..._node.cc).
struct Expected {
  const char* topic;
  const char* type;
  std::set<std::string> writers, readers;
};
const std::vector<Expected>& GraphTopics() {
  static const std::vector<Expected> t = {
      {"nrmc/camera/image", "nrmc::camera::Image", {"camera-sim"}, {"feature-tracker"}},
      {"nrmc/camera/state", "nrmc::common::CameraState", {"camera-sim"}, {}},
      {"nrmc/camera/ground_truth", "nrmc::camera::GroundTruth", {"camera-sim"}, {}},
      {"nrmc/camera/object_model", "nrmc::camera::ObjectModel", {"camera-sim"}, {"feature-tracker"}},
      {"nrmc/vision/features", "nrmc::vision::Features", {"feature-tracker"},
       {"manifold-learner", "predictor", "servo-controller"}},
      {"nrmc/vision/desired_features", "nrmc::vision::Features", {"feature-tracker"}, {"servo-controller"}},
      {"nrmc/model/appearance", "nrmc::model::AppearanceModel", {"manifold-learner"}, {"camera-sim", "predictor"}},
      {"nrmc/model/update_request", "nrmc::model::UpdateRequest", {"predictor"}, {"manifold-learner"}},
      {"nrmc/model/update_reply", "nrmc::model::UpdateReply", {"manifold-learner"}, {"predictor"}},
      {"nrmc/control/prediction", "nrmc::control::Prediction", {"predictor"}, {"camera-sim", "servo-controller"}},
      {"nrmc/control/twist", "nrmc::control::Twist", {"servo-controller"}, {"camera-sim"}},
      {"nrmc/system/status", "nrmc::system::ComponentStatus",
       {"camera-sim", "feature-tracker", "manifold-learner", "predictor", "servo-controller"},
       {"camera-sim"}},
  };
  return t;
}

TEST(MonitorGraphTest, SubcommandsOnARealtimeRun) {
  unsetenv("NRMC_HOST");
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  const double rate_hz = ComposeRateHz(ComposeFile(kCompose));
  ASSERT_GT(rate_hz, 0);
  std::unique_ptr<Process> launch = StartGraph(kDomainSubcommands, tmp);
  ASSERT_NE(launch, nullptr);
  const std::map<std::string, pid_t> pids = PidsByName(launch->lines());
  ASSERT_EQ(pids.size(), 5u) << Tail(launch->lines());
  const std::string host = KernelHostName();

  // ps: every component once, with the launcher's pid, this host, a status.
  {
    const RunResult ps = RunMonitor({"ps"}, kDomainSubcommands);
    launch->Pump(0);
    ASSERT_EQ(ps.exit_code, 0) << ps.output;
    std::printf("[monitor] nrmc-monitor ps:\n%s", ps.output.c_str());
    const std::vector<PsLine> rows = ParsePs(ps.output);
    std::map<std::string, PsLine> by_component;
    for (const PsLine& r : rows) {
      EXPECT_FALSE(by_component.count(r.component)) << r.component << " listed twice\n" << ps.output;
      by_component[r.component] = r;
    }
    EXPECT_FALSE(by_component.count("nrmc-monitor")) << "ps lists itself\n" << ps.output;
    for (const auto& [name, pid] : pids) {
      ASSERT_TRUE(by_component.count(name)) << name << " missing\n" << ps.output;
      EXPECT_EQ(by_component[name].pid, pid) << name;
      EXPECT_EQ(by_component[name].host, host) << name;
      EXPECT_NE(by_component[name].state, "-") << name << " has no status\n" << ps.output;
    }
    EXPECT_EQ(by_component["camera-sim"].state, "RUNNING") << ps.output;
  }
  ASSERT_TRUE(launch->Running()) << Tail(launch->lines());

  // topics: every topic of the graph with its writers and readers, and no incompatible pair.
  {
    const RunResult topics = RunMonitor({"topics"}, kDomainSubcommands);
    launch->Pump(0);
    ASSERT_EQ(topics.exit_code, 0) << topics.output;
    std::printf("[monitor] nrmc-monitor topics:\n%s", topics.output.c_str());
    const auto seen = ParseTopics(topics.output);
    for (const Expected& e : GraphTopics()) {
      const auto it = seen.find(e.topic);
      ASSERT_NE(it, seen.end()) << e.topic << " missing\n" << topics.output;
      EXPECT_EQ(it->second.type, e.type) << e.topic;
      for (const std::string& w : e.writers) {
        ASSERT_TRUE(it->second.writers.count(w)) << e.topic << ": no writer " << w << "\n" << topics.output;
        EXPECT_EQ(it->second.writers.at(w), pids.at(w)) << e.topic << " writer " << w;
      }
      for (const std::string& r : e.readers) {
        ASSERT_TRUE(it->second.readers.count(r)) << e.topic << ": no reader " << r << "\n" << topics.output;
        EXPECT_EQ(it->second.readers.at(r), pids.at(r)) << e.topic << " reader " << r;
      }
    }
    EXPECT_EQ(topics.output.find("incompatible QoS"), std::string::npos) << topics.output;
    EXPECT_NE(topics.output.find("nrmc/camera/ground_truth: writers but no readers (info)"), std::string::npos)
        << "predictive mode reads no ground truth\n"
        << topics.output;
  }
  ASSERT_TRUE(launch->Running()) << Tail(launch->lines());

  // hz: the image rate within 5 % of run.rate_hz.
  {
    const RunResult hz = RunMonitor({"hz", "nrmc/camera/image", "--duration", "5"}, kDomainSubcommands, 30);
    launch->Pump(0);
    ASSERT_EQ(hz.exit_code, 0) << hz.output;
    std::printf("[monitor] nrmc-monitor hz nrmc/camera/image --duration 5:\n%s", hz.output.c_str());
    EXPECT_GE(CountLines(SplitLines(hz.output), "nrmc/camera/image: "), 4) << "one line per second";
    std::smatch m;
    ASSERT_TRUE(std::regex_search(hz.output, m, std::regex("nrmc-monitor hz: nrmc/camera/image: mean ([0-9.]+) Hz")))
        << hz.output;
    const double mean = std::stod(m[1].str());
    std::printf("[monitor] image rate: measured %.2f Hz, configured %.0f Hz (%.2f %%)\n", mean, rate_hz,
                100 * (mean - rate_hz) / rate_hz);
    EXPECT_LT(std::abs(mean - rate_hz), 0.05 * rate_hz) << hz.output;
    // The monitor's part of that: it saw (nearly) every frame camera-sim sent, so
    // the rate is the camera's own (best-effort images may drop one now and then).
    ASSERT_TRUE(std::regex_search(hz.output, m, std::regex("; frames ([0-9]+)\\.\\.([0-9]+), ([0-9]+) not received")))
        << hz.output;
    const double span = std::stod(m[2].str()) - std::stod(m[1].str()) + 1;
    EXPECT_GT(span, 3 * rate_hz) << "frames in 5 s";
    EXPECT_LT(std::stod(m[3].str()), 0.01 * span) << hz.output;
  }
  ASSERT_TRUE(launch->Running()) << Tail(launch->lines());

  // echo: three twists, each with its six values.
  {
    const RunResult echo =
        RunMonitor({"echo", "nrmc/control/twist", "--count", "3", "--duration", "20"}, kDomainSubcommands, 30);
    launch->Pump(0);
    ASSERT_EQ(echo.exit_code, 0) << echo.output;
    std::printf("[monitor] nrmc-monitor echo nrmc/control/twist --count 3:\n%s", echo.output.c_str());
    const std::vector<std::string> lines = SplitLines(echo.output);
    EXPECT_EQ(CountLines(lines, "--- nrmc/control/twist #"), 3);
    EXPECT_EQ(CountLines(lines, "  velocity: vx "), 3);
    EXPECT_GE(FindLine(lines, "--- nrmc/control/twist #3 "), 0);
  }

  // latency: the image's p50 (source timestamp -> reception), a plausible loopback figure.
  {
    const RunResult lat =
        RunMonitor({"latency", "nrmc/camera/image", "nrmc/control/twist", "--duration", "3"}, kDomainSubcommands, 30);
    launch->Pump(0);
    ASSERT_EQ(lat.exit_code, 0) << lat.output;
    std::printf("[monitor] nrmc-monitor latency nrmc/camera/image nrmc/control/twist --duration 3:\n%s",
                lat.output.c_str());
    std::smatch m;
    ASSERT_TRUE(std::regex_search(lat.output, m,
                                  std::regex("\\nnrmc/camera/image +([0-9]+) +([0-9.]+) +([0-9.]+) +([0-9.]+) +([0-9.]+)")))
        << lat.output;
    EXPECT_GT(std::stoi(m[1].str()), 100) << "samples in 3 s";
    const double p50 = std::stod(m[2].str()), capture_p50 = std::stod(m[5].str());
    EXPECT_GT(p50, 0);
    EXPECT_LT(p50, 100) << "ms, on loopback";
    EXPECT_GE(capture_p50, p50 * 0.5) << "capture precedes the write";
    EXPECT_TRUE(std::regex_search(lat.output, std::regex("\\nnrmc/control/twist +[1-9][0-9]* +[0-9.]+"))) << lat.output;
  }
  EXPECT_TRUE(launch->Running()) << "the checks ran past the run: they prove less\n" << Tail(launch->lines());
  launch->Signal(SIGINT);
  EXPECT_TRUE(launch->Wait(30)) << Tail(launch->lines());
}

TEST(MonitorGraphTest, WatchSeesJoinsAndAKilledComponentLost) {
  unsetenv("NRMC_HOST");
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  const std::string host = KernelHostName();
  std::string error;
  std::unique_ptr<Process> watch =
      Process::Start({MonitorBinary(), "watch", "--domain", std::to_string(kDomainWatch)}, &error);
  ASSERT_NE(watch, nullptr) << error;
  ASSERT_TRUE(watch->WaitForLine("nrmc-monitor: watching domain 181 from host " + host, 10).has_value())
      << watch->output();
  std::unique_ptr<Process> launch = StartGraph(kDomainWatch, tmp);
  ASSERT_NE(launch, nullptr);
  const std::map<std::string, pid_t> pids = PidsByName(launch->lines());
  ASSERT_EQ(pids.size(), 5u);

  // Every component joined, with its pid, and the host once.
  for (const auto& [name, pid] : pids) {
    const std::string joined =
        "nrmc-monitor: participant joined: " + name + " on " + host + " (pid " + std::to_string(pid) + ")";
    if (FindLine(watch->lines(), joined) < 0) {
      EXPECT_TRUE(WaitForLineDraining(watch.get(), joined, 10, launch.get()).has_value())
          << joined << "\n" << Tail(watch->lines(), 60);
    }
  }
  watch->ReadFor(0.5);
  EXPECT_EQ(CountLines(watch->lines(), "nrmc-monitor: host joined: " + host + " ("), 1) << Tail(watch->lines(), 60);
  EXPECT_EQ(CountLines(watch->lines(), "host lost"), 0);
  // camera-sim's status: RUNNING (learning) by now.
  const std::regex running("^nrmc-monitor: status: camera-sim on " + host + " \\(pid " +
                           std::to_string(pids.at("camera-sim")) + "\\): .*RUNNING \\(learning\\)");
  bool saw_running = false;
  for (size_t i = 0; !saw_running; ++i) {
    for (const std::string& l : watch->lines()) saw_running = saw_running || std::regex_search(l, running);
    if (saw_running || i >= 50) break;
    launch->Pump(0);
    watch->ReadFor(0.2);
  }
  EXPECT_TRUE(saw_running) << Tail(watch->lines(), 60);

  // Kill the servo once cancelling has begun; the launcher restarts it (ON_FAILURE).
  ASSERT_TRUE(WaitForLineDraining(launch.get(), "servo-controller: s_d captured", 60, watch.get()).has_value())
      << Tail(launch->lines());
  const pid_t servo = pids.at("servo-controller");
  ASSERT_EQ(kill(servo, SIGKILL), 0);
  const auto killed = Clock::now();
  const std::string lost = "nrmc-monitor: participant lost (lease expired): servo-controller on " + host + " (pid " +
                           std::to_string(servo) + ")";
  const std::optional<std::string> line = WaitForLineDraining(watch.get(), lost, 25, launch.get());
  ASSERT_TRUE(line.has_value()) << "no '" << lost << "' within 25 s\n" << Tail(watch->lines(), 60);
  std::printf("[monitor] '%s' %.1f s after SIGKILL\n", line->c_str(), SecondsSince(killed));
  // The restarted servo joined, and the run went on: no host was lost (it still has the others).
  const std::vector<Started> started = StartedPids(launch->lines());
  pid_t restarted = 0;
  for (const Started& s : started)
    if (s.name == "servo-controller" && s.pid != servo) restarted = s.pid;
  ASSERT_NE(restarted, 0) << Tail(launch->lines());
  EXPECT_GE(FindLine(watch->lines(), "nrmc-monitor: participant joined: servo-controller on " + host + " (pid " +
                                         std::to_string(restarted) + ")"),
            0)
      << Tail(watch->lines(), 60);
  EXPECT_EQ(CountLines(watch->lines(), "host lost"), 0) << "the monitor's own host is never lost";
  EXPECT_EQ(CountLines(watch->lines(), "participant lost (lease expired): servo-controller"), 1);
  EXPECT_EQ(CountLines(watch->lines(), "incompatible qos"), 0) << Tail(watch->lines(), 60);
  for (const std::string& l : watch->lines()) EXPECT_EQ(l.rfind("nrmc-monitor: ", 0), 0u) << l;

  launch->Signal(SIGINT);
  EXPECT_TRUE(launch->Wait(30));
  ASSERT_EQ(watch->Signal(SIGINT), 0);
  ASSERT_TRUE(watch->Wait(10)) << "watch did not stop on SIGINT";
  EXPECT_EQ(watch->exit_code(), 0) << watch->output();
  std::printf("[monitor] nrmc-monitor watch:\n%s", watch->output().c_str());
}

}  // namespace
}  // namespace nrmc::itest
