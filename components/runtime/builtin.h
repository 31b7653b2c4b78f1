// Discovery as the DDS built-in topics show it, for tools (nrmc-monitor):
// who is in the domain (DCPSParticipant: each participant's entity name and
// properties, ours and Cyclone's) and which writers and readers exist
// (DCPSPublication / DCPSSubscription: topic, type, owner, QoS), plus the DDS
// rules that decide whether a writer's offered QoS serves a reader's
// requested QoS (request/offered, "RxO").
//
// The QoS summary, the compatibility rules, the property fallbacks and the
// snapshot are plain data and pure functions (unit-tested without DDS).
// DiscoveryReader owns the three built-in readers and turns their samples
// into events; TapReader reads one of our topics with a QoS chosen by the
// tool (not the project's profiles: a tool's reader must match writers of
// any profile). Objects are not thread-safe.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <dds/dds.h>

#include "core/status.h"
#include "runtime/dds_error.h"
#include "runtime/endpoint.h"
#include "runtime/entity.h"
#include "runtime/participant.h"
#include "runtime/qos.h"

namespace nrmc::runtime {

// Participant properties every nrmc participant advertises (Participant::Create).
inline constexpr const char* kPropertyComponent = "nrmc.component";  // the participant (component) name
inline constexpr const char* kPropertyHost = "nrmc.host";            // NRMC_HOST, else gethostname()
// Cyclone's own participant properties (it sets them only when the
// application sets no property of its own, so Participant::Create sets them too).
inline constexpr const char* kPropertyCycloneHostname = "__Hostname";
inline constexpr const char* kPropertyCyclonePid = "__Pid";
inline constexpr const char* kPropertyCycloneProcessName = "__ProcessName";

// The host name a participant advertises: `nrmc_host` (the value of env
// NRMC_HOST, may be null) when set and non-empty, else `system_hostname`.
// Multi-host runs in network namespaces share one kernel hostname, so the
// launcher names each host through NRMC_HOST.
std::string ChooseHostName(const char* nrmc_host, const std::string& system_hostname);
// ChooseHostName(getenv("NRMC_HOST"), gethostname()).
std::string LocalHostName();

// ---- QoS, as far as matching and tools care --------------------------------

// Kinds are ordered weakest first: the RxO rules compare them.
enum class ReliabilityKind { kBestEffort, kReliable };
enum class DurabilityKind { kVolatile, kTransientLocal, kTransient, kPersistent };
enum class HistoryKind { kKeepLast, kKeepAll };
enum class LivelinessKind { kAutomatic, kManualByParticipant, kManualByTopic };
enum class OwnershipKind { kShared, kExclusive };
enum class DestinationOrderKind { kByReceptionTimestamp, kBySourceTimestamp };
enum class PresentationScope { kInstance, kTopic, kGroup };

inline constexpr int64_t kInfiniteNs = INT64_MAX;  // DDS_INFINITY

// One endpoint's QoS. The defaults are the DDS defaults of a reader; a
// writer differs only in reliability (WriterDefaults).
struct QosSummary {
  ReliabilityKind reliability = ReliabilityKind::kBestEffort;
  DurabilityKind durability = DurabilityKind::kVolatile;
  HistoryKind history = HistoryKind::kKeepLast;
  int32_t depth = 1;
  int64_t deadline_ns = kInfiniteNs;
  int64_t latency_budget_ns = 0;
  LivelinessKind liveliness = LivelinessKind::kAutomatic;
  int64_t lease_ns = kInfiniteNs;
  OwnershipKind ownership = OwnershipKind::kShared;
  int32_t ownership_strength = 0;  // writers; not an RxO policy
  DestinationOrderKind destination_order = DestinationOrderKind::kByReceptionTimestamp;
  PresentationScope presentation = PresentationScope::kInstance;
  bool coherent_access = false;
  bool ordered_access = false;
  int64_t lifespan_ns = kInfiniteNs;  // writers; not an RxO policy
  std::vector<std::string> partitions;       // empty: the default partition ""
  std::vector<int16_t> data_representation;  // XCDR ids (0 XCDR1, 2 XCDR2); empty: not given (XCDR1)

  static QosSummary ReaderDefaults() { return {}; }
  static QosSummary WriterDefaults() {
    QosSummary q;
    q.reliability = ReliabilityKind::kReliable;
    return q;
  }
};

const char* Name(ReliabilityKind k);       // "best-effort", "reliable"
const char* Name(DurabilityKind k);        // "volatile", "transient-local", ...
const char* Name(LivelinessKind k);        // "automatic", "manual-by-participant", ...
const char* Name(OwnershipKind k);         // "shared", "exclusive"
const char* Name(DestinationOrderKind k);  // "by-reception-timestamp", "by-source-timestamp"
const char* Name(PresentationScope k);     // "instance", "topic", "group"
// "infinite", "0", "250 us", "50 ms", "1.5 s".
std::string FormatDuration(int64_t ns);
// "keep-last 16" or "keep-all".
std::string DescribeHistory(const QosSummary& q);
// The policies that tell our profiles apart, plus any non-default RxO
// policy: "reliable, transient-local, keep-last 1, liveliness automatic 3 s".
std::string DescribeQosShort(const QosSummary& q);
// Every policy of the summary, one "name value" per policy, ", "-separated.
std::string DescribeQosFull(const QosSummary& q);

// The QoS of a DDS entity (or of a built-in topic sample). Policies the QoS
// does not carry keep the defaults of the endpoint kind (writer or reader).
QosSummary SummarizeQos(const dds_qos_t* qos, bool writer);

// Why a writer cannot serve a reader: one policy, both sides.
struct QosMismatch {
  std::string policy;     // "reliability", "durability", "deadline", ...
  std::string offered;    // the writer's value
  std::string requested;  // the reader's value
};
// "reliability: writer offers best-effort, reader requests reliable".
std::string Describe(const QosMismatch& m);

// The reasons a writer offering `offered` cannot serve a reader requesting
// `requested` (DDS 1.4 §2.2.3: the RxO policies reliability, durability,
// deadline, latency budget, liveliness (kind and lease), ownership,
// destination order and presentation (scope, coherent, ordered access); plus
// the two other reasons a pair with equal topic and type never matches:
// no common partition, and a data representation the reader does not
// accept). Empty: compatible.
std::vector<QosMismatch> CheckQosCompatibility(const QosSummary& offered, const QosSummary& requested);

// ---- discovery data --------------------------------------------------------

// A participant as DCPSParticipant shows it.
struct ParticipantInfo {
  uint64_t handle = 0;  // its instance handle in DCPSParticipant (endpoints refer to it)
  std::string guid;     // 32 hex digits
  std::string entity_name;
  std::map<std::string, std::string> properties;
};
// Where it runs: nrmc.host, else Cyclone's __Hostname, else "?".
std::string ParticipantHost(const ParticipantInfo& p);
// What it is: nrmc.component, else its entity name, else __ProcessName, else "?".
std::string ParticipantComponent(const ParticipantInfo& p);
// Its process: __Pid when it is a positive integer, else -1.
int64_t ParticipantPid(const ParticipantInfo& p);

// A writer (DCPSPublication) or reader (DCPSSubscription).
struct EndpointInfo {
  uint64_t handle = 0;              // instance handle (= the publication_handle of its samples at a reader)
  uint64_t participant_handle = 0;  // ParticipantInfo::handle of its participant
  std::string guid, participant_guid;
  std::string topic, type;
  bool writer = false;
  QosSummary qos;
};

// One change seen on a built-in topic.
struct DiscoveryEvent {
  enum class Kind { kParticipant, kWriter, kReader };
  Kind kind = Kind::kParticipant;
  bool alive = true;               // false: the entity is gone (disposed: deleted or lease expired)
  uint64_t handle = 0;             // its instance handle
  int64_t source_timestamp_ns = 0; // the sample's; a lease expiry removes a participant and its
                                   // endpoints with one and the same timestamp
  ParticipantInfo participant;     // kParticipant and alive
  EndpointInfo endpoint;           // kWriter/kReader and alive
};

// The entities alive now, from the events applied so far (pure).
struct DiscoverySnapshot {
  std::map<uint64_t, ParticipantInfo> participants;  // by handle
  std::map<uint64_t, EndpointInfo> writers, readers;  // by handle
  // Applies one event (a repeated "alive" replaces the entry: a QoS change).
  void Apply(const DiscoveryEvent& e);
  // The participant of an endpoint, or nullptr while it is not known.
  const ParticipantInfo* Owner(const EndpointInfo& e) const;
};

// The built-in readers of one participant: everything discovered in its
// domain, its own entities included (see self_handle to leave them out).
class DiscoveryReader {
 public:
  DiscoveryReader() = default;
  // Errors: a failing dds_create_reader.
  static Result<DiscoveryReader> Create(const Participant& p);
  // Takes every pending change: participants first, then writers, then
  // readers (each in reception order); the built-in readers of local
  // participants (DCPS* topics) are left out. Errors: a failing dds_take.
  Result<std::vector<DiscoveryEvent>> Take();
  // The readers, for a waitset (Loop::Watch).
  dds_entity_t participant_reader() const { return participants_.get(); }
  dds_entity_t publication_reader() const { return publications_.get(); }
  dds_entity_t subscription_reader() const { return subscriptions_.get(); }
  // The owning participant's instance handle and GUID, as discovery shows them.
  uint64_t self_handle() const { return self_handle_; }
  const std::string& self_guid() const { return self_guid_; }

 private:
  Entity participants_, publications_, subscriptions_;
  std::set<uint64_t> builtin_endpoints_;  // handles of local built-in readers (left out)
  uint64_t self_handle_ = 0;
  std::string self_guid_;
};

// Takes everything discovered within `seconds` (a Loop timer; a shutdown
// signal ends the wait early) into a snapshot. Errors: a failing dds_* call.
Result<DiscoverySnapshot> DiscoverFor(const Participant& p, DiscoveryReader* reader, double seconds);

// ---- reading our topics with a tool's QoS ----------------------------------

// A tool's reader QoS. The defaults (best-effort, volatile, keep-last 64,
// deadline/liveliness/latency budget unset = infinite/automatic/0) are the
// weakest request, which every writer of any profile serves.
struct TapQos {
  bool reliable = false;
  bool transient_local = false;  // gets a latched topic's last sample (needs reliable too)
  int depth = 64;                // keep-last depth: room for a burst before the tool takes
};
Qos MakeTapQos(const TapQos& tap);
QosSummary SummarizeTapQos(const TapQos& tap);

// When a sample was taken: CLOCK_REALTIME (as dds_time(), the clock of
// source timestamps) and CLOCK_MONOTONIC (for rates).
struct Received {
  int64_t wall_ns = 0;
  int64_t mono_ns = 0;
};

// A Reader<T> with a tool's QoS whose Take also says when the samples were taken.
template <typename T>
class TapReader {
 public:
  TapReader() = default;
  // Errors: a failing dds_* call, naming the topic.
  static Result<TapReader> Create(const Participant& p, const std::string& topic, const TapQos& tap) {
    NRMC_ASSIGN_OR_RETURN(Reader<T> r, Reader<T>::Create(p, topic, MakeTapQos(tap)));
    return TapReader(std::move(r));
  }
  // Takes everything available: f(const T&, const dds_sample_info_t&,
  // const Received&) for each valid sample, in order (the samples of one call
  // share one reception time). Returns their number.
  template <typename F>
  Result<int> Take(F&& f) {
    const Received when{dds_time(), std::chrono::duration_cast<std::chrono::nanoseconds>(
                                        std::chrono::steady_clock::now().time_since_epoch())
                                        .count()};
    return reader_.Take([&](const T& sample, const dds_sample_info_t& info) { f(sample, info, when); });
  }
  // Writers currently matched.
  int Matched() const { return reader_.Matched(); }
  dds_entity_t get() const { return reader_.get(); }
  const std::string& topic() const { return reader_.topic(); }

 private:
  explicit TapReader(Reader<T> reader) : reader_(std::move(reader)) {}
  Reader<T> reader_;
};

}  // namespace nrmc::runtime
