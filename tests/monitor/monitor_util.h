// Helpers of the nrmc-monitor integration tests (tests/monitor): run the
// monitor, wait for a line of one process while keeping another's pipe
// drained, parse ps and topics output. Processes come from
// tests/integration/process_util.h.
#pragma once

#include <stdlib.h>
#include <unistd.h>

#include <map>
#include <optional>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "process_util.h"

namespace nrmc::itest {

inline std::string MonitorBinary() { return ComponentBinary("nrmc-monitor"); }

// nrmc-monitor ARGS... --domain D, to completion (at most timeout_s).
inline RunResult RunMonitor(std::vector<std::string> args, unsigned domain, double timeout_s = 60) {
  args.insert(args.begin(), MonitorBinary());
  args.push_back("--domain");
  args.push_back(std::to_string(domain));
  return RunCommand(args, timeout_s);
}

inline std::vector<std::string> SplitLines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

// The kernel's host name (what nrmc.host is when NRMC_HOST is unset).
inline std::string KernelHostName() {
  char host[256] = "";
  gethostname(host, sizeof(host) - 1);
  return host;
}

// Starts argv with NRMC_HOST=host in its environment (unset again here).
inline std::unique_ptr<Process> StartOnHost(const std::string& host, const std::vector<std::string>& argv,
                                            std::string* error) {
  setenv("NRMC_HOST", host.c_str(), 1);
  std::unique_ptr<Process> p = Process::Start(argv, error);
  unsetenv("NRMC_HOST");
  return p;
}

// Reads `p`'s lines until one contains `needle` (nullopt after timeout_s),
// keeping `other`'s pipe drained meanwhile (a full pipe would block it).
inline std::optional<std::string> WaitForLineDraining(Process* p, const std::string& needle, double timeout_s,
                                                      Process* other) {
  const auto start = Clock::now();
  while (SecondsSince(start) < timeout_s) {
    if (other) other->Pump(0);
    const std::optional<std::string> line = p->ReadLine(0.2);
    if (line && line->find(needle) != std::string::npos) return line;
  }
  return std::nullopt;
}

// One row of `nrmc-monitor ps`.
struct PsLine {
  std::string host;
  long pid = -1;
  std::string component, state;
};
inline std::vector<PsLine> ParsePs(const std::string& output) {
  std::vector<PsLine> rows;
  bool header = false;
  for (const std::string& line : SplitLines(output)) {
    if (line.rfind("HOST ", 0) == 0) {
      header = true;
      continue;
    }
    if (!header) continue;
    std::istringstream in(line);
    PsLine r;
    std::string pid;
    if (!(in >> r.host >> pid >> r.component >> r.state)) continue;
    r.pid = pid == "?" ? -1 : std::stol(pid);
    rows.push_back(r);
  }
  return rows;
}

// `nrmc-monitor topics`: per topic its type and the components (with pids) of its writers and readers.
struct TopicLine {
  std::string type;
  std::map<std::string, long> writers, readers;  // component -> pid
};
inline std::map<std::string, TopicLine> ParseTopics(const std::string& output) {
  static const std::regex header("^(\\S+)  (\\S+)  \\([0-9]+ writers?, [0-9]+ readers?\\)$");
  static const std::regex endpoint("^  (writer|reader)  ([^@ ]+)@(\\S+) \\(pid ([0-9]+)\\)");
  std::map<std::string, TopicLine> out;
  std::string current;
  for (const std::string& line : SplitLines(output)) {
    if (line == "WARNINGS") break;
    std::smatch m;
    if (std::regex_match(line, m, header)) {
      current = m[1].str();
      out[current].type = m[2].str();
    } else if (!current.empty() && std::regex_search(line, m, endpoint)) {
      auto& side = m[1].str() == "writer" ? out[current].writers : out[current].readers;
      side[m[2].str()] = std::stol(m[4].str());
    }
  }
  return out;
}

}  // namespace nrmc::itest
