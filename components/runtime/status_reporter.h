// A component's status on the status topic (state, progress, counters, last
// warning), written with automatic liveliness so tools and the launcher see
// a dead process. Malformed input is counted here: every drop is a counted,
// rate-limited warning on stderr and on the topic. Not thread-safe.
#pragma once

#include <cstdint>
#include <string>

#include "core/status.h"
#include "runtime/types.h"

namespace nrmc::runtime {

class StatusReporter {
 public:
  static Result<StatusReporter> Create(const Participant& participant, const std::string& component);

  // Sets the state and a human-readable detail; published at once.
  Status Set(nrmc_system_ComponentState state, const std::string& detail, double progress = -1);
  // One processed frame; publishes at most every 0.5 s.
  Status CountFrame();
  // A dropped sample: counted, logged (the first 10, then every 100th), published.
  Status Drop(const std::string& warning);
  uint64_t dropped() const { return dropped_; }
  uint64_t frames() const { return frames_; }
  const std::string& component() const { return component_; }

 private:
  StatusReporter(Writer<nrmc_system_ComponentStatus> w, std::string component);
  Status Publish();
  Writer<nrmc_system_ComponentStatus> writer_;
  std::string component_, host_, detail_, last_warning_;
  nrmc_system_ComponentState state_ = nrmc_system_STATE_STARTING;
  double progress_ = -1;
  uint64_t frames_ = 0, dropped_ = 0;
  int64_t last_publish_ns_ = 0;
};

// The status topic's port (used by writers and by tools that read it).
Port StatusPort();

}  // namespace nrmc::runtime
