#include "runtime/component.h"

#include <malloc.h>

namespace nrmc::runtime {

RunQos RunQosOf(const config::Run& run) {
  return {run.clock() == config::REALTIME, run.stale_twist_s(), run.rate_hz()};
}

Component::Component(const Participant& participant, std::string name, RunQos run)
    : participant_(participant), loop_(participant), name_(std::move(name)), run_(run) {}

Status Component::Start() {
  NRMC_ASSIGN_OR_RETURN(StatusReporter status, StatusReporter::Create(participant_, name_));
  status_.emplace(std::move(status));
  return Init();
}

Status Component::Run() {
  // glibc keeps the pages a stall's backlog of samples used (freed, but inside
  // arenas: each Cyclone thread allocates in its own) and RSS stepped up at every
  // stall of a loaded machine, 1-3 MB/h, while the heap in use stayed flat
  // (docs/design.md, "Long runs"). malloc_trim hands the free pages back to the
  // kernel; every 10 s on this loop's thread (~0.1 ms for these heaps).
  Every(&loop_, 10.0, [] {
    (void)malloc_trim(0);
    return Status::Ok();
  });
  WhenReady(
      &loop_, [this] { return Ready(); },
      [this] {
        NRMC_RETURN_IF_ERROR(status().Set(nrmc_system_STATE_READY, ReadyDetail(), ReadyProgress()));
        return OnReady();
      });
  Status loop_status = loop_.Run();
  SaySkipped();
  return AfterLoop(std::move(loop_status));
}

void Component::SaySkipped() const {
  if (!run_.realtime) return;
  for (const auto& [input, order] : skip_reports_) {
    const uint64_t seen = order->accepted(), skipped = order->skipped();
    char line[320];
    std::snprintf(line, sizeof(line),
                  "%s: %s: %llu frames taken, %llu never came between them (%.3f %%: a newer frame came before "
                  "the last was taken, or the sender skipped them)",
                  name_.c_str(), input.c_str(), static_cast<unsigned long long>(seen),
                  static_cast<unsigned long long>(skipped),
                  seen + skipped > 0 ? 100.0 * static_cast<double>(skipped) / static_cast<double>(seen + skipped) : 0.0);
    Say(line);
  }
}

void Component::Say(const std::string& line) const {
  std::printf("%s\n", line.c_str());
  std::fflush(stdout);
}

}  // namespace nrmc::runtime
