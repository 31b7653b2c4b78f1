// nrmc-launch: runs a compose file's process graph on this machine, or across
// the hosts of an inventory.
//
// The compose file is validated (nrmc::config::LoadCompose), each enabled
// component's configuration is written to <out>/<component>.pbtxt (camera-sim
// with summary_path = <out>/summary.json, manifold-learner with store_dir =
// <out>/models unless the compose file sets one), and the components are started in
// compose order under a Supervisor (supervisor.h) with their restart policies;
// camera-sim ends the run. Child output is echoed as "[name] line" and teed to
// <out>/<name>.log; manifold-learner's "progress=0.NN" becomes
// "launcher: learning NN%". At the end the run's summary is printed.
//
// Failing fast (docs/design.md, "Failing fast"): the compose file's warnings
// (config::ComposeWarnings, e.g. a motion that leaves the image) are printed
// as "launcher: warning: ..." before the run. ON_FAILURE restarts crashes
// (a signal, an unexpected status) only: a component that exits 1 (it failed
// and its last stderr line says why, runtime/exit_codes.h) or 2 is not
// restarted, and the run stops at once with "launcher: run failed:
// <component> failed: <cause>; exited with status 1".
//
// With --inventory (inventory.h) every component runs on its host: the
// inventory is validated and the components placed before anything is
// written; each host gets its Cyclone configuration <out>/cyclonedds-<host>.xml
// (cyclone_config.h); a component starts directly (local host), through
// `ip netns exec` (netns host) or `ssh` (ssh host; its files are copied with
// scp first and camera-sim's summary fetched after), see host_exec.h; output
// lines and lifecycle messages name it "host/component". Every child's command
// line is written to <out>/commands.txt. The DDS domain is --domain, else the
// inventory's domain_id, else the compose file's. Every process on a host gets
// NRMC_HOST=<host name> (its name in discovery, see nrmc-monitor). With two or
// more hosts, `nrmc-monitor watch` runs beside the components on each of them
// (auxiliary children, logs in <out>/watch-<host>.log) and their reports
// become "launcher: host <h> unreachable from <w> ..." and, when most other
// hosts agree, "launcher: host <h> is gone ..." / "... is back" (host_watch.h).
//
// Exit codes: 0 run complete, 1 run failed, 2 usage or setup error (bad
// flags, invalid compose file, missing executable), 130/143 interrupted by
// SIGINT/SIGTERM. Thread-compatible; RunLaunch uses the process's signal
// handlers while it runs (see supervisor.h).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/status.h"

namespace nrmc::launcher {

struct LaunchOptions {
  std::string compose_path;
  std::optional<unsigned> domain;  // overrides the compose's domain_id
  std::string out_dir;             // empty: out/run-<compose name>-<YYYYmmdd-HHMMSS>
  std::string bin_dir;             // empty: the directory of this executable
  std::string cyclone_config;      // non-empty: CYCLONEDDS_URI=file://<abs path> for the children
  std::string inventory_path;      // non-empty: deploy across the inventory's hosts (excludes cyclone_config)
  double timeout_s = 0;            // overall run timeout; 0 = none
  bool quiet = false;              // do not echo child output (still in the log files)
  bool help = false;
};

// The usage text for --help and usage errors.
const char* LaunchUsage();
// Parses the arguments after argv[0]; an error is a usage error (exit 2).
Result<LaunchOptions> ParseLaunchArgs(const std::vector<std::string>& args);
// The executable of a component: <bin_dir>/<name>, else <bin_dir>/../<folder>/<name>, else
// <bin_dir>/<folder>/<name> (folder: name with '-' → '_'). Error: not found, naming every path tried.
Result<std::string> FindExecutable(const std::string& bin_dir, const std::string& component);
// The percentage of a "progress=0.NN" field in a line, if any (0..100).
std::optional<int> ParseLearningProgress(const std::string& line);
// Runs the compose file; returns the process exit code (see header).
int RunLaunch(const LaunchOptions& options);

}  // namespace nrmc::launcher
