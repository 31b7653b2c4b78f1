#include "runtime/scheduling.h"

#include <errno.h>
#include <sched.h>
#include <string.h>
#include <unistd.h>

#include <pthread.h>
#include <sys/syscall.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>

namespace nrmc::runtime {
namespace {
int loop_priority = 0;  // ApplyScheduling's rt_priority, applied by EnterLoopScheduling
}  // namespace

Status ParseCpuList(const std::string& text, std::vector<unsigned>* cpus) {
  cpus->clear();
  auto bad = [&](const std::string& why) {
    return Status::InvalidArgument("CPU list '" + text + "': " + why + " (expected e.g. 0 or 0,2-3)");
  };
  if (text.empty()) return bad("empty");
  size_t pos = 0;
  while (pos <= text.size()) {
    const size_t comma = std::min(text.find(',', pos), text.size());
    const std::string item = text.substr(pos, comma - pos);
    const size_t dash = item.find('-');
    auto number = [&](const std::string& s, unsigned* v) {
      if (s.empty() || s.size() > 4 || s.find_first_not_of("0123456789") != std::string::npos) return false;
      *v = static_cast<unsigned>(std::strtoul(s.c_str(), nullptr, 10));
      return *v < CPU_SETSIZE;
    };
    unsigned lo = 0, hi = 0;
    if (dash == std::string::npos) {
      if (!number(item, &lo)) return bad("'" + item + "' is not a CPU number below " + std::to_string(CPU_SETSIZE));
      hi = lo;
    } else if (!number(item.substr(0, dash), &lo) || !number(item.substr(dash + 1), &hi) || hi < lo) {
      return bad("'" + item + "' is not a range a-b with a <= b");
    }
    for (unsigned c = lo; c <= hi; ++c)
      if (std::find(cpus->begin(), cpus->end(), c) == cpus->end()) cpus->push_back(c);
    pos = comma + 1;
  }
  return Status::Ok();
}

std::string FormatCpuList(const std::vector<unsigned>& cpus) {
  std::string out;
  for (unsigned c : cpus) out += (out.empty() ? "" : ",") + std::to_string(c);
  return out;
}

Status ApplyScheduling(const Scheduling& s) {
  if (!s.cpus.empty()) {
    const long online = sysconf(_SC_NPROCESSORS_CONF);
    cpu_set_t set;
    CPU_ZERO(&set);
    for (unsigned c : s.cpus) {
      if (online > 0 && c >= static_cast<unsigned long>(online))
        return Status::InvalidArgument("--cpus " + FormatCpuList(s.cpus) + ": this machine has CPUs 0.." +
                                       std::to_string(online - 1));
      CPU_SET(c, &set);
    }
    if (sched_setaffinity(0, sizeof(set), &set) != 0)
      return Status::InvalidArgument("--cpus " + FormatCpuList(s.cpus) + ": sched_setaffinity: " + strerror(errno) +
                                     " (a CPU outside this process's cpuset?)");
  }
  if (s.rt_priority != 0) {
    // The loop at N, Cyclone's threads at N + 1: N leaves one above it.
    const int lo = sched_get_priority_min(SCHED_FIFO), hi = sched_get_priority_max(SCHED_FIFO) - 1;
    if (s.rt_priority < lo || s.rt_priority > hi)
      return Status::InvalidArgument("--rt-priority " + std::to_string(s.rt_priority) + ": the loop's SCHED_FIFO priority is " +
                                     std::to_string(lo) + ".." + std::to_string(hi) + " (the DDS threads run one above it)");
    sched_param p{};
    p.sched_priority = s.rt_priority + 1;
    if (sched_setscheduler(0, SCHED_FIFO, &p) != 0) {
      const int e = errno;
      return Status::InvalidArgument("--rt-priority " + std::to_string(s.rt_priority) + ": sched_setscheduler(SCHED_FIFO): " +
                                     strerror(e) + (e == EPERM ? " (needs root or CAP_SYS_NICE)" : ""));
    }
    loop_priority = s.rt_priority;
  }
  return Status::Ok();
}

Status EnterLoopScheduling() {
  if (loop_priority == 0) return Status::Ok();
  sched_param p{};
  p.sched_priority = loop_priority;
  // Linux: pid 0 is the calling thread only; the threads already started keep N + 1.
  if (sched_setscheduler(0, SCHED_FIFO, &p) != 0)
    return Status::Internal("the loop's SCHED_FIFO " + std::to_string(loop_priority) + ": sched_setscheduler: " +
                            strerror(errno));
  return Status::Ok();
}

namespace {
inline void CpuRelax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#elif defined(__aarch64__)
  asm volatile("yield");
#endif
}
}  // namespace

Result<std::unique_ptr<KeepAwake>> KeepAwake::Start(std::vector<unsigned> cpus) {
  if (cpus.empty()) {
    cpu_set_t set;
    CPU_ZERO(&set);
    if (sched_getaffinity(0, sizeof(set), &set) != 0)
      return Status::Internal(std::string("keep_awake: sched_getaffinity: ") + strerror(errno));
    for (unsigned c = 0; c < CPU_SETSIZE; ++c)
      if (CPU_ISSET(c, &set)) cpus.push_back(c);
  }
  std::unique_ptr<KeepAwake> k(new KeepAwake());
  k->cpus_ = std::move(cpus);
  k->tids_ = std::make_unique<std::atomic<int>[]>(k->cpus_.size());
  std::atomic<int> started{0}, failed_errno{0};
  for (size_t i = 0; i < k->cpus_.size(); ++i) {
    const unsigned cpu = k->cpus_[i];
    std::atomic<int>* tid = &k->tids_[i];
    tid->store(0);
    k->threads_.emplace_back([stop = &k->stop_, cpu, tid, &started, &failed_errno] {
      // First the class: the thread inherited the caller's (SCHED_FIFO in a node with a priority).
      sched_param p{};
      int err = sched_setscheduler(0, SCHED_IDLE, &p) == 0 ? 0 : errno;
      cpu_set_t one;
      CPU_ZERO(&one);
      CPU_SET(cpu, &one);
      if (err == 0 && sched_setaffinity(0, sizeof(one), &one) != 0) err = errno;
      tid->store(static_cast<int>(syscall(SYS_gettid)));
      if (err != 0) failed_errno.store(err);
      started.fetch_add(1);
      if (err != 0) return;
      pthread_setname_np(pthread_self(), "nrmc-awake");
      while (!stop->load(std::memory_order_relaxed)) CpuRelax();
    });
  }
  while (started.load() < static_cast<int>(k->cpus_.size())) std::this_thread::sleep_for(std::chrono::microseconds(100));
  if (const int e = failed_errno.load(); e != 0)
    return Status::InvalidArgument("keep_awake on CPUs " + FormatCpuList(k->cpus_) + ": " + strerror(e));
  return k;
}

KeepAwake::~KeepAwake() {
  stop_.store(true);
  for (std::thread& t : threads_) t.join();
}

std::vector<int> KeepAwake::thread_ids() const {
  std::vector<int> out;
  for (size_t i = 0; i < cpus_.size(); ++i) out.push_back(tids_[i].load());
  return out;
}

std::string DescribeScheduling() {
  cpu_set_t set;
  CPU_ZERO(&set);
  std::vector<unsigned> cpus;
  if (sched_getaffinity(0, sizeof(set), &set) == 0)
    for (unsigned c = 0; c < CPU_SETSIZE; ++c)
      if (CPU_ISSET(c, &set)) cpus.push_back(c);
  const int policy = sched_getscheduler(0);
  sched_param p{};
  sched_getparam(0, &p);
  const std::string name = policy == SCHED_FIFO ? "SCHED_FIFO" : policy == SCHED_RR ? "SCHED_RR" : "SCHED_OTHER";
  return "cpus " + FormatCpuList(cpus) + " " + name + " " + std::to_string(p.sched_priority);
}

}  // namespace nrmc::runtime
