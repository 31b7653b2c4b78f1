// nrmc-bridge end to end, with third-party code as the judge (docs/design.md,
// "Live bridge"): Foxglove's npm client @foxglove/ws-protocol (over ws)
// connects during a lockstep run, lists the channels, subscribes and decodes
// with @foxglove/omgidl-serialization (tests/bridge/ws_judge.js); a recording
// of the same run (nrmc-record, `inspect --json`: Cyclone's own decoding) says
// what the C++ side wrote. The bridge's "readers:" lines and DDS discovery
// (DCPSSubscription) say which DDS readers exist: none before a subscription
// while the graph runs, the image's only while it is subscribed. A slow client fills its queue (drops counted) and
// vanishes without a close; hostile clients get statuses; the bridge serves
// on and stops cleanly on SIGTERM.
//
// The scenario is compose/oscillatory.pbtxt shortened (4 s learning, 3 s
// cancelling: 700 frames of the default 640 x 480 camera).
// DDS domains: 70 the judged run, 71 the hostile clients (72: cli_test.cc).
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include "process_util.h"
#include "runtime/builtin.h"
#include "runtime/participant.h"
#include "runtime/topic_table.h"

namespace nrmc::itest {
namespace {

constexpr unsigned kDomainRun = 70;
constexpr unsigned kDomainHostile = 71;

std::string BridgeBinary() { return NRMC_BRIDGE_BINARY; }
std::string RecordBinary() { return NRMC_RECORD_BINARY; }
std::string NpmDir() { return BuildDir() + "/npm-judge"; }
std::string Judge() { return SourceDir() + "/tests/bridge/ws_judge.js"; }

// `node ws_judge.js ARGS...` with the judge's node_modules.
std::vector<std::string> NodeJudge(const std::vector<std::string>& args) {
  std::vector<std::string> argv = {"/usr/bin/env", "NODE_PATH=" + NpmDir() + "/node_modules", "node", Judge()};
  argv.insert(argv.end(), args.begin(), args.end());
  return argv;
}

// deploy/npm-judge.sh: the pinned npm packages under the build tree.
bool InstallJudge() {
  const RunResult npm = RunCommand({"/bin/bash", SourceDir() + "/deploy/npm-judge.sh", NpmDir()}, 600);
  std::printf("%s", npm.output.c_str());
  EXPECT_EQ(npm.exit_code, 0) << npm.output;
  return npm.exit_code == 0;
}

// Starts nrmc-bridge on a free port of 127.0.0.1; *url = its ws:// address.
std::unique_ptr<Process> StartBridge(unsigned domain, std::string* url) {
  std::unique_ptr<Process> b =
      Process::Start({BridgeBinary(), "--domain", std::to_string(domain), "--listen", "127.0.0.1:0", "--stats"});
  if (!b) return nullptr;
  const std::optional<std::string> line = b->WaitForLine("nrmc-bridge: serving domain", 20);
  EXPECT_TRUE(line) << b->output();
  std::smatch m;
  static const std::regex re("(ws://127\\.0\\.0\\.1:[0-9]+)");
  if (!line || !std::regex_search(*line, m, re)) return nullptr;
  *url = m[1].str();
  return b;
}

// The bridge's "readers:" lines from line `from` on.
std::vector<std::string> ReaderLines(const Process& bridge, size_t from = 0) {
  std::vector<std::string> out;
  for (size_t i = from; i < bridge.lines().size(); ++i)
    if (bridge.lines()[i].rfind("nrmc-bridge: readers: ", 0) == 0) out.push_back(bridge.lines()[i]);
  return out;
}

// DDS discovery's own word on the bridge's readers (DCPSSubscription, as
// nrmc-monitor reads it): the topics read by participants of `component`.
class DiscoveredReaders {
 public:
  bool Init(unsigned domain) {
    auto p = runtime::Participant::Create(domain, "bridge-judge-test");
    if (!p.ok()) return false;
    participant_.emplace(std::move(*p));
    auto r = runtime::DiscoveryReader::Create(*participant_);
    if (!r.ok()) return false;
    reader_ = std::move(*r);
    return true;
  }
  std::set<std::string> Of(const std::string& component) {
    if (auto events = reader_.Take(); events.ok())
      for (const runtime::DiscoveryEvent& e : *events) snapshot_.Apply(e);
    std::set<std::string> topics;
    for (const auto& [handle, r] : snapshot_.readers)
      if (const runtime::ParticipantInfo* owner = snapshot_.Owner(r);
          owner != nullptr && runtime::ParticipantComponent(*owner) == component)
        topics.insert(r.topic);
    return topics;
  }
  // Waits up to `seconds` (reading `pump`'s output meanwhile) until `pred` holds for `component`'s readers.
  template <typename Pred>
  bool WaitFor(const std::string& component, Process* pump, double seconds, Pred pred) {
    const auto t0 = Clock::now();
    while (!pred(Of(component))) {
      if (SecondsSince(t0) > seconds) return false;
      pump->ReadFor(0.05);
    }
    return true;
  }

 private:
  std::optional<runtime::Participant> participant_;
  runtime::DiscoveryReader reader_;
  runtime::DiscoverySnapshot snapshot_;
};

// "nrmc-bridge: client N gone: sent S messages, dropped D".
std::optional<std::string> FindGone(const Process& bridge, int client) {
  const std::string prefix = "nrmc-bridge: client " + std::to_string(client) + " gone:";
  for (const std::string& l : bridge.lines())
    if (l.rfind(prefix, 0) == 0) return l;
  return std::nullopt;
}

std::string Replace(std::string s, const std::string& from, const std::string& to) {
  const size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << "\"" << from << "\" not in the compose file";
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

TEST(BridgeJudgeTest, FoxgloveClientDecodesALiveRunAndReadersFollowSubscriptions) {
  ASSERT_TRUE(InstallJudge());
  TempDir tmp("nrmc-bridge-judge");
  ASSERT_TRUE(tmp.ok());
  std::string compose = ReadFile(ComposeFile("oscillatory.pbtxt"));
  // 12 s of learning: the graph must still be running when the judge subscribes
  // (after images have flowed unsubscribed for a while). A lockstep run is as
  // fast as the machine: 700 frames ended before the subscription on an idle one.
  compose = Replace(compose, "learn_seconds: 10", "learn_seconds: 12");
  compose = Replace(compose, "cancel_seconds: 20", "cancel_seconds: 3");
  compose = Replace(compose, "settle_seconds: 2", "settle_seconds: 1");
  WriteFile(tmp / "short.pbtxt", compose);

  std::string url;
  std::unique_ptr<Process> bridge = StartBridge(kDomainRun, &url);
  ASSERT_TRUE(bridge);
  // What the C++ side writes: a recording of the topics the judge subscribes to (and the views' sources).
  const std::string recording = tmp / "run.mcap";
  std::unique_ptr<Process> recorder =
      Process::Start({RecordBinary(), "--domain", std::to_string(kDomainRun), "--out", recording, "--no-views",
                      "--topic", "nrmc/control/twist", "--topic", "nrmc/camera/image", "--topic",
                      "nrmc/camera/ground_truth", "--topic", "nrmc/vision/features"});
  ASSERT_TRUE(recorder);
  ASSERT_TRUE(recorder->WaitForLine("nrmc-record: recording 4 topics", 20)) << recorder->output();
  std::unique_ptr<Process> judge = Process::Start(NodeJudge({"live", url, tmp.path()}));
  ASSERT_TRUE(judge);
  ASSERT_TRUE(judge->WaitForLine("judge: connected: 17 channels", 30)) << judge->output();
  // The client that stops reading connects now and subscribes with the judge
  // (DIR/go), so the run cannot end before it has its first image.
  std::unique_ptr<Process> slow = Process::Start(NodeJudge({"slow", url, "3", tmp.path()}));
  ASSERT_TRUE(slow);
  ASSERT_TRUE(slow->WaitForLine("judge: slow client connected", 30)) << slow->output();
  std::unique_ptr<Process> launch =
      Process::Start({LaunchBinary(), tmp / "short.pbtxt", "--domain", std::to_string(kDomainRun), "--out", tmp / "out",
                      "--timeout", "300", "--quiet"});
  ASSERT_TRUE(launch);
  DiscoveredReaders discovered;
  ASSERT_TRUE(discovered.Init(kDomainRun));
  const std::string image = runtime::topics::kImage;

  // The graph runs (images are being recorded) while the client is connected and subscribes to nothing.
  const auto t0 = Clock::now();
  while (!(fs::exists(recording) && fs::file_size(recording) > (4u << 20)) && SecondsSince(t0) < 120) {
    bridge->ReadFor(0.1);
    launch->Pump(0);
  }
  ASSERT_GT(fs::file_size(recording), 4u << 20) << "the graph wrote no images: " << launch->output();
  bridge->ReadFor(1.2);  // a --stats line of this moment
  const std::vector<std::string> idle = ReaderLines(*bridge);
  ASSERT_FALSE(idle.empty());
  EXPECT_EQ(idle.back(),
            "nrmc-bridge: readers: none; clients 2; from DDS 0 samples (0 bytes), sent 0 messages (0 bytes), dropped 0")
      << "a reader without a subscription while images flow";
  // Discovery agrees: the tracker's image reader is there, none of the bridge's.
  EXPECT_TRUE(discovered.WaitFor("feature-tracker", bridge.get(), 10, [&](const auto& t) { return t.count(image); }));
  EXPECT_EQ(discovered.Of("nrmc-bridge"), std::set<std::string>{}) << "the bridge has readers nobody asked for";
  const size_t subscribed_from = bridge->lines().size();
  WriteFile(tmp / "go", "");
  ASSERT_TRUE(judge->WaitForLine("judge: subscribed", 30)) << judge->output();
  EXPECT_TRUE(discovered.WaitFor("nrmc-bridge", bridge.get(), 10, [&](const auto& t) {
    return t == std::set<std::string>{image, "nrmc/camera/ground_truth", "nrmc/vision/features",
                                      "nrmc/vision/desired_features", "nrmc/control/twist"};
  })) << "discovery does not show the subscribed topics' readers";

  ASSERT_TRUE(launch->Wait(330)) << launch->output();
  ASSERT_EQ(launch->exit_code(), 0) << Tail(launch->lines());
  ASSERT_TRUE(slow->Wait(60)) << slow->output();
  EXPECT_EQ(slow->exit_code(), 0) << slow->output();
  std::printf("[bridge] %s", slow->output().c_str());
  ASSERT_EQ(recorder->Signal(SIGINT), 0);
  ASSERT_TRUE(recorder->Wait(30));
  ASSERT_EQ(recorder->exit_code(), 0) << recorder->output();
  const RunResult inspect =
      RunCommand({"/bin/bash", "-c", "\"$0\" inspect --json \"$1\" > \"$2.tmp\" && mv \"$2.tmp\" \"$2\"",
                  RecordBinary(), recording, tmp / "expected.jsonl"},
                 300);
  ASSERT_EQ(inspect.exit_code, 0) << inspect.output;
  ASSERT_TRUE(judge->Wait(300));
  std::printf("[bridge] node ws_judge.js live: exit %d\n%s", judge->exit_code(), judge->output().c_str());
  ASSERT_EQ(judge->exit_code(), 0) << judge->output();
  EXPECT_TRUE(discovered.WaitFor("nrmc-bridge", bridge.get(), 10, [](const auto& t) { return t.empty(); }))
      << "the bridge's readers outlive its last client";
  bridge->ReadFor(1.5);

  // Readers: created at the subscription, the image's deleted at its unsubscribe
  // while the twist's stays, none once the client is gone.
  const std::vector<std::string> lines = ReaderLines(*bridge, subscribed_from);
  const auto has = [](const std::string& l, const char* s) { return l.find(s) != std::string::npos; };
  long with_image = -1, without_image = -1, none = -1;
  for (size_t i = 0; i < lines.size(); ++i) {
    if (with_image < 0 && has(lines[i],
                              "readers: nrmc/camera/image, nrmc/camera/ground_truth, nrmc/vision/features, "
                              "nrmc/vision/desired_features, nrmc/control/twist;"))
      with_image = static_cast<long>(i);
    if (with_image >= 0 && without_image < 0 &&
        has(lines[i],
            "readers: nrmc/camera/ground_truth, nrmc/vision/features, nrmc/vision/desired_features, "
            "nrmc/control/twist; clients 1;"))
      without_image = static_cast<long>(i);
    if (without_image >= 0 && none < 0 && has(lines[i], "readers: none; clients 0;")) none = static_cast<long>(i);
  }
  EXPECT_GE(with_image, 0) << bridge->output();
  EXPECT_GT(without_image, with_image) << bridge->output();
  EXPECT_GT(none, without_image) << bridge->output();
  // The slow client (the second to connect) had its image queue overflow (drops
  // counted) and its vanishing without a close was cleaned up.
  const std::optional<std::string> gone = FindGone(*bridge, 2);
  ASSERT_TRUE(gone) << bridge->output();
  std::smatch m;
  static const std::regex dropped("dropped ([0-9]+)");
  ASSERT_TRUE(std::regex_search(*gone, m, dropped)) << *gone;
  EXPECT_GT(std::stoull(m[1].str()), 0u) << "the paused client's queue never overflowed: " << *gone;
  std::printf("[bridge] %s\n[bridge] %s\n[bridge] %s\n", gone->c_str(), FindGone(*bridge, 1).value_or("").c_str(),
              lines.back().c_str());

  ASSERT_EQ(bridge->Signal(SIGTERM), 0);
  ASSERT_TRUE(bridge->Wait(20));
  EXPECT_EQ(bridge->exit_code(), 0) << bridge->output();
  EXPECT_NE(bridge->output().find("nrmc-bridge: stopped by SIGTERM"), std::string::npos) << bridge->output();
}

TEST(BridgeJudgeTest, HostileClientsGetStatusesAndTheBridgeServesOnThenStopsCleanly) {
  ASSERT_TRUE(InstallJudge());
  std::string url;
  std::unique_ptr<Process> bridge = StartBridge(kDomainHostile, &url);
  ASSERT_TRUE(bridge);
  const RunResult hostile = RunCommand(NodeJudge({"hostile", url}), 120);
  std::printf("[bridge] node ws_judge.js hostile: exit %d\n%s", hostile.exit_code, hostile.output.c_str());
  EXPECT_EQ(hostile.exit_code, 0) << hostile.output;
  bridge->ReadFor(0.5);
  ASSERT_TRUE(bridge->Running()) << bridge->output();
  const std::vector<std::string> lines = ReaderLines(*bridge);
  ASSERT_FALSE(lines.empty());
  EXPECT_NE(lines.back().find("readers: none; clients 0;"), std::string::npos) << bridge->output();
  // SIGINT with a client connected: it is told (1001 going away), the bridge exits 0.
  std::unique_ptr<Process> waiting = Process::Start(NodeJudge({"wait", url}));
  ASSERT_TRUE(waiting);
  ASSERT_TRUE(waiting->WaitForLine("judge: waiting", 20)) << waiting->output();
  ASSERT_EQ(bridge->Signal(SIGINT), 0);
  ASSERT_TRUE(bridge->Wait(20));
  EXPECT_EQ(bridge->exit_code(), 0) << bridge->output();
  EXPECT_NE(bridge->output().find("nrmc-bridge: stopped by SIGINT"), std::string::npos) << bridge->output();
  ASSERT_TRUE(waiting->Wait(20));
  EXPECT_EQ(waiting->exit_code(), 0) << waiting->output();
  EXPECT_NE(waiting->output().find("judge: closed by the bridge: 1001 nrmc-bridge stopping"), std::string::npos)
      << waiting->output();
}

}  // namespace
}  // namespace nrmc::itest
