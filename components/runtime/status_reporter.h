// A component's status on the status topic (state, progress, counters, last
// warning), written with automatic liveliness so tools and the launcher see
// a dead process. Malformed input is counted here: every drop is a counted,
// rate-limited warning on stderr and on the topic. Not thread-safe.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "core/json.h"
#include "core/status.h"
#include "runtime/frame_order.h"
#include "runtime/messages.h"
#include "runtime/types.h"

namespace nrmc::runtime {

// Why a sample was refused (counted per reason and topic).
enum class Refusal {
  kMalformed,  // its content failed the checks (runtime/messages.h)
  kWriter,     // its writer is not the topic's table writer (runtime/writer_identity.h)
  kFrame,      // a frame that cannot be the next: future, or older than the last
  kEnvelope,   // a twist outside the safety envelope
  kOther,      // a stage refused what the sample asked for
};
const char* RefusalName(Refusal r);  // "malformed", "writer", "frame", "envelope", "other"
// "STARTING", "READY", "RUNNING", "DEGRADED", "STOPPING", "FAILED".
const char* StateName(nrmc_system_ComponentState state);

// The run's start gate over the status topic: every component of `names` has
// reported a state other than STARTING and FAILED (camera-sim's and the video
// source's await_components).
template <typename Names>
bool PeersReady(const std::map<std::string, nrmc_system_ComponentState>& peers, const Names& names) {
  for (const std::string& name : names) {
    auto it = peers.find(name);
    if (it == peers.end() || it->second == nrmc_system_STATE_STARTING || it->second == nrmc_system_STATE_FAILED)
      return false;
  }
  return true;
}

class StatusReporter {
 public:
  static Result<StatusReporter> Create(const Participant& participant, const std::string& component);

  // Sets the state and a human-readable detail; published at once.
  Status Set(nrmc_system_ComponentState state, const std::string& detail, double progress = -1);
  // One processed frame; publishes at most every 0.5 s.
  Status CountFrame();
  // A refused sample of `topic` (empty: none in particular): counted per
  // reason and topic, logged (the first 10, then every 100th, or always when
  // `always_log`: a new writer is named once), published.
  Status Refuse(Refusal reason, const std::string& topic, const std::string& warning, bool always_log = false);
  // Refuse(kOther, "", warning).
  Status Drop(const std::string& warning) { return Refuse(Refusal::kOther, "", warning); }
  uint64_t dropped() const { return dropped_; }
  // Every refusal so far by (reason, topic).
  const std::map<std::pair<Refusal, std::string>, uint64_t>& refusals() const { return refusals_; }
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
  std::map<std::pair<Refusal, std::string>, uint64_t> refusals_;
  int64_t last_publish_ns_ = 0;
};

// The status topic's port (used by writers and by tools that read it).
Port StatusPort();

// What one component refused, as its status says (docs/design.md, "Metric": the summary).
struct ComponentDrops {
  std::string component;
  uint64_t dropped = 0;
  std::map<std::string, uint64_t> refused;  // "<topic> <reason>" ("<reason>" without a topic) -> count
};
ComponentDrops DropsOf(const nrmc_system_ComponentStatus& s);
ComponentDrops DropsOf(const StatusReporter& r);
// Adds to a run summary "dropped_samples" (the sum over `drops`) and
// "dropped_by_component" (each component's total and refusals), and to
// `text` a line naming who dropped what.
void AddDropsToSummary(const std::vector<ComponentDrops>& drops, JsonObject* json, std::string* text);

// Counts the samples `admission` (may be null) refuses on `status` (kWriter).
void CountRefusedWriters(WriterAdmission* admission, StatusReporter& status);
template <typename T>
void CountRefusedWriters(Reader<T>& reader, StatusReporter& status) {
  CountRefusedWriters(reader.admission(), status);
}

// Takes every sample of `reader` and converts it with `convert` (sample ->
// Result<Out>); a sample that fails is dropped with a counted warning
// "<what>: <reason>" (kMalformed on the reader's topic) and the rest go on.
// Errors: only a failing dds_take.
template <typename T, typename Convert>
auto TakeChecked(Reader<T>& reader, StatusReporter& status, const std::string& what, Convert&& convert)
    -> Result<std::vector<typename std::invoke_result_t<Convert, const T&>::value_type>> {
  using Out = typename std::invoke_result_t<Convert, const T&>::value_type;
  std::vector<Out> out;
  auto taken = reader.Take([&](const T& sample, const dds_sample_info_t&) {
    auto converted = convert(sample);
    if (converted.ok()) {
      out.push_back(std::move(converted).value());
    } else {
      (void)status.Refuse(Refusal::kMalformed, reader.topic(), what + ": " + converted.status().message());
    }
  });
  if (!taken.ok()) return taken.status();
  return out;
}

// The frames of `frames` that can be the next (`order`); the others are
// refused (kFrame on `topic`, "<what>: <why>"). frame_of(const F&) -> uint64_t.
template <typename F, typename FrameOf>
std::vector<F> KeepInOrder(std::vector<F> frames, FrameOrder* order, int64_t now_ns, StatusReporter& status,
                           const std::string& topic, const char* what, FrameOf&& frame_of) {
  std::vector<F> kept;
  kept.reserve(frames.size());
  for (F& f : frames) {
    if (std::optional<std::string> why = order->Check(frame_of(f), now_ns)) {
      (void)status.Refuse(Refusal::kFrame, topic, std::string(what) + ": " + *why);
      continue;
    }
    kept.push_back(std::move(f));
  }
  return kept;
}

// Feature frames from `reader` with their `stamp` (e.g. &Stamps::predictor_in_ns)
// (if not null) set to the time they were taken. *points > 0 requires that many
// points; *points <= 0 is set by the first valid sample, so the rest of the
// same batch is already held to it. With an `order`, a frame that cannot be
// the next is refused (kFrame).
Result<std::vector<FeatureFrame>> TakeFeatureFrames(Reader<nrmc_vision_Features>& reader, StatusReporter& status,
                                                    int* points, int64_t nrmc_common_Stamps::*stamp,
                                                    FrameOrder* order = nullptr);

}  // namespace nrmc::runtime
