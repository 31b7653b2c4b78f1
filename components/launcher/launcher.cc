// nrmc-launch: see launcher.h.
#include "launcher/launcher.h"

#include <signal.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "config/config.h"
#include "launcher/supervisor.h"

namespace nrmc::launcher {
namespace {

namespace fs = std::filesystem;

constexpr const char* kUsage = R"(usage: nrmc-launch COMPOSE.pbtxt [options]

Runs the components of a compose file on this machine and prints the run's summary.
  --domain N             DDS domain (0..230); overrides the compose's domain_id
  --out DIR              output directory (out/run-<compose name>-<YYYYmmdd-HHMMSS>):
                         <component>.pbtxt, <component>.log, summary.json, summary.txt
  --bin-dir DIR          where the executables are (default: next to nrmc-launch,
                         or <DIR>/../<folder>/ as in the build tree)
  --cyclone-config FILE  Cyclone DDS configuration, exported as CYCLONEDDS_URI
  --timeout S            fail the run after S seconds (default 0: no timeout)
  --quiet                do not echo the components' output (still in the logs)
  --help                 this text
Exit status: 0 complete, 1 run failed, 2 usage or setup error, 130/143 SIGINT/SIGTERM.
)";

constexpr const char* kEndsRun = "camera-sim";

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

RestartPolicy ToPolicy(const config::RestartPolicy& p) {
  RestartPolicy policy;
  policy.when = p.when() == config::RestartPolicy::ON_FAILURE ? RestartPolicy::When::kOnFailure
                                                              : RestartPolicy::When::kNever;
  policy.max_restarts = p.max_restarts();
  policy.backoff_s = p.backoff_s();
  return policy;
}

// Everything decided before the run: the children and where the summary goes.
struct Plan {
  std::vector<ChildSpec> children;
  std::string out_dir;
  std::string summary_json;
  std::string summary_txt;
  std::string description;  // one "launcher: ..." line
};

Result<Plan> MakePlan(const LaunchOptions& options, const config::Compose& loaded) {
  config::Compose compose = loaded;
  Plan plan;
  std::error_code ec;
  std::string bin_dir = options.bin_dir;
  if (bin_dir.empty()) {
    const fs::path self = fs::read_symlink("/proc/self/exe", ec);
    if (ec) return Status::Io("cannot locate the executables (/proc/self/exe: " + ec.message() + "); use --bin-dir");
    bin_dir = self.parent_path().string();
  }
  std::vector<std::pair<std::string, std::string>> env;
  if (!options.cyclone_config.empty()) {
    const fs::path cfg = fs::absolute(options.cyclone_config, ec);
    if (ec || !fs::is_regular_file(cfg, ec)) {
      return Status::NotFound("--cyclone-config: no such file " + options.cyclone_config);
    }
    env.emplace_back("CYCLONEDDS_URI", "file://" + cfg.lexically_normal().string());
  }
  const unsigned domain = options.domain ? *options.domain : compose.domain_id();
  std::vector<std::pair<config::Component, std::string>> enabled;  // with its executable
  for (const config::Component& component : compose.component()) {
    if (!component.enabled()) continue;
    NRMC_ASSIGN_OR_RETURN(std::string exe, FindExecutable(bin_dir, component.name()));
    enabled.emplace_back(component, std::move(exe));
  }
  if (enabled.empty()) return Status::InvalidArgument(options.compose_path + ": no enabled component");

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

  std::string names;
  for (const auto& [component, exe] : enabled) {
    NRMC_ASSIGN_OR_RETURN(const std::string text, config::ComponentConfigText(compose, component.name()));
    const std::string config_path = (out / (component.name() + ".pbtxt")).string();
    NRMC_RETURN_IF_ERROR(WriteText(config_path, text));
    ChildSpec spec;
    spec.name = component.name();
    spec.argv = {exe, "--config", config_path, "--domain", std::to_string(domain)};
    spec.env = env;
    spec.restart = ToPolicy(component.restart());
    spec.start_delay_s = component.start_delay_s();
    spec.ends_run = component.name() == kEndsRun;
    plan.children.push_back(std::move(spec));
    names += (names.empty() ? "" : ", ") + component.name();
  }
  plan.description = "compose " + name + ": " + names + "; domain " + std::to_string(domain) + "; output " +
                     plan.out_dir;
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
    } else if (flag == "--domain") {
      NRMC_ASSIGN_OR_RETURN(const std::string v, take());
      NRMC_ASSIGN_OR_RETURN(o.domain, ParseDomain(v));
    } else if (flag == "--timeout") {
      NRMC_ASSIGN_OR_RETURN(const std::string v, take());
      NRMC_ASSIGN_OR_RETURN(o.timeout_s, ParseSeconds(flag, v));
    } else if (flag == "--out" || flag == "--bin-dir" || flag == "--cyclone-config") {
      NRMC_ASSIGN_OR_RETURN(std::string v, take());
      if (v.empty()) return Status::InvalidArgument(flag + " needs a non-empty value");
      (flag == "--out" ? o.out_dir : flag == "--bin-dir" ? o.bin_dir : o.cyclone_config) = std::move(v);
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

Result<std::string> FindExecutable(const std::string& bin_dir, const std::string& component) {
  std::string folder = component;
  for (char& c : folder) {
    if (c == '-') c = '_';
  }
  const fs::path bin(bin_dir);
  std::string tried;
  for (const fs::path& candidate : {bin / component, bin / ".." / folder / component, bin / folder / component}) {
    const fs::path path = candidate.lexically_normal();
    std::error_code ec;
    if (fs::is_regular_file(path, ec) && access(path.c_str(), X_OK) == 0) return fs::absolute(path, ec).string();
    tried += (tried.empty() ? "" : ", ") + path.string();
  }
  return Status::NotFound("no executable for " + component + " (tried " + tried + "); build it or pass --bin-dir");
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

int RunLaunch(const LaunchOptions& options) {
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
  sup_options.on_line = [&progress](const std::string& name, const std::string& line) { progress.OnLine(name, line); };
  Supervisor supervisor(sup_options);
  for (const ChildSpec& spec : plan->children) {
    const Status st = supervisor.Add(spec);
    if (!st.ok()) {
      std::fprintf(stderr, "nrmc-launch: %s\n", st.message().c_str());
      return 2;
    }
  }
  supervisor.Announce(plan->description);
  const Status result = supervisor.Run();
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
  } else {
    supervisor.Announce("run complete, but camera-sim wrote no summary (expected " + plan->summary_json + ")");
  }
  return 0;
}

}  // namespace nrmc::launcher
