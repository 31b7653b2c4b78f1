// What nrmc-monitor prints for ps, topics, hz and latency, from plain data
// (a discovery snapshot, status samples, statistics). Pure, no DDS: the
// subcommands gather the data (commands.cc) and these functions lay it out.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "monitor/stats.h"
#include "runtime/builtin.h"
#include "runtime/types.h"

namespace nrmc::monitor {

// A component's last status sample (nrmc/system/status).
struct StatusInfo {
  std::string component;
  int64_t pid = 0;
  std::string host;  // as the component wrote it (gethostname; discovery's nrmc.host may differ)
  nrmc_system_ComponentState state = nrmc_system_STATE_STARTING;
  std::string detail;
  uint64_t frames = 0, dropped = 0;
};
StatusInfo ToStatusInfo(const nrmc_system_ComponentStatus& m);

// Columns laid out with two spaces between them; `right` marks the right-aligned ones.
std::string FormatTable(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows,
                        const std::vector<bool>& right = {});

// ---- ps ---------------------------------------------------------------------

struct PsRow {
  std::string host;
  int64_t pid = -1;
  std::string component;
  std::optional<StatusInfo> status;  // from the participant's status writer, if it has one
};
// One row per participant but `self`, sorted by host, component, pid.
// `statuses`: the last status sample of each status writer, by its
// publication handle (= the writer's handle in the snapshot).
std::vector<PsRow> PsRows(const runtime::DiscoverySnapshot& s, uint64_t self,
                          const std::map<uint64_t, StatusInfo>& statuses);
// HOST PID COMPONENT STATE FRAMES DROPPED DETAIL.
std::string FormatPs(const std::vector<PsRow>& rows);

// ---- topics -----------------------------------------------------------------

// "camera-sim@vm (pid 4242)"; "?@?" while its participant is unknown.
std::string EndpointLabel(const runtime::DiscoverySnapshot& s, const runtime::EndpointInfo& e);
// "nrmc/x: incompatible QoS between writer A and reader B: reliability: writer offers ..., reader requests ...; ..."
std::string IncompatibilityText(const std::string& topic, const std::string& writer, const std::string& reader,
                                const std::vector<runtime::QosMismatch>& reasons);
// The reasons writer `w` does not serve reader `r`: a different type name, then the QoS rules.
std::vector<runtime::QosMismatch> PairProblems(const runtime::EndpointInfo& w, const runtime::EndpointInfo& r);

// The warnings of `topics` (endpoints of `self` left out): every
// incompatible writer/reader pair, then (informational) every topic with
// writers but no readers or readers but no writers.
std::vector<std::string> TopicWarnings(const runtime::DiscoverySnapshot& s, uint64_t self);
// Every topic with its type, writers and readers (component, host, pid,
// QoS; `verbose`: every policy and the GUIDs), then WARNINGS.
std::string FormatTopics(const runtime::DiscoverySnapshot& s, uint64_t self, bool verbose);

// ---- hz ---------------------------------------------------------------------

// "nrmc/camera/image: 100.02 Hz  (min 9.8 ms  max 10.3 ms  std 0.1 ms  window 500)".
std::string FormatHzLine(const std::string& topic, const RateStats& r);
// "nrmc-monitor hz: nrmc/camera/image: mean 99.98 Hz over 4.99 s (500 samples; ...)", plus
// "; frames F..L, N not received" when the samples carry frame numbers (`frames` not null or empty).
std::string FormatHzSummary(const std::string& topic, const RateStats& r, const FrameCoverage* frames = nullptr);

// ---- latency ----------------------------------------------------------------

struct LatencyRow {
  std::string topic;
  Distribution source_ms;   // source timestamp -> reception
  bool has_stamps = false;  // the type carries Stamps
  Distribution capture_ms;  // Stamps.capture_ns -> reception
};
std::string FormatLatency(const std::vector<LatencyRow>& rows, double duration_s);

}  // namespace nrmc::monitor
