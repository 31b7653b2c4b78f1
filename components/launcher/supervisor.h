// Supervisor: runs a set of child processes as one run, echoes their output
// line by line, restarts them per policy and stops them all at the end.
//
// Concept. Children are started in the order they were added; child i is
// started start_delay_s after child i-1 was first started (child 0:
// start_delay_s after Run begins), so the order is always kept. Each child's
// stdout and stderr go to pipes; every complete line is written to the output
// sink as "[label] line" (label: the name unless set, e.g. "h2/predictor" on
// a multi-host run; flushed per line; a partial last line is written when the
// child exits; a line's trailing "\r", as a terminal such as ssh -tt's
// produces, is dropped) and optionally teed to <log_dir>/<name>.log. Lifecycle
// events are written as "launcher: ..." lines, naming children by label. A
// child that exits is reported; ON_FAILURE restarts a failed child (non-zero status or signal) after its
// backoff while it has restarts left, otherwise its failure fails the run. A
// status in the policy's final_exit_statuses is a failure of the run, not a
// crash: never restarted, it fails the run at once. A child that exits with a
// status and so fails the run is named with its cause, its last non-empty
// stderr line or "<name>: failed: <cause>" line on either stream (a node's
// last word; ssh -tt merges the streams): "<label>
// failed: <cause>; exited with status 1"; one killed by a signal as "<label>
// killed by signal ...; its last stderr line: ...".
// A service child (ChildSpec::service) gates the start of the children after
// it on its ready line, is stopped last (after every other child is gone)
// and fails the run if it exits before the stop.
// When the ends_run child exits 0 the run is complete; a child without
// ends_run that exits 0 is reported and not restarted. Stopping (completion,
// failure, SIGINT/SIGTERM, overall timeout) sends SIGTERM and SIGCONT (so a
// stopped child acts on it) to every live child, SIGKILLs those still alive
// after the grace period, and reaps them all: when Run() returns no child
// process of this supervisor remains. Children get PR_SET_PDEATHSIG(SIGKILL),
// so they die too, stopped or not, if the launcher's thread that started them
// dies (SIGKILL of the launcher included; docs/design.md, "Supervision").
//
// Event loop. One poll() over the child pipes and a self-pipe that the
// SIGCHLD/SIGINT/SIGTERM handlers write to; the poll timeout is computed from
// the pending timers (start delays, restart backoffs, stop grace deadline,
// overall timeout). No sleeping, no polling of state.
//
// Thread-safety. A Supervisor is thread-compatible, and Run() blocks the
// calling thread. Signal handlers are process-wide, so at most one Supervisor
// in the process may be in Run() at a time (a second concurrent Run() fails
// with FailedPrecondition). During Run() the process's SIGCHLD, SIGPIPE and
// (with handle_interrupts) SIGINT/SIGTERM dispositions are replaced and
// restored on return. Children are reaped by pid (waitpid(pid, WNOHANG)), so
// other children of the process are left alone. The line callback runs on the
// thread that called Run().
#pragma once

#include <sys/types.h>

#include <cstdio>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "core/status.h"

namespace nrmc::launcher {

// What to do when a child fails (exits non-zero or is killed by a signal).
struct RestartPolicy {
  enum class When { kNever, kOnFailure };
  When when = When::kNever;
  int max_restarts = 3;    // restarts allowed per run (ON_FAILURE)
  double backoff_s = 0.2;  // delay between the failure and the restart
  // Exit statuses that say the run cannot work (the child gave its cause):
  // restarting would fail the same way, so they are never restarted.
  std::vector<int> final_exit_statuses;
};

// One child process of the run.
struct ChildSpec {
  std::string name;               // unique; names the log file and the on_line callback's lines
  std::string label;              // the "[label]" output prefix and name in "launcher: ..." lines; empty: name
  std::vector<std::string> argv;  // argv[0]: absolute or relative path of the executable (no PATH search)
  std::vector<std::pair<std::string, std::string>> env;  // added to (or replacing in) the inherited environment
  RestartPolicy restart;
  double start_delay_s = 0;  // after the previous child's first start (or Run's start for the first)
  bool ends_run = false;     // this child exiting 0 completes the run
  // A tool beside the run (the launcher's host watchers): its exit is
  // reported, never restarted, and never fails the run.
  bool auxiliary = false;
  bool echo = true;  // false: its lines reach only on_line and its log file, even without --quiet
  // A daemon the others need (the iceoryx RouDi of a shared-memory run,
  // launcher/roudi.h): the children after it start only once it printed a
  // line containing `ready_line` (non-empty), within ready_timeout_s, else the
  // run fails; it is stopped only after every other child has exited; and its
  // exit during the run, whatever its status, fails the run, naming it.
  bool service = false;
  std::string ready_line;
  double ready_timeout_s = 10;
  // A service is stopped this long after the last other child exited (RouDi
  // must notice the dead processes first, or it aborts on stopping them).
  double stop_delay_s = 0;
};

struct SupervisorOptions {
  FILE* out = stdout;              // sink for "[name] line" and "launcher: ..." lines (not owned)
  bool echo_child_output = true;   // false: child lines only reach the callback and the log files
  std::string log_dir;             // non-empty: tee each child's lines to <log_dir>/<name>.log
  double stop_grace_s = 5.0;       // SIGTERM → SIGKILL delay when stopping
  double timeout_s = 0;            // overall run timeout; 0 = none
  bool handle_interrupts = true;   // SIGINT/SIGTERM to this process stop the run
  // Called for every complete child line (stdout and stderr), without prefix.
  std::function<void(const std::string& name, const std::string& line)> on_line;
  // Called once when the run begins to stop (completion, failure, signal, timeout), before the SIGTERMs.
  std::function<void()> on_stopping;
};

class Supervisor {
 public:
  explicit Supervisor(SupervisorOptions options = {});
  ~Supervisor();
  Supervisor(const Supervisor&) = delete;
  Supervisor& operator=(const Supervisor&) = delete;

  // Adds a child to start in Run(). Errors: empty name or argv, duplicate name, negative delays.
  Status Add(ChildSpec spec);
  // Runs the children until the run completes or fails; returns OK iff it completed (see header). Call once.
  Status Run();
  // The signal (SIGINT/SIGTERM) that interrupted the last Run(), or 0.
  int interrupted_by() const { return interrupted_by_; }
  // Every pid spawned by Run(), restarts included, in spawn order.
  const std::vector<pid_t>& spawned_pids() const { return spawned_pids_; }
  // Writes "launcher: <message>" to the output sink (flushed).
  void Announce(const std::string& message) const;

 private:
  SupervisorOptions options_;
  std::vector<ChildSpec> specs_;
  std::vector<pid_t> spawned_pids_;
  int interrupted_by_ = 0;
  bool ran_ = false;
};

// "exited with status 3" or "killed by signal 9 (Killed)" for a waitpid() status.
std::string DescribeWaitStatus(int wait_status);

}  // namespace nrmc::launcher
