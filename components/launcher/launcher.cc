// nrmc-launch: see launcher.h.
#include "launcher/launcher.h"

#include "runtime/scheduling.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <ifaddrs.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "config/config.h"
#include "launcher/cyclone_config.h"
#include "launcher/host_exec.h"
#include "launcher/host_watch.h"
#include "launcher/inventory.h"
#include "launcher/roudi.h"
#include "launcher/security_setup.h"
#include "launcher/supervisor.h"
#include "runtime/component.h"
#include "runtime/exit_codes.h"

extern char** environ;

namespace nrmc::launcher {
namespace {

namespace fs = std::filesystem;

// A component's scheduling as its node's flags (runtime/scheduling.h).
std::vector<std::string> SchedulingFlags(const config::Scheduling& s) {
  std::vector<std::string> flags;
  if (s.cpus_size() > 0)
    flags.insert(flags.end(), {"--cpus", runtime::FormatCpuList({s.cpus().begin(), s.cpus().end()})});
  if (s.rt_priority() > 0) flags.insert(flags.end(), {"--rt-priority", std::to_string(s.rt_priority())});
  if (s.keep_awake()) flags.push_back("--keep-awake");
  return flags;
}

constexpr const char* kUsage = R"(usage: nrmc-launch COMPOSE.pbtxt [options]

Runs the components of a compose file on this machine (or across the hosts of
--inventory) and prints the run's summary. COMPOSE.pbtxt: a path, else (relative) looked up
in <bin-dir>/../share/nrmc and <share>/compose (installed: /usr/share/nrmc/compose), then in
the source tree of a build: `nrmc-launch oscillatory.pbtxt` runs the default one.
  --inventory FILE       hosts to run on (protobuf text, idl/inventory.proto): each component
                         starts on its host (the compose's component.host, else the inventory's
                         placement or default host) directly, via `ip netns exec` or via ssh,
                         with the host's generated <out>/cyclonedds-<host>.xml; output is
                         prefixed "[host/component]"
  --domain N             DDS domain (0..230); overrides the inventory's and the compose's domain_id
  --out DIR              output directory (out/run-<compose name>-<YYYYmmdd-HHMMSS>):
                         <component>.pbtxt, <component>.log, summary.json, summary.txt
  --bin-dir DIR          where the executables nrmc-<component> are (default: the directory
                         of nrmc-launch itself: build/bin in a build, /usr/bin installed)
  --cyclone-config FILE  Cyclone DDS configuration, exported as CYCLONEDDS_URI (not with --inventory
                         or security)
  --security             DDS Security (as `security: true` in the compose file): credentials generated
                         in <out>/security (deploy/security-pki.sh), checked, each process given its own
  --security-dir DIR     DDS Security with the credentials in DIR (deploy/security-pki.sh DIR)
  --shared-memory        the image over shared memory (as `shared_memory: true`): iox-roudi started
                         first with pools from the topic table (<out>/roudi.toml), stopped last
  --timeout S            fail the run after S seconds (default 0: no timeout)
  --quiet                do not echo the components' output (still in the logs)
  --help                 this text
A restart policy (ON_FAILURE) restarts crashes only: a component that exits 1 (it failed; its
last stderr line is the cause) or 2 ends the run at once, naming the component and the cause.
Exit status: 0 complete, 1 run failed, 2 usage or setup error, 130/143 SIGINT/SIGTERM.
)";

constexpr const char* kEndsRun = "camera-sim";  // or video-source (config::RunSource)

Result<double> ParseSeconds(const std::string& flag, const std::string& v) {
  char* end = nullptr;
  errno = 0;
  const double s = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || errno != 0 || !std::isfinite(s) || s < 0) {
    return Status::InvalidArgument(flag + " needs seconds >= 0, got '" + v + "'");
  }
  return s;
}

Result<unsigned> ParseDomain(const std::string& v) {
  char* end = nullptr;
  errno = 0;
  const long d = std::strtol(v.c_str(), &end, 10);
  if (v.empty() || *end != '\0' || errno != 0 || d < 0 || d > 230) {
    return Status::InvalidArgument("--domain needs an integer in 0..230, got '" + v + "'");
  }
  return static_cast<unsigned>(d);
}

std::string Timestamp() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  localtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y%m%d-%H%M%S", &tm);
  return buf;
}

// A compose name usable in a directory name.
std::string SafeName(std::string name) {
  for (char& c : name) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.')) c = '_';
  }
  return name;
}

Result<std::string> ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::Io("cannot read " + path);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

Status WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  out.close();
  if (!out) return Status::Io("cannot write " + path);
  return Status::Ok();
}

// ON_FAILURE restarts crashes only: a component that exits 1 (it failed and
// said why) or 2 (bad configuration) would fail the same way again, so its
// exit fails the run at once (docs/design.md, "Failing fast").
RestartPolicy ToPolicy(const config::RestartPolicy& p) {
  RestartPolicy policy;
  policy.when = p.when() == config::RestartPolicy::ON_FAILURE ? RestartPolicy::When::kOnFailure
                                                              : RestartPolicy::When::kNever;
  policy.max_restarts = p.max_restarts();
  policy.backoff_s = p.backoff_s();
  policy.final_exit_statuses = {runtime::kExitFailed, runtime::kExitUsage};
  return policy;
}

// A command run to completion before or after the supervised run (scp, ssh mkdir).
struct Step {
  std::string what;  // announced before it runs
  std::vector<std::string> argv;
};

// Everything decided before the run: the children and where the summary goes.
struct Plan {
  std::vector<ChildSpec> children;
  std::string out_dir;
  std::string summary_json;
  std::string summary_txt;
  std::string description;         // one "launcher: ..." line
  std::vector<std::string> hosts;  // multi-host: one "launcher: host ..." line per host used
  std::vector<Step> before;        // multi-host: copies to ssh hosts
  std::vector<Step> after;         // multi-host: camera-sim's summary back from an ssh host
  std::vector<std::string> watched_hosts;  // multi-host: the hosts with an nrmc-monitor watch child
  std::vector<std::string> notes;          // announced before the run
  bool shared_memory = false;              // some host runs a RouDi (a run without summary fails)
};

// nrmc-monitor next to the components (layout.h).
Result<std::string> FindMonitor(const std::string& bin_dir) { return FindExecutable(bin_dir, "monitor"); }

// Runs argv[0] (an absolute path) with stdin from /dev/null and this
// process's stdout/stderr (ssh and scp report their own errors); waits.
Status RunStep(const Step& step) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  std::vector<std::string> args = step.argv;
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) return Status::Io(step.what + ": cannot start " + step.argv[0] + ": " + std::strerror(rc));
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) return Status::Ok();
  return Status::Io(step.what + " failed: " + step.argv[0] + " " + DescribeWaitStatus(status));
}

// True when this machine's interface `name` has the IPv4 address `address`.
bool HasInterfaceAddress(const std::string& name, const std::string& address) {
  ifaddrs* list = nullptr;
  if (getifaddrs(&list) != 0) return true;  // cannot tell: let Cyclone decide
  bool found = false;
  for (const ifaddrs* a = list; a != nullptr && !found; a = a->ifa_next) {
    if (a->ifa_addr == nullptr || a->ifa_addr->sa_family != AF_INET || name != a->ifa_name) continue;
    char text[INET_ADDRSTRLEN] = {};
    inet_ntop(AF_INET, &reinterpret_cast<const sockaddr_in*>(a->ifa_addr)->sin_addr, text, sizeof text);
    found = address == text;
  }
  freeifaddrs(list);
  return found;
}

// Where and how the components of a multi-host run start.
struct HostPlan {
  const deploy::Inventory* inventory = nullptr;  // null: a local run
  std::map<std::string, int> placement;          // component → host index
  std::string ip, ssh, scp;                      // tools, found when a host needs them

  const deploy::Host* HostOf(const std::string& component) const {
    return inventory == nullptr ? nullptr : &inventory->host(placement.at(component));
  }
};

// Checks that the hosts the enabled components use can be reached from here
// and finds the tools they need.
Status PrepareHosts(const std::vector<std::string>& components, HostPlan* hp) {
  for (const std::string& name : components) {
    const deploy::Host& host = *hp->HostOf(name);
    if (!host.netns().empty()) {
      if (hp->ip.empty()) {
        NRMC_ASSIGN_OR_RETURN(hp->ip, FindTool("ip"));
      }
      std::error_code ec;
      if (!fs::exists("/run/netns/" + host.netns(), ec))
        return Status::NotFound("host " + host.name() + ": no network namespace " + host.netns() +
                                " (create namespace hosts with: bash deploy/netns-hosts.sh up TAG N)");
      if (geteuid() != 0)
        return Status::FailedPrecondition("host " + host.name() + ": netns hosts need root (ip netns exec)");
    }
    if (!host.ssh().empty() && hp->ssh.empty()) {
      NRMC_ASSIGN_OR_RETURN(hp->ssh, FindTool("ssh"));
      NRMC_ASSIGN_OR_RETURN(hp->scp, FindTool("scp"));
    }
    if (IsLocalHost(host) && !HasInterfaceAddress(host.interface(), host.address())) {
      // Cyclone would refuse it too, but only once the component runs.
      return Status::NotFound("host " + host.name() + " runs on this machine, which has no interface " +
                              host.interface() + " with address " + host.address() + " (see: ip -br addr)");
    }
  }
  return Status::Ok();
}

// "netns nrmc-t-h1", "ssh user@m2" or "this machine".
std::string HostKind(const deploy::Host& host) {
  if (!host.netns().empty()) return "netns " + host.netns();
  if (!host.ssh().empty()) return "ssh " + host.ssh();
  return "this machine";
}

// An ssh host's directory for the run's files.
std::string RemoteDir(const deploy::Host& host, const fs::path& out) {
  return host.has_work_dir() ? host.work_dir() : "/tmp/nrmc-" + SafeName(out.filename().string());
}

// Makes `spec` run `argv` on `host` (see host_exec.h): directly with the host's Cyclone
// configuration and name in its environment, through `ip netns exec`, or over ssh
// (`remote_argv`, with the paths of the files copied there).
// `config_name`: its Cyclone configuration in <out> (the host's, or with security the process's own).
void OnHost(const HostPlan& hosts, const deploy::Host& host, const fs::path& out, const std::string& config_name,
            const std::vector<std::string>& argv, const std::vector<std::string>& remote_argv, ChildSpec* spec) {
  const std::string xml = (out / config_name).string();
  if (!host.netns().empty()) {
    spec->argv = NetnsArgv(hosts.ip, host.netns(), HostEnv(FileUri(xml), host.name()), argv);
  } else if (!host.ssh().empty()) {
    spec->argv = SshArgv(hosts.ssh, host.ssh(),
                         HostEnv(FileUri(RemoteDir(host, out) + "/" + config_name), host.name()),
                         remote_argv);
  } else {
    spec->argv = argv;
    spec->env = {{"CYCLONEDDS_URI", FileUri(xml)}, {"NRMC_HOST", host.name()}};
  }
}

Result<Plan> MakePlan(const LaunchOptions& options, const config::Compose& loaded) {
  config::Compose compose = loaded;
  Plan plan;
  std::error_code ec;
  NRMC_ASSIGN_OR_RETURN(const std::string bin_dir, ExecutablesDir(options.bin_dir));
  HostPlan hosts;
  std::optional<deploy::Inventory> inventory;
  if (!options.inventory_path.empty()) {
    if (!options.cyclone_config.empty())
      return Status::InvalidArgument("--cyclone-config and --inventory exclude each other (the inventory generates "
                                     "each host's Cyclone configuration)");
    NRMC_ASSIGN_OR_RETURN(inventory, LoadInventory(options.inventory_path));
    hosts.inventory = &*inventory;
    const Result<std::string> text = ReadText(options.compose_path);  // for the lines of placement errors
    NRMC_ASSIGN_OR_RETURN(hosts.placement,
                          PlaceComponents(*inventory, compose, text.ok() ? *text : "", options.compose_path));
  }
  std::vector<std::pair<std::string, std::string>> env;
  if (!options.cyclone_config.empty()) {
    const fs::path cfg = fs::absolute(options.cyclone_config, ec);
    if (ec || !fs::is_regular_file(cfg, ec)) {
      return Status::NotFound("--cyclone-config: no such file " + options.cyclone_config);
    }
    env.emplace_back("CYCLONEDDS_URI", "file://" + cfg.lexically_normal().string());
  }
  const unsigned domain = options.domain                              ? *options.domain
                          : inventory && inventory->has_domain_id() ? inventory->domain_id()
                                                                    : compose.domain_id();
  std::vector<std::pair<config::Component, std::string>> enabled;  // with its executable (on its host)
  std::vector<std::string> enabled_names;
  for (const config::Component& component : compose.component()) {
    if (!component.enabled()) continue;
    const deploy::Host* host = hosts.HostOf(component.name());
    std::string exe;
    if (host != nullptr && !host->ssh().empty()) {
      exe = host->bin_dir() + "/" + ExecutableName(component.name());  // on that host: cannot be checked from here
    } else {
      NRMC_ASSIGN_OR_RETURN(exe, FindExecutable(host != nullptr && host->has_bin_dir() ? host->bin_dir() : bin_dir,
                                                component.name()));
    }
    enabled.emplace_back(component, std::move(exe));
    enabled_names.push_back(component.name());
  }
  if (enabled.empty()) return Status::InvalidArgument(options.compose_path + ": no enabled component");
  if (inventory) NRMC_RETURN_IF_ERROR(PrepareHosts(enabled_names, &hosts));

  const std::string name = compose.name().empty() ? fs::path(options.compose_path).stem().string() : compose.name();
  const fs::path out_arg =
      options.out_dir.empty() ? fs::path("out") / ("run-" + SafeName(name) + "-" + Timestamp()) : fs::path(options.out_dir);
  const fs::path out = fs::absolute(out_arg, ec).lexically_normal();
  if (ec) return Status::Io("bad output directory " + out_arg.string() + ": " + ec.message());
  fs::create_directories(out, ec);
  if (ec) return Status::Io("cannot create output directory " + out.string() + ": " + ec.message());
  plan.out_dir = out.string();
  plan.summary_json = (out / "summary.json").string();
  plan.summary_txt = (out / "summary.txt").string();
  compose.mutable_camera_sim()->set_summary_path(plan.summary_json);
  compose.mutable_video_source()->set_summary_path(plan.summary_json);
  // camera_sim.frame_trace_path: a relative path is in the output directory.
  const std::string trace = compose.camera_sim().frame_trace_path();
  const bool trace_relative = !trace.empty() && fs::path(trace).is_relative();
  if (trace_relative) compose.mutable_camera_sim()->set_frame_trace_path((out / trace).string());
  // The learner's model store lives with the run: a restarted learner re-publishes from it.
  if (compose.manifold_learner().store_dir().empty())
    compose.mutable_manifold_learner()->set_store_dir((out / "models").string());
  if (const deploy::Host* sim = inventory ? hosts.HostOf(kEndsRun) : nullptr; sim != nullptr && !sim->ssh().empty()) {
    // camera-sim writes its summary there; it is fetched after the run.
    const std::string remote = RemoteDir(*sim, out);
    compose.mutable_camera_sim()->set_summary_path(remote + "/summary.json");
    std::vector<std::string> files = {"summary.json", "summary.txt"};
    if (trace_relative) {
      compose.mutable_camera_sim()->set_frame_trace_path(remote + "/" + trace);
      files.push_back(trace);
    }
    for (const std::string& file : files) {
      plan.after.push_back({"fetching " + file + " from " + sim->ssh(),
                            ScpFromArgv(hosts.scp, sim->ssh(), remote + "/" + file, (out / file).string())});
    }
  }
  if (inventory) {
    for (int i = 0; i < inventory->host_size(); ++i) {
      const deploy::Host& host = inventory->host(i);
      NRMC_RETURN_IF_ERROR(
          WriteText((out / CycloneConfigFileName(host)).string(), CycloneConfigXml(*inventory, i, domain)));
    }
  }

  // DDS Security (docs/design.md, "Security"): the credentials checked for every process before any starts.
  std::string security_dir;
  const bool secured = SecurityWanted(options.security, options.security_dir, compose, inventory ? &*inventory : nullptr);
  if (secured) {
    bool shm = options.shared_memory || compose.shared_memory();
    for (int i = 0; inventory && i < inventory->host_size(); ++i) shm = shm || inventory->host(i).shared_memory();
    if (shm)
      return Status::InvalidArgument("shared memory and security exclude each other: Cyclone 0.10.2's iceoryx path "
                                     "bypasses DDS Security (docs/design.md, \"Security\"); turn one of them off");
    if (!options.cyclone_config.empty())
      return Status::InvalidArgument("--cyclone-config and security exclude each other (each secured process gets "
                                     "its own generated configuration)");
    security_dir = !options.security_dir.empty() ? options.security_dir : compose.security_dir();
    if (security_dir.empty()) {
      security_dir = (out / "security").string();
      NRMC_ASSIGN_OR_RETURN(std::vector<std::string> argv, GenerateCredentialsArgv(bin_dir, security_dir));
      NRMC_RETURN_IF_ERROR(RunStep({"generating the run's credentials", std::move(argv)}));
    }
    security_dir = fs::absolute(security_dir, ec).lexically_normal().string();
    std::vector<std::string> identities = enabled_names;
    if (inventory && inventory->watch_hosts()) identities.push_back("monitor");  // the host watchers
    NRMC_RETURN_IF_ERROR(CheckRunCredentials(security_dir, identities));
    plan.notes.push_back("security: on, credentials " + security_dir);
  }
  // The configuration a process uses in <out>: its host's, or with security its own (its host's, a
  // local run's loopback, with its <Security>; an ssh host's paths are its copies').
  auto config_for = [&](const deploy::Host* host, int index, const std::string& identity) -> Result<std::string> {
    if (!secured) return host ? CycloneConfigFileName(*host) : std::string();
    const std::string dir = host && !host->ssh().empty() ? RemoteDir(*host, out) : security_dir;
    const std::string file = SecuredConfigFileName(host ? host->name() : "local", identity);
    const std::string xml = CycloneConfigXml(host ? *inventory : LoopbackInventory(), index, domain);
    NRMC_RETURN_IF_ERROR(WriteText((out / file).string(), security::WithSecurity(xml, security::FilesFor(dir, identity))));
    return file;
  };
  auto add_file = [](std::vector<std::string>* files, const std::string& f) {
    if (std::find(files->begin(), files->end(), f) == files->end()) files->push_back(f);
  };

  // Shared memory (docs/design.md, "Shared memory"): which hosts, then one RouDi on this machine, first.
  const bool shm_everywhere = options.shared_memory || compose.shared_memory();
  auto shm_on = [&](const deploy::Host* host) { return shm_everywhere || (host != nullptr && host->shared_memory()); };
  bool any_shm = inventory ? false : shm_everywhere;
  for (const auto& [component, exe] : enabled) {
    const deploy::Host* host = hosts.HostOf(component.name());
    if (!shm_on(host)) continue;
    any_shm = true;
    if (host != nullptr && !IsLocalHost(*host))
      return Status::InvalidArgument("shared memory: host " + host->name() + " (" + HostKind(*host) +
                                     ") runs " + component.name() +
                                     ": shared memory is only for hosts on this machine without a namespace for now");
  }
  if (any_shm) {
    NRMC_RETURN_IF_ERROR(CheckNoForeignRouDi());
    const std::vector<MemPool> pools = SharedMemoryPools(runtime::RunQosOf(compose.run()));
    const std::string toml = (out / "roudi.toml").string();
    NRMC_RETURN_IF_ERROR(WriteText(toml, RouDiConfigToml(pools)));
    ChildSpec roudi;
    roudi.name = "iox-roudi";
    NRMC_ASSIGN_OR_RETURN(roudi.argv, RouDiArgv(toml));
    roudi.service = true;
    roudi.ready_line = kRouDiReadyLine;
    roudi.ready_timeout_s = kRouDiReadyTimeoutS;
    roudi.stop_delay_s = kRouDiStopDelayS;
    plan.children.push_back(std::move(roudi));
    plan.shared_memory = true;
    plan.notes.push_back("shared memory: on (the image over iceoryx), iox-roudi with " +
                         std::to_string(PoolBytes(pools) >> 20) + " MiB of pools, " + toml);
  }

  std::string names, commands;
  std::map<int, std::vector<std::string>> host_files, host_components;  // multi-host: per host index
  for (const auto& [component, exe] : enabled) {
    NRMC_ASSIGN_OR_RETURN(const std::string text, config::ComponentConfigText(compose, component.name()));
    const std::string config_path = (out / (component.name() + ".pbtxt")).string();
    NRMC_RETURN_IF_ERROR(WriteText(config_path, text));
    ChildSpec spec;
    spec.name = component.name();
    spec.argv = ComponentArgv(exe, config_path, domain);
    const std::vector<std::string> scheduling = SchedulingFlags(component.scheduling());
    spec.argv.insert(spec.argv.end(), scheduling.begin(), scheduling.end());
    spec.env = env;
    const deploy::Host* host = hosts.HostOf(component.name());
    if (shm_on(host)) spec.argv.push_back("--shared-memory");
    NRMC_ASSIGN_OR_RETURN(const std::string dds_config,
                          config_for(host, host ? hosts.placement.at(component.name()) : 0, component.name()));
    if (host == nullptr && secured) spec.env = {{"CYCLONEDDS_URI", FileUri((out / dds_config).string())}};
    if (host != nullptr) {
      const int index = hosts.placement.at(component.name());
      spec.label = host->name() + "/" + component.name();
      std::vector<std::string> remote_argv =
          ComponentArgv(exe, RemoteDir(*host, out) + "/" + component.name() + ".pbtxt", domain);
      remote_argv.insert(remote_argv.end(), scheduling.begin(), scheduling.end());
      OnHost(hosts, *host, out, dds_config, spec.argv, remote_argv, &spec);
      if (!host->ssh().empty()) {
        add_file(&host_files[index], (out / dds_config).string());
        if (secured)
          for (const std::string& f : CredentialFileList(security::FilesFor(security_dir, component.name())))
            add_file(&host_files[index], f);
        host_files[index].push_back(config_path);
      }
      host_components[index].push_back(component.name());
    }
    for (const auto& [key, value] : spec.env) commands += ShellQuote(key + "=" + value) + " ";
    commands += ShellJoin(spec.argv) + "\n";
    spec.restart = ToPolicy(component.restart());
    spec.start_delay_s = component.start_delay_s();
    spec.ends_run = component.name() == config::RunSource(compose);
    names += (names.empty() ? "" : ", ") + (spec.label.empty() ? spec.name : spec.label);
    plan.children.push_back(std::move(spec));
  }
  plan.description = "compose " + name + ": " + names + "; domain " + std::to_string(domain) + "; output " +
                     plan.out_dir;
  if (inventory && inventory->watch_hosts() && host_components.size() >= 2) {
    // One watcher per host that runs components, started before them (they see every participant join).
    std::vector<ChildSpec> watchers;
    std::vector<std::string> missing;
    std::string watch_commands;
    for (const auto& [index, components] : host_components) {
      const deploy::Host& host = inventory->host(index);
      std::string exe;
      if (!host.ssh().empty()) {
        exe = host.bin_dir() + "/nrmc-monitor";
      } else {
        const Result<std::string> found = FindMonitor(host.has_bin_dir() ? host.bin_dir() : bin_dir);
        if (!found.ok()) {
          missing.push_back(host.name() + ": " + found.status().message());
          continue;
        }
        exe = *found;
      }
      ChildSpec w;
      w.name = "watch-" + host.name();
      w.label = host.name() + "/watch";
      w.auxiliary = true;
      w.echo = false;  // its lines become "launcher: host ..." lines; all of them are in <out>/watch-<host>.log
      // Host liveness only: a watcher subscribing to the periodic topics (for deadlines) would pull
      // one more copy of every 307 kB image onto the wire per host.
      const std::vector<std::string> argv = {exe, "watch", "--domain", std::to_string(domain), "--deadline-topics",
                                             "none"};
      NRMC_ASSIGN_OR_RETURN(const std::string dds_config, config_for(&host, index, "monitor"));
      OnHost(hosts, host, out, dds_config, argv, argv, &w);
      if (secured && !host.ssh().empty()) {
        add_file(&host_files[index], (out / dds_config).string());
        for (const std::string& f : CredentialFileList(security::FilesFor(security_dir, "monitor")))
          add_file(&host_files[index], f);
      }
      for (const auto& [key, value] : w.env) watch_commands += ShellQuote(key + "=" + value) + " ";
      watch_commands += ShellJoin(w.argv) + "\n";
      plan.watched_hosts.push_back(host.name());
      watchers.push_back(std::move(w));
    }
    if (!missing.empty()) {
      std::string list;
      for (const std::string& m : missing) list += (list.empty() ? "" : "; ") + m;
      plan.notes.push_back("no host watch (" + list + "): a lost host shows only as its components' silence");
      watchers.clear();
      plan.watched_hosts.clear();
    } else {
      commands += watch_commands;
    }
    plan.children.insert(plan.children.begin(), std::make_move_iterator(watchers.begin()),
                         std::make_move_iterator(watchers.end()));
  }
  if (inventory) {
    NRMC_RETURN_IF_ERROR(WriteText((out / "commands.txt").string(), commands));
    plan.description += "; inventory " + options.inventory_path + " (" + std::to_string(inventory->host_size()) +
                        (inventory->host_size() == 1 ? " host)" : " hosts)");
    for (const auto& [index, components] : host_components) {
      const deploy::Host& host = inventory->host(index);
      std::string list;
      for (const std::string& c : components) list += (list.empty() ? "" : ", ") + c;
      plan.hosts.push_back("host " + host.name() + " (" + HostKind(host) + "): " + host.address() + " on " +
                           host.interface() + ", " + CycloneConfigFileName(host) + ": " + list);
    }
    for (const auto& [index, files] : host_files) {
      const deploy::Host& host = inventory->host(index);
      const std::string remote = RemoteDir(host, out);
      plan.before.push_back({"creating " + host.ssh() + ":" + remote, SshMkdirArgv(hosts.ssh, host.ssh(), remote)});
      plan.before.push_back({"copying " + std::to_string(files.size()) + " files to " + host.ssh() + ":" + remote,
                             ScpToArgv(hosts.scp, files, host.ssh(), remote)});
    }
  }
  return plan;
}

// Turns manifold-learner's progress lines into "launcher: learning NN%" (on change).
class ProgressWatcher {
 public:
  explicit ProgressWatcher(FILE* out) : out_(out) {}
  void OnLine(const std::string& name, const std::string& line) {
    if (name != "manifold-learner") return;
    const std::optional<int> percent = ParseLearningProgress(line);
    if (!percent || *percent == last_) return;
    last_ = *percent;
    std::fprintf(out_, "launcher: learning %d%%\n", *percent);
    std::fflush(out_);
  }

 private:
  FILE* out_;
  int last_ = -1;
};

}  // namespace

const char* LaunchUsage() { return kUsage; }

Result<LaunchOptions> ParseLaunchArgs(const std::vector<std::string>& args) {
  LaunchOptions o;
  for (size_t i = 0; i < args.size(); ++i) {
    std::string flag = args[i];
    std::optional<std::string> value;
    if (flag.rfind("--", 0) == 0 && flag.find('=') != std::string::npos) {
      value = flag.substr(flag.find('=') + 1);
      flag = flag.substr(0, flag.find('='));
    }
    auto take = [&]() -> Result<std::string> {
      if (value) return *value;
      if (i + 1 >= args.size()) return Status::InvalidArgument(flag + " needs a value");
      return args[++i];
    };
    if (flag == "--help" || flag == "-h") {
      o.help = true;
    } else if (flag == "--quiet") {
      o.quiet = true;
    } else if (flag == "--security") {
      o.security = true;
    } else if (flag == "--shared-memory") {
      o.shared_memory = true;
    } else if (flag == "--domain") {
      NRMC_ASSIGN_OR_RETURN(const std::string v, take());
      NRMC_ASSIGN_OR_RETURN(o.domain, ParseDomain(v));
    } else if (flag == "--timeout") {
      NRMC_ASSIGN_OR_RETURN(const std::string v, take());
      NRMC_ASSIGN_OR_RETURN(o.timeout_s, ParseSeconds(flag, v));
    } else if (flag == "--out" || flag == "--bin-dir" || flag == "--cyclone-config" || flag == "--inventory" ||
               flag == "--security-dir") {
      NRMC_ASSIGN_OR_RETURN(std::string v, take());
      if (v.empty()) return Status::InvalidArgument(flag + " needs a non-empty value");
      (flag == "--out"              ? o.out_dir
       : flag == "--bin-dir"        ? o.bin_dir
       : flag == "--cyclone-config" ? o.cyclone_config
       : flag == "--inventory"      ? o.inventory_path
                                    : o.security_dir) = std::move(v);
    } else if (flag.size() > 1 && flag[0] == '-') {
      return Status::InvalidArgument("unknown option '" + args[i] + "'");
    } else if (o.compose_path.empty()) {
      o.compose_path = flag;
    } else {
      return Status::InvalidArgument("one compose file expected, got '" + o.compose_path + "' and '" + flag + "'");
    }
  }
  if (o.compose_path.empty() && !o.help) return Status::InvalidArgument("no compose file given");
  return o;
}

std::optional<int> ParseLearningProgress(const std::string& line) {
  const size_t at = line.find("progress=");
  if (at == std::string::npos) return std::nullopt;
  const char* begin = line.c_str() + at + std::strlen("progress=");
  char* end = nullptr;
  const double v = std::strtod(begin, &end);
  if (end == begin || !std::isfinite(v) || v < 0 || v > 1) return std::nullopt;
  return static_cast<int>(std::floor(v * 100 + 1e-9));
}

int RunLaunch(const LaunchOptions& given) {
  // The compose file as given, else in the share directory (layout.h).
  LaunchOptions options = given;
  const Result<std::string> bin_dir = ExecutablesDir(given.bin_dir);
  const Result<std::string> compose_path =
      bin_dir.ok() ? FindComposeFile(given.compose_path, *bin_dir) : Result<std::string>(bin_dir.status());
  if (!compose_path.ok()) {
    std::fprintf(stderr, "nrmc-launch: %s\n", compose_path.status().message().c_str());
    return 2;
  }
  options.compose_path = *compose_path;
  options.bin_dir = *bin_dir;
  const Result<config::Compose> compose = config::LoadCompose(options.compose_path);
  if (!compose.ok()) {
    std::fprintf(stderr, "nrmc-launch: %s\n", compose.status().message().c_str());
    return 2;
  }
  const Result<Plan> plan = MakePlan(options, *compose);
  if (!plan.ok()) {
    std::fprintf(stderr, "nrmc-launch: %s\n", plan.status().message().c_str());
    return 2;
  }
  SupervisorOptions sup_options;
  sup_options.out = stdout;
  sup_options.echo_child_output = !options.quiet;
  sup_options.log_dir = plan->out_dir;
  sup_options.timeout_s = options.timeout_s;
  ProgressWatcher progress(stdout);
  HostWatch host_watch(plan->watched_hosts);
  bool stopping = false;  // from then on components leave on purpose: hosts "lost" then are no news
  sup_options.on_stopping = [&stopping] { stopping = true; };
  sup_options.on_line = [&](const std::string& name, const std::string& line) {
    progress.OnLine(name, line);
    if (stopping || name.rfind("watch-", 0) != 0) return;
    for (const std::string& message : host_watch.OnLine(name.substr(std::strlen("watch-")), line)) {
      std::fprintf(stdout, "launcher: %s\n", message.c_str());  // as ProgressWatcher's lines
      std::fflush(stdout);
    }
  };
  Supervisor supervisor(sup_options);
  for (const ChildSpec& spec : plan->children) {
    const Status st = supervisor.Add(spec);
    if (!st.ok()) {
      std::fprintf(stderr, "nrmc-launch: %s\n", st.message().c_str());
      return 2;
    }
  }
  supervisor.Announce(plan->description);
  for (const std::string& line : plan->hosts) supervisor.Announce(line);
  if (!plan->watched_hosts.empty()) {
    std::string list;
    for (const std::string& h : plan->watched_hosts) list += (list.empty() ? "" : ", ") + h;
    supervisor.Announce("watching hosts " + list + " (nrmc-monitor watch; logs watch-<host>.log)");
  }
  for (const std::string& note : plan->notes) supervisor.Announce(note);
  // A run that will fail is still run (the user may want to see it fail), but said so first.
  for (const std::string& warning : config::ComposeWarnings(*compose)) supervisor.Announce("warning: " + warning);
  for (const Step& step : plan->before) {
    supervisor.Announce(step.what);
    if (const Status st = RunStep(step); !st.ok()) {
      std::fprintf(stderr, "nrmc-launch: %s\n", st.message().c_str());
      return 2;
    }
  }
  const Status result = supervisor.Run();
  if (result.ok()) {
    for (const Step& step : plan->after) {
      supervisor.Announce(step.what);
      if (const Status st = RunStep(step); !st.ok()) supervisor.Announce(st.message());
    }
  }
  if (!result.ok()) {
    supervisor.Announce("logs in " + plan->out_dir);
    supervisor.Announce("run failed: " + result.message());
    if (supervisor.interrupted_by() == SIGINT) return 130;
    if (supervisor.interrupted_by() == SIGTERM) return 143;
    return 1;
  }
  std::error_code ec;
  if (fs::exists(plan->summary_txt, ec)) {
    const Result<std::string> text = ReadText(plan->summary_txt);
    if (text.ok()) {
      std::fputs(text->c_str(), stdout);
      if (!text->empty() && text->back() != '\n') std::fputc('\n', stdout);
    }
  }
  if (fs::exists(plan->summary_json, ec)) {
    supervisor.Announce("summary written to " + plan->summary_json);
  } else if (plan->shared_memory) {
    // Stopped by a signal, not done: with shared memory, a SIGTERM to RouDi stops every process connected to it.
    supervisor.Announce("run failed: camera-sim ended without a summary (expected " + plan->summary_json +
                        "); a SIGTERM to iox-roudi stops every process connected to it");
    return 1;
  } else {
    supervisor.Announce("run complete, but camera-sim wrote no summary (expected " + plan->summary_json + ")");
  }
  return 0;
}

}  // namespace nrmc::launcher
