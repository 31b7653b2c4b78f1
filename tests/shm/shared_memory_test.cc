// Images over shared memory (docs/design.md, "Shared memory"), end to end
// through nrmc-launch and the five executables:
// - a lockstep run over shared memory gives the in-process summary digit for
//   digit, as the same run over UDP does, and the image really crossed in
//   shared memory: the tracker's resident pages of the iceoryx data segment
//   (/proc/<pid>/smaps, /dev/shm/<user>) hold at least one image's bytes
//   (over UDP it maps no such segment);
// - a monitor reading the image with --shared-memory reads it from the
//   segment too (so no reader pulls the writer onto UDP);
// - the traps: a node without RouDi fails within seconds naming it; RouDi
//   killed (SIGKILL) or terminated (SIGTERM) mid-run: the launcher names it,
//   the run fails, nothing is left;
//   a RouDi the launcher did not start: named, refused, left running;
//   a reader that never takes: with the launcher's pools it holds chunks but
//   never starves the writer; with a pool one reader's hold too small the
//   loan fails with an error naming the topic (no crash, no hang).
// iceoryx runs one RouDi per machine: these tests hold the CTest resource
// lock "iceoryx" and skip when a RouDi they did not start is running.
// DDS domains 60..69, 56, 57.
#include <pwd.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "in_process.h"
#include "launcher/roudi.h"
#include "process_util.h"
#include "runtime/participant.h"
#include "runtime/topic_table.h"
#include "runtime/types.h"

namespace nrmc::itest {
namespace {

#define SKIP_IF_FOREIGN_ROUDI()                                                                     \
  do {                                                                                              \
    if (runtime::ProbeRouDi().ok()) GTEST_SKIP() << "an iceoryx RouDi this test did not start runs"; \
  } while (0)

// Resident bytes of the iceoryx data segment (/dev/shm/<user>, not
// iceoryx_mgmt) in process `pid`: the pages of chunks it touched.
long SegmentRss(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/smaps");
  const passwd* user = getpwuid(geteuid());  // iceoryx names the data segment after the user
  const std::string segment = std::string("/dev/shm/") + (user != nullptr ? user->pw_name : "root");
  long kb = 0;
  bool in_segment = false;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && std::isxdigit(static_cast<unsigned char>(line[0])) && line.find(" r") != std::string::npos) {
      in_segment = line.size() >= segment.size() && line.compare(line.size() - segment.size(), segment.size(), segment) == 0;
    } else if (in_segment && line.rfind("Rss:", 0) == 0) {
      kb += std::atol(line.c_str() + 4);
    }
  }
  return kb * 1024;
}

pid_t PidOf(const std::vector<std::string>& lines, const std::string& name) {
  for (const Started& s : StartedPids(lines))
    if (s.name == name) return s.pid;
  return -1;
}

// Reads the launcher's lines until `needle` (or EOF/timeout); keeps them all.
bool ReadUntil(Process* p, std::vector<std::string>* lines, const std::string& needle, double timeout_s) {
  const auto start = Clock::now();
  while (SecondsSince(start) < timeout_s) {
    std::optional<std::string> line = p->ReadLine(timeout_s - SecondsSince(start));
    if (!line) return false;
    lines->push_back(*line);
    if (line->find(needle) != std::string::npos) return true;
  }
  return false;
}

std::vector<std::string> LaunchArgv(const std::string& compose, unsigned domain, const std::string& out,
                                    std::vector<std::string> extra) {
  std::vector<std::string> argv = {LaunchBinary(), compose, "--domain", std::to_string(domain), "--out", out,
                                   "--timeout", "150"};
  argv.insert(argv.end(), extra.begin(), extra.end());
  return argv;
}

// Every in-process key is in the summary with the same digits; returns how many.
int ExpectInProcessKeys(const std::string& summary, const std::vector<std::string>& reference, const char* what) {
  const std::vector<std::string> graph = KeyLines(summary);
  for (const std::string& line : reference)
    EXPECT_NE(std::find(graph.begin(), graph.end(), line), graph.end()) << what << ": " << line << " missing in\n"
                                                                        << summary;
  return static_cast<int>(reference.size());
}

TEST(SharedMemoryTest, LockstepGivesTheUdpSummaryDigitForDigitAndTheImageUsesTheSegment) {
  SKIP_IF_FOREIGN_ROUDI();
  const std::string compose = DataFile("lockstep-short.pbtxt");
  const Result<SimulationResult> ref = InProcess(compose);
  ASSERT_TRUE(ref.ok()) << ref.status().ToString();
  const std::vector<std::string> reference = KeyLines(SummaryJson(*ref).ToString());
  ASSERT_GE(reference.size(), 20u);

  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  const LaunchResult udp = Launch(compose, 60, tmp / "udp", 120, {"--quiet"});
  ASSERT_EQ(udp.run.exit_code, 0) << Tail(udp.lines);
  ExpectInProcessKeys(udp.summary, reference, "UDP");

  // Over shared memory, with a monitor reading the image through the segment as well.
  std::string error;
  auto launch = Process::Start(LaunchArgv(compose, 61, tmp / "shm", {"--shared-memory"}), &error);
  ASSERT_NE(launch, nullptr) << error;
  std::vector<std::string> lines;
  ASSERT_TRUE(ReadUntil(launch.get(), &lines, "launcher: learning 50%", 60)) << Tail(lines);
  auto monitor = Process::Start({ComponentBinary("nrmc-monitor"), "hz", "nrmc/camera/image", "--domain", "61", "--shared-memory",
                                 "--duration", "5"},
                                &error);
  ASSERT_NE(monitor, nullptr) << error;
  const pid_t tracker = PidOf(lines, "feature-tracker"), roudi = PidOf(lines, "iox-roudi");
  ASSERT_GT(tracker, 0) << Tail(lines);
  ASSERT_GT(roudi, 0) << Tail(lines);
  EXPECT_LT(FindLine(lines, "started iox-roudi"), FindLine(lines, "started camera-sim")) << Tail(lines);
  // The tracker's now (it has read half the learning's images; the short run may end while the
  // monitor reads), the monitor's after a few seconds of reading.
  const long tracker_rss = SegmentRss(tracker);
  monitor->ReadFor(3.5);
  const long monitor_rss = SegmentRss(monitor->pid());
  ASSERT_TRUE(monitor->Wait(20));
  std::string monitor_out;
  while (std::optional<std::string> line = monitor->ReadLine(0.1)) monitor_out += *line + "\n";
  ASSERT_TRUE(launch->Wait(150));
  while (std::optional<std::string> line = launch->ReadLine(0.1)) lines.push_back(*line);
  ASSERT_EQ(launch->exit_code(), 0) << Tail(lines);
  const std::string summary = ReadFile(tmp / "shm/summary.json");
  const int compared = ExpectInProcessKeys(summary, reference, "shared memory");
  std::printf("[shm] %d keys identical over UDP and shared memory; rho %.11g; tracker %ld B and monitor %ld B of the "
              "segment resident\n",
              compared, ref->ratio, tracker_rss, monitor_rss);
  // The image's bytes were read out of shared memory by the tracker, and by the monitor.
  EXPECT_GE(tracker_rss, nrmc_camera_IMAGE_MAX_PIXELS);
  EXPECT_GE(monitor_rss, nrmc_camera_IMAGE_MAX_PIXELS) << monitor_out;
  EXPECT_EQ(JsonNumber(summary, "twists_received"), JsonNumber(summary, "frames"));
  EXPECT_EQ(JsonNumber(summary, "dropped_samples"), 0.0);
  EXPECT_NE(ReadFile(tmp / "shm/roudi.toml").find("[[segment.mempool]]"), std::string::npos);
  // RouDi stopped after the components; nothing is left.
  EXPECT_GT(FindLine(lines, "iox-roudi exited"), FindLine(lines, "camera-sim exited")) << Tail(lines);
  for (const Started& s : StartedPids(lines)) EXPECT_TRUE(ProcessGone(s.pid)) << s.name << " is left";
}

TEST(SharedMemoryTest, ANodeWithoutRouDiFailsWithinSecondsNamingIt) {
  SKIP_IF_FOREIGN_ROUDI();
  const auto start = Clock::now();
  const RunResult r = RunCommand({ComponentBinary("feature-tracker"), "--domain", "62", "--shared-memory"}, 30);
  const double took = SecondsSince(start);
  EXPECT_FALSE(r.timed_out) << r.output;
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("no iceoryx RouDi answers on /tmp/roudi"), std::string::npos) << r.output;
  std::printf("[shm] feature-tracker without RouDi: exit %d after %.2f s\n", r.exit_code, took);
}

// RouDi ended mid-run by `signo`: the launcher names it, the run fails (no
// recovery: a restarted RouDi leaves the old participants matched but
// silent), nothing is left running and nothing hangs. SIGTERM is the trap
// that makes iceoryx 2.0's RouDi terminate every process registered with it.
void RouDiEndedMidRun(int signo, int domain, const std::string& expected) {
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  std::string error;
  auto launch =
      Process::Start(LaunchArgv(DataFile("lockstep-short.pbtxt"), domain, tmp / "out", {"--shared-memory"}), &error);
  ASSERT_NE(launch, nullptr) << error;
  std::vector<std::string> lines;
  ASSERT_TRUE(ReadUntil(launch.get(), &lines, "launcher: learning 20%", 60)) << Tail(lines);
  const pid_t roudi = PidOf(lines, "iox-roudi");
  ASSERT_GT(roudi, 0) << Tail(lines);
  ASSERT_EQ(kill(roudi, signo), 0);
  const auto ended = Clock::now();
  ASSERT_TRUE(launch->Wait(60)) << "the launcher hangs";
  const double took = SecondsSince(ended);
  while (std::optional<std::string> line = launch->ReadLine(0.1)) lines.push_back(*line);
  EXPECT_EQ(launch->exit_code(), 1) << Tail(lines);
  EXPECT_GE(FindLine(lines, expected), 0) << Tail(lines);
  for (const Started& s : StartedPids(lines)) EXPECT_TRUE(ProcessGone(s.pid)) << s.name << " is left";
  std::printf("[shm] RouDi sent %s: the launcher ended after %.2f s\n", strsignal(signo), took);
}

TEST(SharedMemoryTest, RouDiKilledMidRunFailsTheRunNamingItAndLeavesNothing) {
  SKIP_IF_FOREIGN_ROUDI();
  RouDiEndedMidRun(SIGKILL, 63, "launcher: run failed: iox-roudi killed by signal 9");
}

TEST(SharedMemoryTest, RouDiTerminatedMidRunFailsTheRunNamingItAndLeavesNothing) {
  SKIP_IF_FOREIGN_ROUDI();
  RouDiEndedMidRun(SIGTERM, 66, "launcher: run failed: camera-sim failed: stopped by SIGTERM from iox-roudi (pid");
}

TEST(SharedMemoryTest, ARouDiTheLauncherDidNotStartIsNamedAndLeftAlone) {
  SKIP_IF_FOREIGN_ROUDI();
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  WriteFile(tmp / "roudi.toml", "[general]\nversion = 1\n\n[[segment]]\n\n[[segment.mempool]]\nsize = 1024\ncount = 8\n");
  std::string error;
  auto roudi = Process::Start({"/usr/bin/iox-roudi", "-c", tmp / "roudi.toml"}, &error);
  ASSERT_NE(roudi, nullptr) << error;
  ASSERT_TRUE(roudi->WaitForLine("RouDi is ready for clients", 10));
  for (int i = 0; i < 100 && !runtime::ProbeRouDi().ok(); ++i) usleep(20000);
  const RunResult r = RunCommand(LaunchArgv(DataFile("lockstep-short.pbtxt"), 64, tmp / "out", {"--shared-memory"}), 30);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("an iceoryx RouDi this launcher did not start already runs"), std::string::npos) << r.output;
  EXPECT_FALSE(ProcessGone(roudi->pid())) << "the foreign RouDi was stopped";
  kill(roudi->pid(), SIGTERM);
  EXPECT_TRUE(roudi->Wait(10));
}

// A reader of the image that never takes (the trap "holds chunks until the
// writer's loans fail"), in a process of its own (iceoryx carries samples
// between processes only), and a writer in another that loans and writes
// `writes` images; RouDi with `pools`. The writer's outcome: "ok <n>", or the
// first failure "failed at <i>: <message>"; a writer still blocked after 30 s
// is killed (SIGALRM) and reported as "hung".
std::string WriteBesideANonTakingReader(bool realtime, unsigned domain, const std::vector<launcher::MemPool>& pools,
                                        int writes) {
  TempDir tmp;
  if (!tmp.ok()) return "no temp dir";
  WriteFile(tmp / "roudi.toml", launcher::RouDiConfigToml(pools));
  std::string error;
  auto roudi = Process::Start({"/usr/bin/iox-roudi", "-c", tmp / "roudi.toml"}, &error);
  if (roudi == nullptr) return "iox-roudi: " + error;
  if (!roudi->WaitForLine(launcher::kRouDiReadyLine, 10)) return "iox-roudi not ready";
  runtime::RunQos run;
  run.realtime = realtime;
  int hold[2], told[2], result[2];
  if (pipe(hold) != 0 || pipe(told) != 0 || pipe(result) != 0) return "pipe";
  const pid_t reader = fork();
  if (reader == 0) {  // the reader: matched, then never takes until the writer is done
    for (int fd : {hold[1], told[0], result[0], result[1]}) close(fd);
    runtime::UseSharedMemory();
    {
      auto p = runtime::Participant::Create(domain, "non-taking-reader");
      if (!p.ok()) _exit(3);
      auto r = runtime::MakeReader<nrmc_camera_Image>(*p, runtime::topics::kImage, run);
      if (!r.ok()) _exit(4);
      (void)write(told[1], "r", 1);
      char c;
      (void)read(hold[0], &c, 1);  // EOF when the parent closes its end
    }
    _exit(0);
  }
  const pid_t writer = fork();
  if (writer == 0) {
    for (int fd : {hold[0], hold[1], told[0], told[1], result[0]}) close(fd);
    alarm(30);
    runtime::UseSharedMemory();
    std::string outcome;
    {
      auto p = runtime::Participant::Create(domain, "camera-sim");
      auto w = p.ok() ? runtime::MakeWriter<nrmc_camera_Image>(*p, runtime::topics::kImage, run)
                      : Result<runtime::Writer<nrmc_camera_Image>>(p.status());
      if (!w.ok()) {
        outcome = "no writer: " + w.status().ToString();
      } else {
        for (int i = 0; i < 1000 && w->Matched() == 0; ++i) usleep(10000);
        if (w->Matched() == 0) outcome = "the reader never matched";
        else if (!w->SharedMemory()) outcome = "the writer is not on shared memory";
        for (int i = 0; i < writes && outcome.empty(); ++i) {
          auto img = w->Loan();
          Status st = img.ok() ? Status::Ok() : img.status();
          if (st.ok()) {
            std::memset(*img, 0, sizeof(nrmc_camera_Image));
            (*img)->state.frame = static_cast<uint64_t>(i);
            st = w->Write(**img);
          }
          if (!st.ok()) outcome = "failed at " + std::to_string(i) + ": " + st.ToString();
        }
        if (outcome.empty()) outcome = "ok " + std::to_string(writes);
      }
    }
    (void)write(result[1], outcome.data(), outcome.size());
    _exit(0);
  }
  close(hold[0]);
  close(told[1]);
  close(result[1]);
  char c;
  (void)read(told[0], &c, 1);
  std::string outcome;
  char buf[512];
  for (ssize_t n; (n = read(result[0], buf, sizeof(buf))) > 0;) outcome.append(buf, static_cast<size_t>(n));
  int status = 0;
  waitpid(writer, &status, 0);
  if (WIFSIGNALED(status)) outcome = WTERMSIG(status) == SIGALRM ? "hung" : std::string("writer ") + strsignal(WTERMSIG(status));
  close(hold[1]);  // the reader may go
  waitpid(reader, &status, 0);
  close(told[0]);
  close(result[0]);
  usleep(static_cast<useconds_t>(launcher::kRouDiStopDelayS * 1e6));  // RouDi forgets the processes first
  kill(roudi->pid(), SIGTERM);
  roudi->Wait(10);
  return outcome;
}

// Reliable lockstep and best-effort realtime images: with the launcher's pools a reader that
// never takes cannot starve the writer (it holds at most its history and its iceoryx queue,
// both counted); with room for one reader's history less than it holds, the loan fails
// naming the topic, and nothing crashes or hangs.
TEST(SharedMemoryTest, AReaderThatNeverTakesNeverStarvesTheLaunchersPools) {
  SKIP_IF_FOREIGN_ROUDI();
  for (bool realtime : {false, true}) {
    runtime::RunQos run;
    run.realtime = realtime;
    const std::string outcome = WriteBesideANonTakingReader(realtime, 56, launcher::SharedMemoryPools(run), 2000);
    std::printf("[shm] %s, the launcher's pools, a reader that never takes: %s\n", realtime ? "realtime" : "lockstep",
                outcome.c_str());
    EXPECT_EQ(outcome, "ok 2000") << (realtime ? "realtime" : "lockstep");
  }
}

TEST(SharedMemoryTest, APoolTooSmallForAReaderThatNeverTakesFailsTheLoanNamingTheTopic) {
  SKIP_IF_FOREIGN_ROUDI();
  runtime::RunQos run;  // lockstep: reliable keep-last 16 (the deepest image reader)
  std::vector<launcher::MemPool> pools = launcher::SharedMemoryPools(run);
  ASSERT_FALSE(pools.empty());
  pools.back().count = launcher::kChunksPerWriter + 4;  // the image's: the writer's loans and 4 held samples
  const std::string outcome = WriteBesideANonTakingReader(false, 57, pools, 200);
  std::printf("[shm] lockstep, %u chunks, a reader that never takes: %s\n", pools.back().count, outcome.c_str());
  EXPECT_EQ(outcome.rfind("failed at ", 0), 0u) << outcome;
  EXPECT_NE(outcome.find("dds_loan_sample(nrmc/camera/image)"), std::string::npos) << outcome;
}

TEST(SharedMemoryTest, SharedMemoryWithSecurityIsRefused) {
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  const RunResult r = RunCommand(
      LaunchArgv(DataFile("lockstep-short.pbtxt"), 65, tmp / "out", {"--shared-memory", "--security-dir", tmp / "x"}), 30);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("shared memory and security exclude each other"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace nrmc::itest
