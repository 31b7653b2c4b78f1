// Real-time scheduling of a node (docs/design.md, "Real-time scheduling"):
// pin the process to CPUs and give it SCHED_FIFO priorities. Applied by
// NodeMain before the participant exists, so every thread Cyclone starts
// afterwards (receive, timed events, gc) inherits the CPUs and priority N + 1;
// the loop thread itself drops to N when its loop starts (EnterLoopScheduling).
// One above the loop: a loop that is busy (a late tick, a 300 kB image written)
// never holds back the threads that receive its own samples. At one equal
// priority FIFO never preempts, and camera-sim's loop starved its receive
// thread for up to 0.7 s at 1 kHz (measured with perf sched).
//
// Keeping CPUs awake (KeepAwake): on this project's 2-core VM an idle vCPU
// halts, and waking it (its timer, or a thread woken from the other CPU) took
// 1-3 ms: the tracker, woken by camera-sim's image from CPU 0, ran 2.8 ms
// after the wake-up while its CPU sat idle, and camera-sim's 1 ms timer fired
// 1-3 ms late (perf sched timehist). A SCHED_IDLE thread per CPU that spins
// (pause) whenever nothing else can run keeps the CPU from halting, as the
// kernel's idle=poll would: it takes only idle time, and a woken thread
// preempts it at once.
#pragma once
#include <atomic>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "core/status.h"

namespace nrmc::runtime {

struct Scheduling {
  std::vector<unsigned> cpus;  // empty: any CPU (not pinned)
  int rt_priority = 0;         // 0: the normal scheduler (SCHED_OTHER); 1..98: SCHED_FIFO of the
                               // loop thread (Cyclone's threads: one above)
  bool keep_awake = false;     // a SCHED_IDLE spinner on each of the process's CPUs (KeepAwake)
};

// Parses "0,2-3" (CPU numbers and ranges) into *cpus; the error names the text.
Status ParseCpuList(const std::string& text, std::vector<unsigned>* cpus);
// "0,2,3" (the inverse of ParseCpuList, without ranges).
std::string FormatCpuList(const std::vector<unsigned>& cpus);

// Applies s to the calling thread, and so to every thread it starts later: the
// CPUs, and SCHED_FIFO rt_priority + 1. Errors name the cause: a CPU this
// machine does not have or that the process may not use, a priority outside
// 1..98, or a real-time priority without root / CAP_SYS_NICE.
Status ApplyScheduling(const Scheduling& s);

// Called by the thread that runs the node's loop once its entities exist:
// lowers it to the rt_priority ApplyScheduling was given (nothing without one).
Status EnterLoopScheduling();

// One SCHED_IDLE thread per CPU of `cpus` (empty: every CPU the calling thread
// may run on), each pinned to its CPU and spinning until the object is gone.
class KeepAwake {
 public:
  static Result<std::unique_ptr<KeepAwake>> Start(std::vector<unsigned> cpus);
  ~KeepAwake();
  KeepAwake(const KeepAwake&) = delete;
  KeepAwake& operator=(const KeepAwake&) = delete;
  const std::vector<unsigned>& cpus() const { return cpus_; }
  // The spinners' thread ids (for tests: their policy and CPUs).
  std::vector<int> thread_ids() const;

 private:
  KeepAwake() = default;
  std::vector<unsigned> cpus_;
  std::atomic<bool> stop_{false};
  std::vector<std::thread> threads_;
  std::unique_ptr<std::atomic<int>[]> tids_;
};

// What the calling thread has now: "cpus 0,1 SCHED_FIFO 80" (for logs and tests).
std::string DescribeScheduling();

}  // namespace nrmc::runtime
