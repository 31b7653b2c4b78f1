// The five-process graph across three "hosts": network namespaces the test
// creates itself with deploy/netns-hosts.sh (each with lo and eth0 =
// 10.213.0.1x/24, joined by veth pairs to a bridge in a namespace of its
// own; nothing is added to the root namespace), driven by
// `nrmc-launch compose/oscillatory.pbtxt --inventory <the script's inventory>`:
// camera-sim on h1, feature-tracker + manifold-learner on h2, predictor +
// servo-controller on h3, every DDS sample between hosts crossing the veths.
//
// What is asserted: the lockstep run reproduces the same graph run on
// loopback digit for digit, rho and every other result in summary.json
// (lockstep is deterministic; tests/integration ties the loopback graph to
// the in-process driver, rho 0.00649914869 for seed 1); every component
// really ran in its host's namespace (/proc/<pid>/ns/net is the namespace's,
// and its environment names that host's generated Cyclone configuration); the image
// stream really crossed the veths (byte counters of the bridge's ports);
// SIGINT to the launcher, and SIGKILL of the launcher, leave no process in
// any namespace. The namespaces are removed at the end of every test, failure
// paths included (RAII; a namespace left after `down` fails the test), and
// namespaces left by a test process that was killed are removed by the next
// run (their tag carries the dead pid).
//
// Needs root (ip netns); skipped with the reason otherwise. CI runs as root.
// DDS domains (one per test; the multi-host tests own 160..169):
//   160 LockstepOscillatoryAcrossThreeHostsMatchesLoopback
//   161 SigintStopsTheComponentsOfEveryHost
//   162 KilledLauncherTakesItsNamespaceChildrenAlong
//   163 the loopback run of LockstepOscillatoryAcrossThreeHostsMatchesLoopback
//   164 CutLinkIsReportedByHostAndDiscoveryRecovers
//   165 TsharkSeesTheTopicNamesOnAHostInterface
// and two of the security tests' range (200..209):
//   206 SecuredLockstepAcrossThreeHostsMatchesLoopback (inventory security: true)
//   207 its unsecured loopback run
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include "process_util.h"

namespace nrmc::itest {
namespace {

constexpr unsigned kDomainLockstep = 160;
constexpr unsigned kDomainSigint = 161;
constexpr unsigned kDomainKill = 162;
constexpr unsigned kDomainLocal = 163;  // the loopback run the lockstep test compares with
constexpr unsigned kDomainCut = 164;
constexpr unsigned kDomainTshark = 165;
constexpr unsigned kDomainSecured = 206;
constexpr unsigned kDomainSecuredLocal = 207;

// The in-process value of record for compose/oscillatory.pbtxt (seed 1, README), for the log.
constexpr double kKnownOscillatoryRho = 0.00649914869;

std::string IpBinary() {
  for (const char* p : {"/usr/sbin/ip", "/sbin/ip", "/usr/bin/ip", "/bin/ip"}) {
    if (access(p, X_OK) == 0) return p;
  }
  return "";
}

// Why these tests cannot run here, or "".
std::string Unsupported() {
  if (geteuid() != 0) return "needs root: it creates network namespaces (ip netns add); CI runs it as root";
  return "";
}

#define NRMC_REQUIRE_NETNS()                                                                    \
  do {                                                                                          \
    const std::string why = Unsupported();                                                      \
    if (!why.empty()) {                                                                         \
      std::printf("[multihost] skipped: %s\n", why.c_str());                                    \
      GTEST_SKIP() << why;                                                                      \
    }                                                                                           \
    ASSERT_FALSE(IpBinary().empty()) << "no ip (iproute2) in /usr/sbin, /sbin, /usr/bin, /bin"; \
  } while (0)

std::string NetnsScript() { return SourceDir() + "/deploy/netns-hosts.sh"; }

// The namespaces under /run/netns.
std::vector<std::string> Namespaces() {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator("/run/netns", ec)) names.push_back(entry.path().filename());
  return names;
}

// Removes the namespaces of earlier runs of this test program that died
// before their cleanup (tag "mh<pid><letter>" with a pid that is gone).
void RemoveStaleHosts() {
  static const std::regex re("^nrmc-(mh([0-9]+)[a-z])-(br|h[0-9]+)$");
  std::set<std::string> stale;
  for (const std::string& ns : Namespaces()) {
    std::smatch m;
    if (!std::regex_match(ns, m, re)) continue;
    const pid_t pid = static_cast<pid_t>(std::stol(m[2].str()));
    if (pid != getpid() && ProcessGone(pid)) stale.insert(m[1].str());
  }
  for (const std::string& tag : stale) {
    std::printf("[multihost] removing namespaces left by a dead run: tag %s\n", tag.c_str());
    RunCommand({"/bin/bash", NetnsScript(), "down", tag}, 60);
  }
}

// N namespace hosts for the lifetime of the object (deploy/netns-hosts.sh up
// in the constructor, down in the destructor, whatever happened between).
class NetnsHosts {
 public:
  NetnsHosts(char letter, int n, const std::string& inventory) : tag_("mh" + std::to_string(getpid()) + letter) {
    RemoveStaleHosts();
    const RunResult r = RunCommand({"/bin/bash", NetnsScript(), "up", tag_, std::to_string(n), inventory}, 60);
    output_ = r.output;
    ok_ = r.exit_code == 0;
  }
  ~NetnsHosts() {
    const RunResult r = RunCommand({"/bin/bash", NetnsScript(), "down", tag_}, 60);
    if (r.exit_code != 0) std::fprintf(stderr, "[multihost] down %s: %s\n", tag_.c_str(), r.output.c_str());
    for (const std::string& ns : Existing()) ADD_FAILURE() << "namespace " << ns << " is left after down";
  }
  NetnsHosts(const NetnsHosts&) = delete;
  NetnsHosts& operator=(const NetnsHosts&) = delete;

  bool ok() const { return ok_; }
  const std::string& output() const { return output_; }
  const std::string& tag() const { return tag_; }
  std::string Host(int i) const { return "nrmc-" + tag_ + "-h" + std::to_string(i); }
  std::string Bridge() const { return "nrmc-" + tag_ + "-br"; }
  // The namespaces of this tag that exist now.
  std::vector<std::string> Existing() const {
    std::vector<std::string> out;
    for (const std::string& ns : Namespaces()) {
      if (ns.rfind("nrmc-" + tag_ + "-", 0) == 0) out.push_back(ns);
    }
    return out;
  }

 private:
  std::string tag_;
  bool ok_ = false;
  std::string output_;
};

// A counter of a device in a namespace (/sys/class/net/<dev>/statistics/<what>).
long long Counter(const std::string& ns, const std::string& dev, const std::string& what) {
  const RunResult r =
      RunCommand({IpBinary(), "netns", "exec", ns, "cat", "/sys/class/net/" + dev + "/statistics/" + what}, 10);
  if (r.exit_code != 0) return -1;
  return std::atoll(r.output.c_str());
}

// The pids of the processes in a namespace (`ip netns pids`).
std::vector<pid_t> PidsIn(const std::string& ns) {
  const RunResult r = RunCommand({IpBinary(), "netns", "pids", ns}, 10);
  std::vector<pid_t> pids;
  std::istringstream in(r.output);
  for (long pid; in >> pid;) pids.push_back(static_cast<pid_t>(pid));
  return pids;
}

bool SameFile(const std::string& a, const std::string& b) {
  struct stat sa {
  }, sb{};
  return stat(a.c_str(), &sa) == 0 && stat(b.c_str(), &sb) == 0 && sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

// Checks a just-started component: once `ip netns exec` and `env` have
// exec'd it (its /proc/<pid>/exe is the component), it runs in the host's
// namespace with the host's Cyclone configuration. Keeps reading the
// launcher's output meanwhile so the launcher never blocks on its pipe.
// With security each process has its own configuration, cyclonedds-<host>-<identity>.xml.
void ExpectInNamespace(Process* launcher, const Started& s, const NetnsHosts& hosts, const std::string& out_dir,
                       bool secured) {
  const std::string host = s.name.substr(0, s.name.find('/'));
  const std::string component = s.name.substr(s.name.find('/') + 1);
  const std::string proc = "/proc/" + std::to_string(s.pid);
  // The exe link changes early in execve, the new environment is readable
  // only once the new stack is set up: wait for both.
  const auto start = Clock::now();
  std::error_code ec;
  auto execd = [&] {
    return fs::read_symlink(proc + "/exe", ec) == fs::path(ComponentBinary(component)) &&
           !ReadFile(proc + "/environ").empty();
  };
  while (!execd() && SecondsSince(start) < 10) launcher->Pump(0.02);
  ASSERT_TRUE(execd()) << s.name << " never exec'd " << ComponentBinary(component);
  const std::string ns = "nrmc-" + hosts.tag() + "-" + host;
  EXPECT_TRUE(SameFile(proc + "/ns/net", "/run/netns/" + ns)) << s.name << " is not in namespace " << ns;
  EXPECT_FALSE(SameFile(proc + "/ns/net", "/proc/self/ns/net")) << s.name << " runs in the test's namespace";
  std::string environ_text = "\n" + ReadFile(proc + "/environ");
  for (char& c : environ_text) c = c == '\0' ? '\n' : c;
  const std::string identity = component == "watch" ? "monitor" : component;
  EXPECT_NE(environ_text.find("\nCYCLONEDDS_URI=file://" + out_dir + "/cyclonedds-" + host +
                              (secured ? "-" + identity : "") + ".xml\n"),
            std::string::npos)
      << s.name << " environment:\n"
      << environ_text;
  EXPECT_NE(environ_text.find("\nNRMC_HOST=" + host + "\n"), std::string::npos)
      << s.name << " environment:\n"
      << environ_text;
}

// Launches with the inventory, checking each component as it starts; reads
// until `stop_at` appears (then returns with the launcher running) or EOF.
struct CheckedRun {
  std::unique_ptr<Process> launcher;
  std::vector<Started> started;   // the components
  std::vector<Started> watchers;  // the launcher's host watchers ("h1/watch": nrmc-monitor watch)
  int checked = 0;
};
CheckedRun StartChecked(const std::string& compose, const std::string& inventory, unsigned domain,
                        const std::string& out, const NetnsHosts& hosts, bool quiet, const std::string& stop_at,
                        double timeout_s, bool secured = false) {
  CheckedRun run;
  std::vector<std::string> argv = {LaunchBinary(),         compose, "--inventory", inventory,   "--domain",
                                   std::to_string(domain), "--out", out,           "--timeout", "240"};
  if (quiet) argv.push_back("--quiet");
  std::string error;
  run.launcher = Process::Start(argv, &error);
  EXPECT_TRUE(run.launcher) << error;
  if (!run.launcher) return run;
  const auto start = Clock::now();
  while (SecondsSince(start) < timeout_s) {
    const std::optional<std::string> line = run.launcher->ReadLine(timeout_s - SecondsSince(start));
    if (!line) break;
    const std::vector<Started> s = StartedPids({*line});
    if (!s.empty()) {
      const bool watcher = s[0].name.size() > 6 && s[0].name.substr(s[0].name.size() - 6) == "/watch";
      (watcher ? run.watchers : run.started).push_back(s[0]);
      ExpectInNamespace(run.launcher.get(), s[0], hosts, out, secured);
      if (!watcher) ++run.checked;
    }
    if (!stop_at.empty() && line->find(stop_at) != std::string::npos) break;
  }
  return run;
}

std::string TenDigits(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

// Every result of a run across hosts as the loopback run's, not only rho
// (timing and latency fields aside), to the digits summary.json keeps.
void ExpectSameResults(const std::string& summary, const std::string& local) {
  for (const char* key : {"frames", "learn_frames", "cancel_frames", "k", "energy_kept", "period_estimated_s",
                          "manifold_fit_rms", "residual_rms_px", "passive_rms_px", "ratio", "ratio_db",
                          "prediction_rms_px", "max_residual_px", "rho_late", "model_version", "model_updates",
                          "twists_received", "frames_without_twist", "frames_dropped", "dropped_samples"}) {
    const std::optional<double> a = JsonNumber(summary, key), b = JsonNumber(local, key);
    if (!b) continue;  // a field this build's camera-sim does not write
    ASSERT_TRUE(a.has_value()) << key << " missing across hosts";
    EXPECT_EQ(TenDigits(*a), TenDigits(*b)) << key;
  }
  EXPECT_EQ(JsonNumber(summary, "frames").value_or(-1), 3000);
  EXPECT_EQ(JsonNumber(summary, "twists_received").value_or(-1), 3000);  // lockstep: one twist per frame
}

TEST(MultihostTest, LockstepOscillatoryAcrossThreeHostsMatchesLoopback) {
  NRMC_REQUIRE_NETNS();
  TempDir tmp("nrmc-multihost");
  ASSERT_TRUE(tmp.ok());
  const std::string inventory = tmp / "inventory.pbtxt";
  NetnsHosts hosts('a', 3, inventory);
  ASSERT_TRUE(hosts.ok()) << hosts.output();
  std::map<std::string, long long> before;
  for (int i = 1; i <= 3; ++i) {
    for (const char* what : {"rx_bytes", "tx_bytes"}) {
      before["veth-h" + std::to_string(i) + what] = Counter(hosts.Bridge(), "veth-h" + std::to_string(i), what);
    }
  }

  const std::string compose = ComposeFile("oscillatory.pbtxt");
  const std::string out = tmp / "out";
  const auto t0 = Clock::now();
  CheckedRun run = StartChecked(compose, inventory, kDomainLockstep, out, hosts, /*quiet=*/false, "", 270);
  ASSERT_TRUE(run.launcher);
  ASSERT_TRUE(run.launcher->Wait(30)) << Tail(run.launcher->lines());
  const double seconds = SecondsSince(t0);
  const std::vector<std::string>& lines = run.launcher->lines();
  std::printf("[multihost] nrmc-launch --inventory (3 namespace hosts): exit %d after %.1f s\n",
              run.launcher->exit_code(), seconds);
  ASSERT_EQ(run.launcher->exit_code(), 0) << Tail(lines);

  // Placement as the script's inventory says, each component checked in its namespace.
  std::map<std::string, std::string> expected = {{"camera-sim", "h1"},
                                                 {"feature-tracker", "h2"},
                                                 {"manifold-learner", "h2"},
                                                 {"predictor", "h3"},
                                                 {"servo-controller", "h3"}};
  ASSERT_EQ(run.started.size(), 5u) << Tail(lines);
  EXPECT_EQ(run.checked, 5);
  // One watcher per host, started before the components; no host was lost in a healthy run.
  ASSERT_EQ(run.watchers.size(), 3u) << Tail(lines);
  for (const Started& w : run.watchers) EXPECT_TRUE(Dead(w.pid)) << w.name << " (pid " << w.pid << ") is left";
  EXPECT_GE(FindLine(lines, "launcher: watching hosts h1, h2, h3"), 0) << Tail(lines);
  EXPECT_LT(FindLine(lines, " is gone"), 0) << Tail(lines);
  EXPECT_LT(FindLine(lines, " unreachable from "), 0) << Tail(lines);
  for (const Started& s : run.started) {
    const std::string component = s.name.substr(s.name.find('/') + 1);
    EXPECT_EQ(s.name, expected[component] + "/" + component);
    EXPECT_TRUE(Dead(s.pid)) << s.name << " (pid " << s.pid << ") is left";
  }
  EXPECT_GE(FindLine(lines, "launcher: host h2 (netns " + hosts.Host(2) +
                                "): 10.213.0.12 on eth0, cyclonedds-h2.xml: feature-tracker, manifold-learner"),
            0)
      << Tail(lines);
  EXPECT_GE(FindLine(lines, "[h1/camera-sim] "), 0) << "output prefix host/component";
  EXPECT_GE(FindLine(lines, "launcher: learning 100%"), 0);
  for (int i = 1; i <= 3; ++i) {
    const std::string xml = ReadFile(out + "/cyclonedds-h" + std::to_string(i) + ".xml");
    EXPECT_NE(xml.find("<NetworkInterface address=\"10.213.0.1" + std::to_string(i) + "\" name=\"eth0\"/>"),
              std::string::npos)
        << xml;
    EXPECT_NE(xml.find("<Domain id=\"160\">"), std::string::npos);
  }

  // The same numbers as the same graph on loopback (lockstep is
  // deterministic), to the digits summary.json keeps: the deployment across
  // hosts changes nothing but the wire. (tests/integration ties the loopback
  // graph to the in-process driver.)
  const std::string summary = ReadFile(out + "/summary.json");
  ASSERT_FALSE(summary.empty()) << "no summary.json in " << out;
  const auto t1 = Clock::now();
  const LaunchResult local = Launch(compose, kDomainLocal, tmp / "local", 240,
                                    {"--quiet", "--cyclone-config", SourceDir() + "/deploy/cyclonedds-loopback.xml"});
  ASSERT_EQ(local.run.exit_code, 0) << Tail(local.lines);
  ASSERT_FALSE(local.summary.empty()) << Tail(local.lines);
  const std::optional<double> rho = JsonNumber(summary, "ratio"), local_rho = JsonNumber(local.summary, "ratio");
  ASSERT_TRUE(rho.has_value() && local_rho.has_value()) << summary << local.summary;
  std::printf("[multihost] rho across hosts %s, on loopback %s (local run %.1f s); in-process value of record %s\n",
              TenDigits(*rho).c_str(), TenDigits(*local_rho).c_str(), SecondsSince(t1),
              TenDigits(kKnownOscillatoryRho).c_str());
  EXPECT_EQ(TenDigits(*rho), TenDigits(*local_rho));
  EXPECT_LE(std::abs(*rho - *local_rho), 1e-9 * *local_rho);
  EXPECT_LT(*rho, 0.05);
  ExpectSameResults(summary, local.summary);

  // The traffic went over the veths: every 307 kB image leaves h1 (the
  // bridge's port veth-h1 receives it) and reaches the tracker on h2 (veth-h2
  // transmits it); h3's predictions and twists leave through veth-h3.
  const long long image_bytes = 3000LL * 640 * 480;
  const auto delta = [&](int i, const char* what) {
    const std::string key = "veth-h" + std::to_string(i) + what;
    return Counter(hosts.Bridge(), "veth-h" + std::to_string(i), what) - before[key];
  };
  const long long h1_out = delta(1, "rx_bytes"), h2_in = delta(2, "tx_bytes"), h3_out = delta(3, "rx_bytes");
  std::printf("[multihost] bytes over the veths: h1 out %.1f MB, h2 in %.1f MB, h3 out %.2f MB\n", h1_out / 1e6,
              h2_in / 1e6, h3_out / 1e6);
  EXPECT_GT(h1_out, image_bytes);
  EXPECT_GT(h2_in, image_bytes);
  // One copy of each image only: the tracker is its one reader across hosts (the launcher's
  // host watchers subscribe to no periodic topic; one that did tripled this).
  EXPECT_LT(h1_out, image_bytes * 3 / 2);
  EXPECT_GT(h3_out, 3000LL * 100);  // at least 100 bytes of twist and prediction per frame
}

// DDS Security across the three namespace hosts (the inventory's
// `security: true`; docs/design.md, "Security"): every process, the host
// watchers included, runs with its own generated configuration and
// credentials, and the run equals the unsecured loopback run digit for digit.
TEST(MultihostTest, SecuredLockstepAcrossThreeHostsMatchesLoopback) {
  NRMC_REQUIRE_NETNS();
  TempDir tmp("nrmc-multihost");
  ASSERT_TRUE(tmp.ok());
  const std::string inventory = tmp / "inventory.pbtxt";
  NetnsHosts hosts('s', 3, inventory);
  ASSERT_TRUE(hosts.ok()) << hosts.output();
  WriteFile(inventory, ReadFile(inventory) + "\nsecurity: true\n");
  const std::string compose = ComposeFile("oscillatory.pbtxt");
  const std::string out = tmp / "out";
  CheckedRun run = StartChecked(compose, inventory, kDomainSecured, out, hosts, /*quiet=*/true, "", 270, true);
  ASSERT_TRUE(run.launcher);
  ASSERT_TRUE(run.launcher->Wait(30)) << Tail(run.launcher->lines());
  const std::vector<std::string>& lines = run.launcher->lines();
  ASSERT_EQ(run.launcher->exit_code(), 0) << Tail(lines);
  EXPECT_EQ(run.checked, 5);
  EXPECT_EQ(run.watchers.size(), 3u) << Tail(lines);
  EXPECT_GE(FindLine(lines, "launcher: security: on, credentials " + out + "/security"), 0) << Tail(lines);
  EXPECT_LT(FindLine(lines, " is gone"), 0) << Tail(lines);
  const std::string xml = ReadFile(out + "/cyclonedds-h3-servo-controller.xml");
  EXPECT_NE(xml.find("<NetworkInterface address=\"10.213.0.13\" name=\"eth0\"/>"), std::string::npos) << xml;
  EXPECT_NE(xml.find("/servo-controller.key.pem</PrivateKey>"), std::string::npos) << xml;
  const std::string summary = ReadFile(out + "/summary.json");
  ASSERT_FALSE(summary.empty()) << "no summary.json in " << out;
  const LaunchResult local = Launch(compose, kDomainSecuredLocal, tmp / "local", 240, {"--quiet"});
  ASSERT_EQ(local.run.exit_code, 0) << Tail(local.lines);
  std::printf("[multihost] secured across hosts rho %s, loopback without security %s\n",
              TenDigits(JsonNumber(summary, "ratio").value_or(-1)).c_str(),
              TenDigits(JsonNumber(local.summary, "ratio").value_or(-1)).c_str());
  ExpectSameResults(summary, local.summary);
}

// Ctrl-C: the launcher SIGTERMs its children, which are the components
// themselves (ip netns exec and env exec), so nothing is left in any host.
TEST(MultihostTest, SigintStopsTheComponentsOfEveryHost) {
  NRMC_REQUIRE_NETNS();
  TempDir tmp("nrmc-multihost");
  ASSERT_TRUE(tmp.ok());
  const std::string inventory = tmp / "inventory.pbtxt";
  NetnsHosts hosts('b', 3, inventory);
  ASSERT_TRUE(hosts.ok()) << hosts.output();
  CheckedRun run = StartChecked(ComposeFile("oscillatory.pbtxt"), inventory, kDomainSigint, tmp / "out", hosts,
                                /*quiet=*/true, "launcher: learning 10%", 90);
  ASSERT_TRUE(run.launcher);
  ASSERT_EQ(run.started.size(), 5u) << Tail(run.launcher->lines());
  // Learning progress means camera-sim's start gate opened across the hosts
  // and frames flow from h1 through h2.
  ASSERT_GE(FindLine(run.launcher->lines(), "launcher: learning 10%"), 0) << Tail(run.launcher->lines());
  ASSERT_EQ(run.launcher->Signal(SIGINT), 0);
  ASSERT_TRUE(run.launcher->Wait(30)) << Tail(run.launcher->lines());
  EXPECT_EQ(run.launcher->exit_code(), 130) << Tail(run.launcher->lines());
  for (const Started& s : run.started) EXPECT_TRUE(Dead(s.pid)) << s.name << " (pid " << s.pid << ") is left";
  for (const Started& w : run.watchers) EXPECT_TRUE(Dead(w.pid)) << w.name << " (pid " << w.pid << ") is left";
  for (int i = 1; i <= 3; ++i) EXPECT_TRUE(PidsIn(hosts.Host(i)).empty()) << hosts.Host(i) << " still has processes";
}

// SIGKILL of the launcher: PR_SET_PDEATHSIG survives both execs, so the
// components in the namespaces get SIGKILL, a stopped one (SIGSTOP) too.
TEST(MultihostTest, KilledLauncherTakesItsNamespaceChildrenAlong) {
  NRMC_REQUIRE_NETNS();
  TempDir tmp("nrmc-multihost");
  ASSERT_TRUE(tmp.ok());
  const std::string inventory = tmp / "inventory.pbtxt";
  NetnsHosts hosts('c', 3, inventory);
  ASSERT_TRUE(hosts.ok()) << hosts.output();
  CheckedRun run = StartChecked(ComposeFile("oscillatory.pbtxt"), inventory, kDomainKill, tmp / "out", hosts,
                                /*quiet=*/true, "launcher: started h3/servo-controller", 60);
  ASSERT_TRUE(run.launcher);
  ASSERT_EQ(run.started.size(), 5u) << Tail(run.launcher->lines());
  const Started& stopped = run.started[1];
  ASSERT_EQ(kill(stopped.pid, SIGSTOP), 0) << stopped.name;  // state T: SIGTERM would wait for a SIGCONT
  ASSERT_EQ(kill(run.launcher->pid(), SIGKILL), 0);  // the launcher only, not its process group
  ASSERT_TRUE(run.launcher->Wait(10));
  const auto start = Clock::now();
  auto all_dead = [&] {
    for (const std::vector<Started>* list : {&run.started, &run.watchers}) {
      for (const Started& s : *list) {
        if (!Dead(s.pid)) return false;
      }
    }
    return true;
  };
  while (!all_dead() && SecondsSince(start) < 15) usleep(50 * 1000);
  std::printf("[multihost] components gone %.2f s after the launcher was killed\n", SecondsSince(start));
  for (const Started& s : run.started) EXPECT_TRUE(Dead(s.pid)) << s.name << " (pid " << s.pid << ") is left";
  for (int i = 1; i <= 3; ++i) EXPECT_TRUE(PidsIn(hosts.Host(i)).empty()) << hosts.Host(i) << " still has processes";
}

// Runs a command to completion while reading the launcher's output (so its
// pipe never fills and it never blocks); at most timeout_s.
RunResult RunBeside(Process* launcher, const std::vector<std::string>& argv, double timeout_s) {
  RunResult r;
  std::string error;
  std::unique_ptr<Process> p = Process::Start(argv, &error);
  if (!p) {
    r.output = error;
    return r;
  }
  r.started = true;
  const auto start = Clock::now();
  while (p->Running() && SecondsSince(start) < timeout_s) {
    launcher->Pump(0.02);
    p->Pump(0.02);
  }
  r.timed_out = p->Running();
  if (r.timed_out) p->KillGroup();
  p->Wait(5);
  r.exit_code = p->exit_code();
  r.seconds = SecondsSince(start);
  r.output = p->output();
  return r;
}

// Reads the launcher's lines until one contains `needle`; the line's index, or -1 (timeout, EOF).
long WaitForLauncherLine(Process* launcher, const std::string& needle, double timeout_s, size_t from) {
  const auto start = Clock::now();
  for (;;) {
    const long at = FindLine(launcher->lines(), needle, from);
    if (at >= 0) return at;
    if (SecondsSince(start) > timeout_s || !launcher->Running()) return FindLine(launcher->lines(), needle, from);
    launcher->Pump(0.05);
  }
}

// `nrmc-monitor ps` run on host h1 (its namespace and Cyclone configuration), as a user would beside a run.
std::vector<std::string> MonitorPsArgv(const NetnsHosts& hosts, const std::string& out, unsigned domain) {
  return {IpBinary(), "netns", "exec", hosts.Host(1), "env", "CYCLONEDDS_URI=file://" + out + "/cyclonedds-h1.xml",
          "NRMC_HOST=h1-probe", ComponentBinary("nrmc-monitor"), "ps", "--domain", std::to_string(domain),
          "--wait", "3"};
}

// The lines of `ps` output that name host h3.
int LinesNaming(const std::string& output, const std::string& word) {
  int n = 0;
  std::istringstream in(output);
  for (std::string line; std::getline(in, line);) n += line.find(word) != std::string::npos;
  return n;
}

// A host's link is cut in the middle of a realtime run (the bridge's port of
// h3, which runs predictor and servo-controller, set down), then restored.
// The launcher's watchers on h1 and h2 both lose h3, so the launcher names it
// ("host h3 is gone"); h3's own watcher loses h1 and h2, which alone condemns
// nobody. nrmc-monitor ps from h1 no longer lists h3's components. The
// camera on h1 gets no fresh twist and stops. When the link returns,
// discovery finds h3 again within the SPDP interval: the launcher says
// "back", ps lists h3 again, twists flow and the camera moves again; the run
// completes. Lease 3 s, SPDP interval 0.5 s (inventory), so the test takes
// seconds, not Cyclone's default 10 s / 30 s.
TEST(MultihostTest, CutLinkIsReportedByHostAndDiscoveryRecovers) {
  NRMC_REQUIRE_NETNS();
  TempDir tmp("nrmc-multihost");
  ASSERT_TRUE(tmp.ok());
  const std::string inventory = tmp / "inventory.pbtxt";
  NetnsHosts hosts('d', 3, inventory);
  ASSERT_TRUE(hosts.ok()) << hosts.output();
  WriteFile(inventory, ReadFile(inventory) + "lease_duration_s: 3\nspdp_interval_s: 0.5\n");
  // The realtime default run with a longer cancelling phase: room for a cut and a recovery.
  std::string compose_text = ReadFile(ComposeFile("oscillatory-realtime.pbtxt"));
  compose_text = std::regex_replace(compose_text, std::regex("cancel_seconds: 20"), "cancel_seconds: 40");
  ASSERT_NE(compose_text.find("cancel_seconds: 40"), std::string::npos);
  const std::string compose = tmp / "cut.pbtxt";
  WriteFile(compose, compose_text);
  const std::string out = tmp / "out";
  CheckedRun run = StartChecked(compose, inventory, kDomainCut, out, hosts, /*quiet=*/false,
                                "[h1/camera-sim] model v1 received", 120);
  ASSERT_TRUE(run.launcher);
  Process* launcher = run.launcher.get();
  ASSERT_GE(FindLine(launcher->lines(), "[h1/camera-sim] model v1 received"), 0) << Tail(launcher->lines());
  ASSERT_EQ(run.watchers.size(), 3u) << Tail(launcher->lines());
  launcher->ReadFor(4);  // cancelling for a few seconds, twists flowing

  const RunResult ps_before = RunBeside(launcher, MonitorPsArgv(hosts, out, kDomainCut), 30);
  std::printf("[multihost] nrmc-monitor ps before the cut (exit %d):\n%s", ps_before.exit_code,
              ps_before.output.c_str());
  EXPECT_EQ(ps_before.exit_code, 0) << ps_before.output;
  EXPECT_GE(LinesNaming(ps_before.output, "h3"), 2) << ps_before.output;  // predictor, servo-controller (+ watcher)
  for (const char* c : {"camera-sim", "feature-tracker", "manifold-learner", "predictor", "servo-controller"})
    EXPECT_NE(ps_before.output.find(c), std::string::npos) << c << " missing:\n" << ps_before.output;

  // Cut h3's link: its port on the bridge goes down (nothing outside the test's namespaces changes).
  const size_t cut_line = launcher->lines().size();
  const auto cut = Clock::now();
  ASSERT_EQ(RunCommand({IpBinary(), "-n", hosts.Bridge(), "link", "set", "veth-h3", "down"}, 10).exit_code, 0);
  const long gone = WaitForLauncherLine(launcher, "launcher: host h3 is gone", 20, cut_line);
  const double detected_s = SecondsSince(cut);
  ASSERT_GE(gone, 0) << Tail(launcher->lines(), 80);
  std::printf("[multihost] link of h3 cut: \"%s\" after %.1f s\n", launcher->lines()[gone].c_str(), detected_s);
  EXPECT_NE(launcher->lines()[gone].find("lost from h1 and h2"), std::string::npos) << launcher->lines()[gone];
  EXPECT_GE(FindLine(launcher->lines(), "launcher: host h3 unreachable from h1 (", cut_line), 0);
  // h3's own view (it lost everybody) does not make h1 or h2 "gone".
  EXPECT_LT(FindLine(launcher->lines(), "launcher: host h1 is gone", cut_line), 0) << Tail(launcher->lines(), 80);
  EXPECT_LT(FindLine(launcher->lines(), "launcher: host h2 is gone", cut_line), 0) << Tail(launcher->lines(), 80);
  // The camera, on h1, stops for want of twists from h3.
  EXPECT_GE(FindLine(launcher->lines(), "[h1/camera-sim] camera-sim: no twist younger than", cut_line), 0)
      << Tail(launcher->lines(), 80);
  const RunResult ps_cut = RunBeside(launcher, MonitorPsArgv(hosts, out, kDomainCut), 30);
  std::printf("[multihost] nrmc-monitor ps during the cut (exit %d):\n%s", ps_cut.exit_code, ps_cut.output.c_str());
  EXPECT_EQ(ps_cut.exit_code, 0) << ps_cut.output;
  EXPECT_EQ(LinesNaming(ps_cut.output, "h3"), 0) << ps_cut.output;
  EXPECT_NE(ps_cut.output.find("camera-sim"), std::string::npos) << ps_cut.output;
  EXPECT_NE(ReadFile(out + "/watch-h1.log").find("nrmc-monitor: host lost: h3"), std::string::npos)
      << ReadFile(out + "/watch-h1.log");

  // The link returns: discovery finds h3 again, twists flow, the camera moves.
  const size_t back_line = launcher->lines().size();
  const auto restored = Clock::now();
  ASSERT_EQ(RunCommand({IpBinary(), "-n", hosts.Bridge(), "link", "set", "veth-h3", "up"}, 10).exit_code, 0);
  const long back = WaitForLauncherLine(launcher, "launcher: host h3 is back", 20, back_line);
  ASSERT_GE(back, 0) << Tail(launcher->lines(), 80);
  std::printf("[multihost] link of h3 restored: \"%s\" after %.1f s\n", launcher->lines()[back].c_str(),
              SecondsSince(restored));
  const long moving = WaitForLauncherLine(launcher, "[h1/camera-sim] camera-sim: twists again", 20, back_line);
  EXPECT_GE(moving, 0) << Tail(launcher->lines(), 80);
  if (moving >= 0) std::printf("[multihost] %s\n", launcher->lines()[moving].c_str());
  const RunResult ps_back = RunBeside(launcher, MonitorPsArgv(hosts, out, kDomainCut), 30);
  std::printf("[multihost] nrmc-monitor ps after the link returned (exit %d):\n%s", ps_back.exit_code,
              ps_back.output.c_str());
  EXPECT_GE(LinesNaming(ps_back.output, "h3"), 2) << ps_back.output;

  // The run goes on to its end.
  ASSERT_TRUE(launcher->Wait(120)) << Tail(launcher->lines(), 80);
  EXPECT_EQ(launcher->exit_code(), 0) << Tail(launcher->lines(), 80);
  const std::string summary = ReadFile(out + "/summary.json");
  const double stops = JsonNumber(summary, "stale_twist_stops").value_or(-1);
  std::printf("[multihost] stale-twist stops %.0f, rho %.4f (a cut run; the test asserts the events, not rho)\n",
              stops, JsonNumber(summary, "ratio").value_or(-1));
  EXPECT_GE(stops, 100 * 2.0) << summary;  // >= 2 s of the ~3+ s cut at 100 Hz
  for (const Started& s : run.started) EXPECT_TRUE(Dead(s.pid)) << s.name << " (pid " << s.pid << ") is left";
  for (const Started& w : run.watchers) EXPECT_TRUE(Dead(w.pid)) << w.name << " (pid " << w.pid << ") is left";
}

// tshark on a namespace host's interface sees the project's discovery
// traffic and topic names. tshark is installed by deploy/tshark-capture.sh
// --install where missing (Debian's package; CI runs as root).
TEST(MultihostTest, TsharkSeesTheTopicNamesOnAHostInterface) {
  NRMC_REQUIRE_NETNS();
  TempDir tmp("nrmc-multihost");
  ASSERT_TRUE(tmp.ok());
  const std::string inventory = tmp / "inventory.pbtxt";
  NetnsHosts hosts('e', 3, inventory);
  ASSERT_TRUE(hosts.ok()) << hosts.output();
  const std::string pcap = tmp / "h2.pcap";
  std::string error;
  // Capture on h2's eth0 (tracker and learner) for the domain's ports.
  std::unique_ptr<Process> capture =
      Process::Start({"/bin/bash", SourceDir() + "/deploy/tshark-capture.sh", "--install", "--netns", hosts.Host(2),
                      "--interface", "eth0", "--domain", std::to_string(kDomainTshark), "--seconds", "20", "--pcap",
                      pcap, "--discovery-only"},
                     &error);
  ASSERT_TRUE(capture) << error;
  // The installation (first time) and tshark's start take a while: wait until it really captures.
  ASSERT_TRUE(capture->WaitForLine("capturing on eth0", 240).has_value()) << capture->output();
  CheckedRun run = StartChecked(ComposeFile("oscillatory.pbtxt"), inventory, kDomainTshark, tmp / "out", hosts,
                                /*quiet=*/true, "launcher: learning 10%", 90);
  ASSERT_TRUE(run.launcher);
  ASSERT_GE(FindLine(run.launcher->lines(), "launcher: learning 10%"), 0) << Tail(run.launcher->lines());
  ASSERT_EQ(run.launcher->Signal(SIGINT), 0);
  ASSERT_TRUE(run.launcher->Wait(30));
  ASSERT_TRUE(capture->Wait(60)) << capture->output();
  std::printf("[multihost] deploy/tshark-capture.sh on h2/eth0:\n%s", capture->output().c_str());
  ASSERT_EQ(capture->exit_code(), 0) << capture->output();
  const std::string text = capture->output();
  EXPECT_NE(text.find("SPDP (participants) "), std::string::npos) << text;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(text, m, std::regex("SPDP \\(participants\\) ([0-9]+), SEDP publications ([0-9]+), "
                                                    "SEDP subscriptions ([0-9]+)")))
      << text;
  EXPECT_GT(std::stol(m[1].str()), 0) << text;
  EXPECT_GT(std::stol(m[2].str()), 0) << text;
  EXPECT_GT(std::stol(m[3].str()), 0) << text;
  // h2 runs the tracker (image, object model in; features out) and the learner (model out; update service).
  for (const char* topic : {"nrmc/camera/image", "nrmc/camera/object_model", "nrmc/vision/features",
                            "nrmc/model/appearance", "nrmc/system/status"}) {
    EXPECT_TRUE(std::regex_search(text, std::regex(std::string("\n  ") + topic + " +nrmc::"))) << topic << "\n" << text;
  }
  EXPECT_TRUE(fs::exists(pcap)) << "the capture is kept with --pcap";
}

}  // namespace
}  // namespace nrmc::itest
