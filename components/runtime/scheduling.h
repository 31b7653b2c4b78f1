// Real-time scheduling of a node (docs/design.md, "Real-time scheduling"):
// pin the process to CPUs and give it a SCHED_FIFO priority. Applied by
// NodeMain before the participant exists, so every thread Cyclone starts
// afterwards (receive, timed events, gc) inherits both: the loop thread and
// the threads that deliver its samples run at the same priority.
#pragma once
#include <string>
#include <vector>

#include "core/status.h"

namespace nrmc::runtime {

struct Scheduling {
  std::vector<unsigned> cpus;  // empty: any CPU (not pinned)
  int rt_priority = 0;         // 0: the normal scheduler (SCHED_OTHER); 1..99: SCHED_FIFO
};

// Parses "0,2-3" (CPU numbers and ranges) into *cpus; the error names the text.
Status ParseCpuList(const std::string& text, std::vector<unsigned>* cpus);
// "0,2,3" (the inverse of ParseCpuList, without ranges).
std::string FormatCpuList(const std::vector<unsigned>& cpus);

// Applies s to the calling process (every thread it starts later inherits it).
// Errors name the cause: a CPU this machine does not have or that the process
// may not use, or a real-time priority without root / CAP_SYS_NICE.
Status ApplyScheduling(const Scheduling& s);

// What the calling thread has now: "cpus 0,1 SCHED_FIFO 80" (for logs and tests).
std::string DescribeScheduling();

}  // namespace nrmc::runtime
