#include "monitor/args.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <set>

#include "monitor/topic_table.h"
#include "runtime/participant.h"

namespace nrmc::monitor {
namespace {

struct CommandSpec {
  const char* name;
  Command command;
  std::set<std::string> options;  // besides --domain
  int min_topics, max_topics;     // positional TOPIC arguments
};

const std::vector<CommandSpec>& Commands() {
  static const std::vector<CommandSpec> specs = {
      {"ps", Command::kPs, {"--wait"}, 0, 0},
      {"topics", Command::kTopics, {"--wait", "--verbose"}, 0, 0},
      {"hz", Command::kHz, {"--window", "--duration", "--count"}, 1, 1},
      {"echo", Command::kEcho, {"--count", "--duration"}, 1, 1},
      {"latency", Command::kLatency, {"--duration"}, 0, 64},
      {"watch", Command::kWatch, {"--duration", "--deadline-topics"}, 0, 0},
  };
  return specs;
}

Result<double> Seconds(const std::string& flag, const std::string& v, double min, bool min_exclusive, double max) {
  char* end = nullptr;
  errno = 0;
  const double d = std::strtod(v.c_str(), &end);
  const bool below = min_exclusive ? d <= min : d < min;
  if (v.empty() || *end != '\0' || errno != 0 || !std::isfinite(d) || below || d > max) {
    char range[96];
    std::snprintf(range, sizeof range, "%s%g, %g]", min_exclusive ? "(" : "[", min, max);
    return Status::InvalidArgument(flag + " " + v + ": not a number of seconds in " + range);
  }
  return d;
}

Result<int64_t> Integer(const std::string& flag, const std::string& v, int64_t min, int64_t max) {
  char* end = nullptr;
  errno = 0;
  const long long n = std::strtoll(v.c_str(), &end, 10);
  if (v.empty() || *end != '\0' || errno != 0 || n < min || n > max)
    return Status::InvalidArgument(flag + " " + v + ": not an integer in [" + std::to_string(min) + ", " +
                                   std::to_string(max) + "]");
  return static_cast<int64_t>(n);
}

Status CheckTopic(const std::string& topic, const char* what) {
  const OurTopic* t = FindOurTopic(topic);
  if (t == nullptr) return Status::InvalidArgument("unknown topic '" + topic + "' (known: " + OurTopicNames() + ")");
  if (what != nullptr && !t->periodic) {
    std::string periodic;
    for (const OurTopic* p : PeriodicTopics()) periodic += (periodic.empty() ? "" : ", ") + std::string(p->name);
    return Status::InvalidArgument(std::string(what) + ": '" + topic + "' is not a periodic topic (periodic: " +
                                   periodic + ")");
  }
  return Status::Ok();
}

}  // namespace

Result<Args> ParseArgs(const std::vector<std::string>& argv) {
  Args args;
  if (argv.empty()) return Status::InvalidArgument("no subcommand (ps, topics, hz, echo, latency, watch)");
  if (argv[0] == "--help" || argv[0] == "-h" || argv[0] == "help") return args;
  const CommandSpec* spec = nullptr;
  for (const CommandSpec& c : Commands())
    if (argv[0] == c.name) spec = &c;
  if (spec == nullptr)
    return Status::InvalidArgument("unknown subcommand '" + argv[0] + "' (ps, topics, hz, echo, latency, watch)");
  args.command = spec->command;
  const std::string cmd = spec->name;
  bool have_duration = false, have_count = false;
  for (size_t i = 1; i < argv.size(); ++i) {
    const std::string& a = argv[i];
    if (a == "--help" || a == "-h") {
      args.command = Command::kHelp;
      return args;
    }
    if (a.rfind("--", 0) != 0) {
      args.topics.push_back(a);
      continue;
    }
    if (a != "--domain" && a != "--security" && a != "--shared-memory" && !spec->options.count(a))
      return Status::InvalidArgument("'" + a + "' is not an option of '" + cmd + "' (see --help)");
    if (a == "--shared-memory") {
      args.shared_memory = true;
      continue;
    }
    if (a == "--verbose") {
      args.verbose = true;
      continue;
    }
    if (i + 1 >= argv.size()) return Status::InvalidArgument(a + " needs a value");
    const std::string& v = argv[++i];
    if (a == "--domain") {
      NRMC_ASSIGN_OR_RETURN(int64_t d, Integer(a, v, 0, runtime::kMaxDomainId));
      args.domain = static_cast<uint32_t>(d);
    } else if (a == "--security") {
      if (v.empty()) return Status::InvalidArgument("--security needs a directory");
      args.security_dir = v;
    } else if (a == "--wait") {
      NRMC_ASSIGN_OR_RETURN(args.wait_s, Seconds(a, v, 0, false, 3600));
    } else if (a == "--window") {
      NRMC_ASSIGN_OR_RETURN(args.window_s, Seconds(a, v, 0, true, 3600));
    } else if (a == "--duration") {
      NRMC_ASSIGN_OR_RETURN(args.duration_s, Seconds(a, v, 0, true, 86400 * 365.0));
      have_duration = true;
    } else if (a == "--count") {
      NRMC_ASSIGN_OR_RETURN(args.count, Integer(a, v, 1, 1000000000));
      have_count = true;
    } else if (a == "--deadline-topics") {
      args.deadline_topics.clear();
      if (v != "none") {
        size_t start = 0;
        while (start <= v.size()) {
          const size_t comma = v.find(',', start);
          const std::string t = v.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
          NRMC_RETURN_IF_ERROR(CheckTopic(t, "--deadline-topics"));
          args.deadline_topics.push_back(t);
          if (comma == std::string::npos) break;
          start = comma + 1;
        }
      }
    }
  }
  const int n = static_cast<int>(args.topics.size());
  if (n < spec->min_topics) return Status::InvalidArgument("'" + cmd + "' needs a TOPIC (known: " + OurTopicNames() + ")");
  if (n > spec->max_topics)
    return Status::InvalidArgument("'" + cmd + "': unexpected argument '" + args.topics[spec->max_topics] + "'");
  for (const std::string& t : args.topics) NRMC_RETURN_IF_ERROR(CheckTopic(t, nullptr));
  if (args.command == Command::kHz && have_duration && have_count)
    return Status::InvalidArgument("hz: --duration and --count exclude each other");
  if (args.command == Command::kLatency && !have_duration) args.duration_s = 5;
  if (args.command == Command::kWatch && args.deadline_topics.empty() && !std::count(argv.begin(), argv.end(), "--deadline-topics"))
    // Not the image by default: reading it costs ~30 MB/s per monitor (across hosts, on the
    // wire), and the features (one per frame, from the tracker) stall with it.
    args.deadline_topics = {runtime::topics::kFeatures, runtime::topics::kPrediction, runtime::topics::kTwist};
  return args;
}

std::string Usage() {
  return "usage: nrmc-monitor SUBCOMMAND [ARGS] [--domain N] [--security DIR] [--shared-memory]\n"
         "\n"
         "Watches a running nrmc graph from any host of its DDS domain (loopback unless\n"
         "CYCLONEDDS_URI names another Cyclone configuration; NRMC_HOST names this host).\n"
         "\n"
         "  ps [--wait S]                  participants: host, pid, component, status (waits S s\n"
         "                                 for discovery, default 2)\n"
         "  topics [--wait S] [--verbose]  every topic with its type, writers, readers and QoS,\n"
         "                                 then warnings (incompatible QoS, no readers/writers)\n"
         "  hz TOPIC [--window S] [--duration S | --count N]\n"
         "                                 rate over a sliding window (default 5 s) every second,\n"
         "                                 then the mean over the whole run (reception time)\n"
         "  echo TOPIC [--count N] [--duration S]\n"
         "                                 received samples, one block each (a latched topic shows\n"
         "                                 its last sample at once)\n"
         "  latency [TOPIC...] [--duration S]\n"
         "                                 source timestamp -> reception and capture -> reception,\n"
         "                                 p50/p99/max (default: the periodic topics, 5 s)\n"
         "  watch [--duration S] [--deadline-topics T1,T2|none]\n"
         "                                 one 'nrmc-monitor: ...' line per event until SIGINT/SIGTERM:\n"
         "                                 participants and hosts joined/left/lost/back, status\n"
         "                                 changes, deadlines missed (default topics: features,\n"
         "                                 prediction, twist; not the image), incompatible QoS\n"
         "\n"
         "  --domain N   DDS domain id, 0..230 (default 0)\n"
         "  --security DIR  DDS Security with the credentials of identity \"monitor\" in DIR\n"
         "               (deploy/security-pki.sh; read-only: it may subscribe, not publish)\n"
         "  --shared-memory  read the image over shared memory, as the graph of a shared-memory run\n"
         "               does (needs its iox-roudi); without it, a monitor on the image makes\n"
         "               camera-sim send every image over UDP too (docs/design.md, \"Shared memory\")\n"
         "\n"
         "Exit codes: 0 done, 1 DDS error or no data, 2 bad usage.\n";
}

}  // namespace nrmc::monitor
