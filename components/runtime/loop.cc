#include "runtime/loop.h"

#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstring>
#include <fstream>
#include <mutex>
#include <string>
#include <thread>

#include "runtime/dds_error.h"
#include "runtime/scheduling.h"

namespace nrmc::runtime {
namespace {

// The guard conditions of live loops, triggered by the signal thread.
struct GuardRegistry {
  std::mutex mu;
  std::vector<dds_entity_t> guards;
  std::atomic<int> signal{0};
  std::string description;  // under mu
};
GuardRegistry& Registry() {
  static GuardRegistry* r = new GuardRegistry;  // never destroyed: the signal thread may outlive main
  return *r;
}

// The thread that sigwait()s for the shutdown signals (set before the handler is installed).
std::atomic<pthread_t> g_signal_thread{};
// The sender of a signal the handler forwarded (0: none pending): the
// forwarded copy's sender is this process itself.
std::atomic<pid_t> g_forwarded_sender{0};

// "SIGTERM from iox-roudi (pid 123)", or the signal's name alone.
std::string Describe(int sig, pid_t sender) {
  std::string s = std::string("SIG") + sigabbrev_np(sig);
  if (sender <= 0) return s;
  std::string comm;
  std::ifstream in("/proc/" + std::to_string(sender) + "/comm");
  std::getline(in, comm);
  return s + " from " + (comm.empty() ? std::string("process") : comm) + " (pid " + std::to_string(sender) + ")";
}

void SignalThread(sigset_t set) {
  for (;;) {
    siginfo_t info{};
    const int sig = sigwaitinfo(&set, &info);
    if (sig < 0) continue;
    pid_t sender = info.si_code == SI_USER || info.si_code == SI_QUEUE || info.si_code == SI_TKILL ? info.si_pid : 0;
    if (sender == getpid()) sender = g_forwarded_sender.exchange(0);
    const std::string description = Describe(sig, sender);
    GuardRegistry& r = Registry();
    std::lock_guard<std::mutex> lock(r.mu);
    if (r.signal == 0) r.description = description;  // the first signal stopped it
    r.signal = sig;
    for (dds_entity_t g : r.guards) dds_set_guardcondition(g, true);
  }
}

// A thread started before main() blocked the signals (OpenBLAS's pthread
// build starts its pool from a library constructor, through OpenCV's LAPACK)
// has them unblocked, and a process-directed SIGINT/SIGTERM went to it and
// killed the process (exit 130/143 instead of a clean stop). The handler
// hands such a signal on to the signal thread, where it is blocked and
// sigwait() takes it, with its sender. Both calls are async-signal-safe.
void ForwardToSignalThread(int sig, siginfo_t* info, void*) {
  if (info != nullptr && (info->si_code == SI_USER || info->si_code == SI_QUEUE)) g_forwarded_sender = info->si_pid;
  pthread_kill(g_signal_thread.load(), sig);
}

}  // namespace

void BlockShutdownSignals() {
  static std::once_flag once;
  std::call_once(once, [] {
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGTERM);
    sigaddset(&set, SIGHUP);  // a remote component's ssh session hung up (nrmc-launch's ssh hosts)
    pthread_sigmask(SIG_BLOCK, &set, nullptr);
    std::thread signal_thread(SignalThread, set);
    g_signal_thread = signal_thread.native_handle();
    signal_thread.detach();
    struct sigaction sa {};
    sa.sa_sigaction = ForwardToSignalThread;
    sigfillset(&sa.sa_mask);
    sa.sa_flags = SA_RESTART | SA_SIGINFO;
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) sigaction(sig, &sa, nullptr);
  });
}

int ShutdownSignal() { return Registry().signal.load(); }

std::string ShutdownSignalDescription() {
  GuardRegistry& r = Registry();
  std::lock_guard<std::mutex> lock(r.mu);
  return r.description;
}

Loop::Loop(const Participant& participant) : participant_(participant) {
  init_status_ = Init();
  default_timer_ = NewTimer();
}

Status Loop::Init() {
  const dds_entity_t ws = dds_create_waitset(participant_.get());
  if (ws < 0) return DdsCheck(ws, "dds_create_waitset");
  waitset_ = Entity(ws);
  const dds_entity_t g = dds_create_guardcondition(participant_.get());
  if (g < 0) return DdsCheck(g, "dds_create_guardcondition");
  guard_ = Entity(g);
  NRMC_DDS_CHECK(dds_waitset_attach(ws, g, 0), "dds_waitset_attach(guard)");
  GuardRegistry& r = Registry();
  std::lock_guard<std::mutex> lock(r.mu);
  r.guards.push_back(g);
  if (r.signal != 0) dds_set_guardcondition(g, true);  // a signal came before this loop existed
  return Status::Ok();
}

Loop::~Loop() {
  GuardRegistry& r = Registry();
  std::lock_guard<std::mutex> lock(r.mu);
  r.guards.erase(std::remove(r.guards.begin(), r.guards.end(), guard_.get()), r.guards.end());
}

Status Loop::Watch(dds_entity_t reader, Handler on_data) {
  NRMC_RETURN_IF_ERROR(init_status_);
  const dds_entity_t rc = dds_create_readcondition(reader, DDS_ANY_STATE);
  if (rc < 0) return DdsCheck(rc, "dds_create_readcondition");
  conditions_.emplace_back(Entity(rc), std::move(on_data));
  NRMC_DDS_CHECK(dds_waitset_attach(waitset_.get(), rc, static_cast<dds_attach_t>(conditions_.size())),
                 "dds_waitset_attach(reader)");
  return Status::Ok();
}

Loop::Timer Loop::NewTimer() {
  timers_.emplace_back();
  return Timer(timers_.size() - 1, this);
}

void Loop::Timer::Set(dds_time_t when, Handler on_timer) {
  if (loop_ == nullptr) return;
  TimerSlot& slot = loop_->timers_[slot_];
  slot.at = on_timer ? when : DDS_NEVER;
  slot.handler = std::move(on_timer);
}

bool Loop::Timer::armed() const { return loop_ != nullptr && loop_->timers_[slot_].at != DDS_NEVER; }

dds_time_t Loop::NextDeadline() const {
  dds_time_t next = DDS_NEVER;
  for (const TimerSlot& t : timers_) next = std::min(next, t.at);
  return next;
}

Status Loop::FireDue() {
  for (;;) {
    // The earliest due timer first; a handler may arm any timer again.
    const dds_time_t now = dds_time();
    size_t due = timers_.size();
    for (size_t i = 0; i < timers_.size(); ++i)
      if (timers_[i].at != DDS_NEVER && timers_[i].at <= now && (due == timers_.size() || timers_[i].at < timers_[due].at))
        due = i;
    if (due == timers_.size()) return Status::Ok();
    Handler h = std::move(timers_[due].handler);
    timers_[due].at = DDS_NEVER;
    timers_[due].handler = nullptr;
    if (h) NRMC_RETURN_IF_ERROR(h());
    if (stop_requested_) return Status::Ok();
  }
}

void Loop::Stop() {
  stop_requested_ = true;
  if (guard_) dds_set_guardcondition(guard_.get(), true);
}

Status Loop::Run() {
  NRMC_RETURN_IF_ERROR(init_status_);
  // Every entity exists: the loop thread drops one below the DDS threads (runtime/scheduling.h).
  NRMC_RETURN_IF_ERROR(EnterLoopScheduling());
  std::vector<dds_attach_t> triggered(conditions_.size() + 1);
  while (!stop_requested_) {
    const dds_return_t n =
        dds_waitset_wait_until(waitset_.get(), triggered.data(), triggered.size(), NextDeadline());
    if (n < 0) return DdsCheck(n, "dds_waitset_wait_until");
    bool guard = false;
    for (dds_return_t i = 0; i < n; ++i) {
      const dds_attach_t a = triggered[static_cast<size_t>(i)];
      if (a == 0) {
        guard = true;
        continue;
      }
      NRMC_RETURN_IF_ERROR(conditions_[static_cast<size_t>(a - 1)].second());
      if (stop_requested_) break;
    }
    if (guard) {
      bool t = false;
      dds_read_guardcondition(guard_.get(), &t);
      if (t && (ShutdownSignal() != 0 || stop_requested_)) break;
    }
    NRMC_RETURN_IF_ERROR(FireDue());
  }
  return Status::Ok();
}

namespace {
void Poll(Loop::Timer timer, std::function<bool()> ready, Loop::Handler then, double period_s) {
  if (ready()) {
    timer.Set(dds_time(), std::move(then));
    return;
  }
  timer.Set(dds_time() + static_cast<dds_duration_t>(period_s * 1e9),
            [timer, ready = std::move(ready), then = std::move(then), period_s]() mutable {
              Poll(timer, std::move(ready), std::move(then), period_s);
              return Status::Ok();
            });
}
void Tick(Loop::Timer timer, double period_s, Loop::Handler on_tick) {
  timer.Set(dds_time() + static_cast<dds_duration_t>(period_s * 1e9),
            [timer, period_s, on_tick = std::move(on_tick)]() mutable {
              NRMC_RETURN_IF_ERROR(on_tick());
              Tick(timer, period_s, std::move(on_tick));
              return Status::Ok();
            });
}
}  // namespace

void Every(Loop* loop, double period_s, Loop::Handler on_tick) {
  Tick(loop->NewTimer(), period_s, std::move(on_tick));
}

void WhenReady(Loop* loop, std::function<bool()> ready, Loop::Handler then, double period_s) {
  Poll(loop->NewTimer(), std::move(ready), std::move(then), period_s);
}

}  // namespace nrmc::runtime
