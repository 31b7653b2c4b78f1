// DDS Security end to end (docs/design.md, "Security"): the credentials of
// deploy/security-pki.sh, refused intruders and writers, a read-only
// monitor, encryption on the wire and the launcher's credential check.
// (The secured full run against the in-process driver, digit for digit, is
// a case of tests/integration/graph_test.cc; across namespace hosts, of
// tests/multihost.)
//
// DDS domains (the security tests own 200..209):
//   201 IntruderFromAnotherCaIsRefusedAndItsTwistsNeverReachTheCamera
//   202 AValidIdentityWithoutPublishPermissionCannotCreateATwistWriter
//   203 ReadOnlyMonitorListsTheSecuredGraph
//   204 NoPlaintextMarkerOnTheWireWithSecurity (and 208: the same without)
//   205 BadCredentialsAreNamedBeforeAnythingStarts
//   (200: graph_test's oscillatory_secured; 206, 207: the secured multihost test)
#include <cmath>
#include <regex>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "config/config.h"
#include "core/closed_loop.h"
#include "process_util.h"

namespace nrmc::itest {
namespace {

std::string SecurityTool() { return NRMC_SECURITY_BINARY; }
std::string Probe() { return NRMC_SECURITY_PROBE_BINARY; }

// Credentials from deploy/security-pki.sh into dir (extra: its options).
RunResult MakePki(const std::string& dir, const std::vector<std::string>& extra = {}) {
  std::vector<std::string> argv = {"/bin/bash", SourceDir() + "/deploy/security-pki.sh", dir, "--tool", SecurityTool()};
  argv.insert(argv.end(), extra.begin(), extra.end());
  return RunCommand(argv, 120);
}

// Two PKIs for the whole program: ours (the graph's) and a foreign one (an
// intruder's: the same identity names, another identity CA).
class SecurityTest : public testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir("nrmc-security");
    ours_ = *dir_ / "ours";
    foreign_ = *dir_ / "foreign";
    const RunResult a = MakePki(ours_), b = MakePki(foreign_);
    ASSERT_EQ(a.exit_code, 0) << a.output;
    ASSERT_EQ(b.exit_code, 0) << b.output;
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static TempDir* dir_;
  static std::string ours_, foreign_;
};
TempDir* SecurityTest::dir_ = nullptr;
std::string SecurityTest::ours_, SecurityTest::foreign_;

// How often `marker` occurs in a text (the bytes of a file).
int Occurrences(const std::string& bytes, const std::string& marker) {
  int n = 0;
  for (size_t at = bytes.find(marker); at != std::string::npos; at = bytes.find(marker, at + 1)) ++n;
  return n;
}

std::string TenDigits(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

TEST_F(SecurityTest, PkiWritesEveryIdentityAndTheChecksPass) {
  const RunResult ids = RunCommand({SecurityTool(), "identities"}, 10);
  ASSERT_EQ(ids.exit_code, 0) << ids.output;
  EXPECT_EQ(ids.output,
            "camera-sim\nfeature-tracker\nmanifold-learner\npredictor\nservo-controller\nmonitor\nrecorder\nbridge\n");
  const RunResult check = RunCommand({SecurityTool(), "check", ours_}, 30);
  EXPECT_EQ(check.exit_code, 0) << check.output;
  // The permissions are the topic table's: the servo publishes the twist and
  // its status, camera-sim subscribes to the twist, a tool publishes nothing.
  const std::string servo = ReadFile(ours_ + "/servo-controller.permissions.xml");
  EXPECT_NE(servo.find("<subject_name>/C=EU/O=nrmc/CN=servo-controller</subject_name>"), std::string::npos) << servo;
  EXPECT_NE(servo.find("<publish><topics><topic>nrmc/control/twist</topic><topic>nrmc/system/status</topic></topics>"),
            std::string::npos)
      << servo;
  const std::string camera = ReadFile(ours_ + "/camera-sim.permissions.xml");
  EXPECT_NE(camera.find("<subscribe><topics><topic>nrmc/vision/desired_features</topic>"
                        "<topic>nrmc/model/appearance</topic><topic>nrmc/control/prediction</topic>"
                        "<topic>nrmc/control/twist</topic><topic>nrmc/system/status</topic></topics></subscribe>"),
            std::string::npos)
      << camera;
  for (const char* tool : {"monitor", "recorder", "bridge"}) {
    const std::string p = ReadFile(ours_ + "/" + tool + ".permissions.xml");
    EXPECT_EQ(p.find("<publish>"), std::string::npos) << tool << ": " << p;
    EXPECT_NE(p.find("<topic>nrmc/camera/image</topic>"), std::string::npos) << tool << ": " << p;
  }
}

// An intruder with a complete identity of another CA floods the twist topic
// (the probe answered every frame before security: rho 0.13) during a full
// secured lockstep run: authentication fails, its writer never matches
// camera-sim, and the run's result is the in-process one digit for digit,
// one twist per frame.
TEST_F(SecurityTest, IntruderFromAnotherCaIsRefusedAndItsTwistsNeverReachTheCamera) {
  constexpr unsigned kDomain = 201;
  TempDir tmp;
  const std::string compose = ComposeFile("oscillatory.pbtxt");
  std::string error;
  auto launcher = Process::Start({LaunchBinary(), compose, "--domain", std::to_string(kDomain), "--out", tmp / "out",
                                  "--timeout", "150", "--quiet", "--security-dir", ours_},
                                 &error);
  ASSERT_TRUE(launcher) << error;
  auto intruder = Process::Start({Probe(), "--domain", std::to_string(kDomain), "--security", foreign_, "--identity",
                                  "servo-controller", "--flood-twists", "25"},
                                 &error);
  ASSERT_TRUE(intruder) << error;
  ASSERT_TRUE(launcher->Wait(180)) << Tail(launcher->lines());
  ASSERT_TRUE(intruder->Wait(60)) << intruder->output();
  ASSERT_EQ(launcher->exit_code(), 0) << Tail(launcher->lines());
  EXPECT_EQ(intruder->exit_code(), 0) << intruder->output();
  EXPECT_NE(intruder->output().find(" written, 0 readers matched"), std::string::npos) << intruder->output();

  const std::string summary = ReadFile(tmp / "out/summary.json");
  ASSERT_FALSE(summary.empty()) << Tail(launcher->lines());
  auto compose_config = config::LoadCompose(compose);
  ASSERT_TRUE(compose_config.ok());
  auto sim = config::ToSimulationConfig(*compose_config);
  ASSERT_TRUE(sim.ok());
  auto ref = RunSimulation(*sim);
  ASSERT_TRUE(ref.ok()) << ref.status().ToString();
  const std::optional<double> rho = JsonNumber(summary, "ratio");
  ASSERT_TRUE(rho.has_value()) << summary;
  std::printf("[security] intruder: %s; rho %s (in process %s)\n", intruder->output().c_str(),
              TenDigits(*rho).c_str(), TenDigits(ref->ratio).c_str());
  EXPECT_EQ(TenDigits(*rho), TenDigits(ref->ratio));
  EXPECT_EQ(JsonNumber(summary, "twists_received"), JsonNumber(summary, "frames")) << summary;
  EXPECT_EQ(JsonNumber(summary, "dropped_samples"), 0.0) << summary;
}

// Access control: a valid identity of our CA may create only the writers its
// permissions list. The predictor and the monitor may not write the twist;
// the servo may.
TEST_F(SecurityTest, AValidIdentityWithoutPublishPermissionCannotCreateATwistWriter) {
  const std::string domain = "202";
  for (const char* identity : {"predictor", "monitor"}) {
    const RunResult r =
        RunCommand({Probe(), "--domain", domain, "--security", ours_, "--identity", identity, "--can-write-twist"}, 30);
    EXPECT_EQ(r.exit_code, 3) << identity << ": " << r.output;
    EXPECT_NE(r.output.find("Not Allowed By Security"), std::string::npos) << identity << ": " << r.output;
  }
  const RunResult servo = RunCommand(
      {Probe(), "--domain", domain, "--security", ours_, "--identity", "servo-controller", "--can-write-twist"}, 30);
  EXPECT_EQ(servo.exit_code, 0) << servo.output;
  EXPECT_NE(servo.output.find("writer: created"), std::string::npos) << servo.output;
}

// nrmc-monitor with the read-only "monitor" identity lists the secured
// graph's participants with their status and the topics, and nrmc-record as
// "recorder" records its features; without credentials the monitor sees the
// participants' plain announcements but no status.
TEST_F(SecurityTest, ReadOnlyMonitorListsTheSecuredGraph) {
  constexpr unsigned kDomain = 203;
  TempDir tmp;
  std::string error;
  auto launcher = Process::Start({LaunchBinary(), ComposeFile("oscillatory.pbtxt"), "--domain",
                                  std::to_string(kDomain), "--out", tmp / "out", "--timeout", "150", "--security-dir",
                                  ours_},
                                 &error);
  ASSERT_TRUE(launcher) << error;
  ASSERT_TRUE(launcher->WaitForLine("graph ready", 60)) << Tail(launcher->lines());
  const std::string d = std::to_string(kDomain);
  const std::string monitor = ComponentBinary("nrmc-monitor");
  // All four at once: the lockstep run lasts seconds, and each tool watches for
  // a few; one after another they would see a graph that has already ended.
  // nrmc-record as the read-only "recorder" identity gets the features.
  const std::vector<std::vector<std::string>> argvs = {
      {monitor, "ps", "--domain", d, "--security", ours_, "--wait", "3"},
      {monitor, "topics", "--domain", d, "--security", ours_, "--wait", "3"},
      {monitor, "ps", "--domain", d, "--wait", "3"},
      {NRMC_RECORD_BINARY, "--domain", d, "--security", ours_, "--topic", "nrmc/vision/features", "--duration", "2",
       "--out", tmp / "features.nrec"}};
  std::vector<std::unique_ptr<Process>> tools;
  for (const auto& argv : argvs) {
    tools.push_back(Process::Start(argv, &error));
    ASSERT_TRUE(tools.back()) << error;
  }
  std::vector<RunResult> results(tools.size());
  for (size_t i = 0; i < tools.size(); ++i) {
    for (int waited = 0; waited < 3000 && !tools[i]->Wait(0.01); ++waited) launcher->Pump(0.0);
    results[i].started = true;
    results[i].exit_code = tools[i]->exit_code();
    results[i].output = tools[i]->output();
  }
  const RunResult &ps = results[0], &topics = results[1], &blind = results[2], &record = results[3];
  std::printf("[security] nrmc-monitor ps --security:\n%s\nwithout credentials:\n%s\n", ps.output.c_str(),
              blind.output.c_str());
  EXPECT_EQ(ps.exit_code, 0) << ps.output;
  // Participant announcements (SPDP) are plain by the DDS Security design, so
  // the blind monitor lists the participants, but no status sample reaches it.
  for (const std::string& c : ComponentNames()) {
    const std::regex with_status(c + " +(READY|RUNNING) +[0-9]+ +0 ");
    EXPECT_TRUE(std::regex_search(ps.output, with_status)) << c << " not listed with its status:\n" << ps.output;
    EXPECT_FALSE(std::regex_search(blind.output, with_status)) << c << "'s status without credentials:\n" << blind.output;
  }
  // (The tools running beside it are listed too, without status.)
  for (const std::string& c : ComponentNames())
    EXPECT_TRUE(std::regex_search(blind.output, std::regex(" " + c + " .*\\(no status\\)"))) << c << ":\n" << blind.output;
  EXPECT_EQ(blind.output.find("READY"), std::string::npos) << blind.output;
  EXPECT_EQ(topics.exit_code, 0) << topics.output;
  EXPECT_NE(topics.output.find("nrmc/control/twist"), std::string::npos) << topics.output;
  EXPECT_NE(topics.output.find("nrmc::control::Twist"), std::string::npos) << topics.output;
  EXPECT_EQ(record.exit_code, 0) << record.output;
  EXPECT_TRUE(std::regex_search(record.output, std::regex(": [1-9][0-9]* samples"))) << record.output;
  ASSERT_TRUE(launcher->Wait(180)) << Tail(launcher->lines());
  EXPECT_EQ(launcher->exit_code(), 0) << Tail(launcher->lines());
}

struct Capture {
  int in_pcap = -1;
  std::string receiver, sender, capture;
};
// A sender and a receiver of update requests carrying `marker` (predictor and
// manifold-learner identities when secured) under a tshark capture of the domain on lo.
Capture CaptureMarker(unsigned domain, const std::string& pki, const std::string& pcap, const std::string& marker) {
  Capture c;
  std::string error;
  auto capture = Process::Start({"/bin/bash", SourceDir() + "/deploy/tshark-capture.sh", "--domain",
                                 std::to_string(domain), "--seconds", "8", "--pcap", pcap, "--install"},
                                &error);
  EXPECT_TRUE(capture) << error;
  if (!capture) return c;
  EXPECT_TRUE(capture->WaitForLine("capturing on", 30)) << capture->output();
  auto with = [&](const char* identity) {
    std::vector<std::string> argv = {Probe(), "--domain", std::to_string(domain)};
    if (!pki.empty()) argv.insert(argv.end(), {"--security", pki, "--identity", identity});
    return argv;
  };
  std::vector<std::string> rx = with("manifold-learner"), tx = with("predictor");
  rx.insert(rx.end(), {"--receive-marker", marker, "5"});
  tx.insert(tx.end(), {"--send-marker", marker, "4"});
  auto receiver = Process::Start(rx, &error);
  auto sender = Process::Start(tx, &error);
  EXPECT_TRUE(receiver && sender) << error;
  if (!receiver || !sender) return c;
  EXPECT_TRUE(receiver->Wait(30));
  EXPECT_TRUE(sender->Wait(30));
  EXPECT_TRUE(capture->Wait(30)) << capture->output();
  c.receiver = receiver->output();
  c.sender = sender->output();
  c.capture = capture->output();
  c.in_pcap = Occurrences(ReadFile(pcap), marker);
  return c;
}

// tshark on lo: with security the marker a sample carries is nowhere in the
// capture although the receiver got the samples; the same exchange without
// security shows it in plain text.
TEST_F(SecurityTest, NoPlaintextMarkerOnTheWireWithSecurity) {
  TempDir tmp;
  const std::string marker = "nrmc-plaintext-marker-" + std::to_string(getpid());
  const Capture secured = CaptureMarker(204, ours_, tmp / "secured.pcap", marker);
  const Capture plain = CaptureMarker(208, "", tmp / "plain.pcap", marker);
  std::printf("[security] marker in the capture: %d secured (%s), %d without security (%s)\n", secured.in_pcap,
              secured.receiver.c_str(), plain.in_pcap, plain.receiver.c_str());
  EXPECT_EQ(secured.in_pcap, 0) << secured.capture;
  EXPECT_EQ(secured.receiver.find("marker: 0 received"), std::string::npos) << secured.receiver << secured.sender;
  EXPECT_NE(secured.receiver.find(" received"), std::string::npos) << secured.receiver;
  EXPECT_GT(plain.in_pcap, 0) << plain.capture;
  EXPECT_EQ(plain.receiver.find("marker: 0 received"), std::string::npos) << plain.receiver << plain.sender;
}

// A copy of our credentials with one thing broken: the launcher names the
// file before anything starts and exits 2 (a setup error, docs/design.md
// "Failing fast").
TEST_F(SecurityTest, BadCredentialsAreNamedBeforeAnythingStarts) {
  TempDir tmp;
  const std::string expired = tmp / "expired";
  const RunResult pki = MakePki(expired, {"--not-after", "2020-01-01T00:00:00"});
  ASSERT_EQ(pki.exit_code, 0) << pki.output;
  struct Bad {
    const char* name;
    std::string file, replacement;  // file in the copy replaced by replacement ("" : removed)
    std::string dir;                // the credentials used (default: the copy)
    std::string expect;             // in the error
  };
  const std::vector<Bad> cases = {
      {"missing key", "servo-controller.key.pem", "", "", "servo-controller.key.pem: missing"},
      {"key of another identity", "servo-controller.key.pem", ours_ + "/predictor.key.pem", "",
       "servo-controller.key.pem: does not match the certificate"},
      {"permissions signed by another CA", "servo-controller.permissions.p7s",
       foreign_ + "/servo-controller.permissions.p7s", "",
       "servo-controller.permissions.p7s: not signed by the permissions CA"},
      {"certificate of another CA", "predictor.cert.pem", foreign_ + "/predictor.cert.pem", "",
       "predictor.cert.pem: not signed by the identity CA"},
      {"expired permissions", "", "", expired, "camera-sim.permissions.p7s: permissions expired at 2020-01-01T00:00:00"},
  };
  int i = 0;
  for (const Bad& b : cases) {
    SCOPED_TRACE(b.name);
    std::string dir = b.dir;
    if (dir.empty()) {
      dir = tmp / ("copy" + std::to_string(i++));
      ASSERT_EQ(RunCommand({"/bin/cp", "-r", ours_, dir}, 10).exit_code, 0);
      if (b.replacement.empty()) fs::remove(dir + "/" + b.file);
      else fs::copy_file(b.replacement, dir + "/" + b.file, fs::copy_options::overwrite_existing);
    }
    const LaunchResult r = Launch(ComposeFile("oscillatory.pbtxt"), 205, tmp / "out", 30, {"--security-dir", dir});
    EXPECT_EQ(r.run.exit_code, 2) << r.run.output;
    EXPECT_NE(r.run.output.find(b.expect), std::string::npos) << r.run.output;
    EXPECT_TRUE(StartedPids(r.lines).empty()) << r.run.output;
  }
  // A tool with bad credentials names the file too, exit 2.
  const std::string broken = tmp / "copy0";
  fs::copy_file(ours_ + "/predictor.key.pem", broken + "/monitor.key.pem", fs::copy_options::overwrite_existing);
  const RunResult monitor =
      RunCommand({ComponentBinary("nrmc-monitor"), "ps", "--domain", "205", "--security", broken, "--wait", "0.5"}, 30);
  EXPECT_EQ(monitor.exit_code, 2) << monitor.output;
  EXPECT_NE(monitor.output.find("monitor.key.pem: does not match the certificate"), std::string::npos)
      << monitor.output;
}

}  // namespace
}  // namespace nrmc::itest
