#include "runtime/loop.h"

#include <pthread.h>
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <mutex>
#include <thread>

#include "runtime/dds_error.h"

namespace nrmc::runtime {
namespace {

// The guard conditions of live loops, triggered by the signal thread.
struct GuardRegistry {
  std::mutex mu;
  std::vector<dds_entity_t> guards;
  std::atomic<int> signal{0};
};
GuardRegistry& Registry() {
  static GuardRegistry* r = new GuardRegistry;  // never destroyed: the signal thread may outlive main
  return *r;
}

void SignalThread(sigset_t set) {
  for (;;) {
    int sig = 0;
    if (sigwait(&set, &sig) != 0) continue;
    GuardRegistry& r = Registry();
    r.signal = sig;
    std::lock_guard<std::mutex> lock(r.mu);
    for (dds_entity_t g : r.guards) dds_set_guardcondition(g, true);
  }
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
    std::thread(SignalThread, set).detach();
  });
}

int ShutdownSignal() { return Registry().signal.load(); }

Loop::Loop(const Participant& participant) : participant_(participant) { init_status_ = Init(); }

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

void Loop::SetTimer(dds_time_t when, Handler on_timer) {
  timer_at_ = when;
  timer_ = std::move(on_timer);
}

void Loop::Stop() {
  stop_requested_ = true;
  if (guard_) dds_set_guardcondition(guard_.get(), true);
}

Status Loop::Run() {
  NRMC_RETURN_IF_ERROR(init_status_);
  std::vector<dds_attach_t> triggered(conditions_.size() + 1);
  while (!stop_requested_) {
    const dds_return_t n =
        dds_waitset_wait_until(waitset_.get(), triggered.data(), triggered.size(), timer_at_);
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
    if (timer_at_ != DDS_NEVER && dds_time() >= timer_at_) {
      timer_at_ = DDS_NEVER;
      Handler h = std::move(timer_);
      timer_ = nullptr;
      if (h) NRMC_RETURN_IF_ERROR(h());
    }
  }
  return Status::Ok();
}

void WhenReady(Loop* loop, std::function<bool()> ready, Loop::Handler then, double period_s) {
  if (ready()) {
    loop->SetTimer(dds_time(), std::move(then));
    return;
  }
  loop->SetTimer(dds_time() + static_cast<dds_duration_t>(period_s * 1e9),
                 [loop, ready = std::move(ready), then = std::move(then), period_s]() mutable {
                   WhenReady(loop, std::move(ready), std::move(then), period_s);
                   return Status::Ok();
                 });
}

}  // namespace nrmc::runtime
