#include "runtime/builtin.h"

#include <fnmatch.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "runtime/loop.h"

namespace nrmc::runtime {

std::string ChooseHostName(const char* nrmc_host, const std::string& system_hostname) {
  if (nrmc_host != nullptr && *nrmc_host != '\0') return nrmc_host;
  return system_hostname;
}

std::string LocalHostName() {
  char host[256] = "";
  if (gethostname(host, sizeof(host) - 1) != 0) host[0] = '\0';
  return ChooseHostName(std::getenv("NRMC_HOST"), host);
}

// ---- names and descriptions -------------------------------------------------

const char* Name(ReliabilityKind k) { return k == ReliabilityKind::kReliable ? "reliable" : "best-effort"; }

const char* Name(DurabilityKind k) {
  switch (k) {
    case DurabilityKind::kVolatile: return "volatile";
    case DurabilityKind::kTransientLocal: return "transient-local";
    case DurabilityKind::kTransient: return "transient";
    case DurabilityKind::kPersistent: return "persistent";
  }
  return "?";
}

const char* Name(LivelinessKind k) {
  switch (k) {
    case LivelinessKind::kAutomatic: return "automatic";
    case LivelinessKind::kManualByParticipant: return "manual-by-participant";
    case LivelinessKind::kManualByTopic: return "manual-by-topic";
  }
  return "?";
}

const char* Name(OwnershipKind k) { return k == OwnershipKind::kExclusive ? "exclusive" : "shared"; }

const char* Name(DestinationOrderKind k) {
  return k == DestinationOrderKind::kBySourceTimestamp ? "by-source-timestamp" : "by-reception-timestamp";
}

const char* Name(PresentationScope k) {
  switch (k) {
    case PresentationScope::kInstance: return "instance";
    case PresentationScope::kTopic: return "topic";
    case PresentationScope::kGroup: return "group";
  }
  return "?";
}

std::string FormatDuration(int64_t ns) {
  if (ns == kInfiniteNs) return "infinite";
  if (ns == 0) return "0";
  char buf[48];
  const double v = static_cast<double>(ns);
  if (ns % 1000000000 == 0 || ns >= 10000000000LL) {
    std::snprintf(buf, sizeof buf, "%g s", v / 1e9);
  } else if (ns >= 1000000) {
    std::snprintf(buf, sizeof buf, "%g ms", v / 1e6);
  } else if (ns >= 1000) {
    std::snprintf(buf, sizeof buf, "%g us", v / 1e3);
  } else {
    std::snprintf(buf, sizeof buf, "%" PRId64 " ns", ns);
  }
  return buf;
}

std::string DescribeHistory(const QosSummary& q) {
  return q.history == HistoryKind::kKeepAll ? "keep-all" : "keep-last " + std::to_string(q.depth);
}

namespace {

std::string JoinPartitions(const std::vector<std::string>& p) {
  if (p.empty()) return "\"\"";
  std::string out;
  for (const std::string& s : p) out += (out.empty() ? "" : " ") + ("\"" + s + "\"");
  return out;
}

std::string DescribePresentation(const QosSummary& q) {
  std::string s = Name(q.presentation);
  if (q.coherent_access) s += " coherent";
  if (q.ordered_access) s += " ordered";
  return s;
}

std::string DescribeRepresentation(const std::vector<int16_t>& ids) {
  if (ids.empty()) return "XCDR1 (default)";
  std::string out;
  for (int16_t id : ids) {
    const std::string name = id == DDS_DATA_REPRESENTATION_XCDR1   ? "XCDR1"
                             : id == DDS_DATA_REPRESENTATION_XCDR2 ? "XCDR2"
                             : id == DDS_DATA_REPRESENTATION_XML   ? "XML"
                                                                   : std::to_string(id);
    out += (out.empty() ? "" : " ") + name;
  }
  return out;
}

std::string DescribeLiveliness(const QosSummary& q) {
  return std::string(Name(q.liveliness)) + " " + FormatDuration(q.lease_ns);
}

}  // namespace

std::string DescribeQosShort(const QosSummary& q) {
  std::string s = std::string(Name(q.reliability)) + ", " + Name(q.durability) + ", " + DescribeHistory(q);
  if (q.deadline_ns != kInfiniteNs) s += ", deadline " + FormatDuration(q.deadline_ns);
  if (q.liveliness != LivelinessKind::kAutomatic || q.lease_ns != kInfiniteNs)
    s += ", liveliness " + DescribeLiveliness(q);
  if (q.latency_budget_ns != 0) s += ", latency budget " + FormatDuration(q.latency_budget_ns);
  if (q.ownership != OwnershipKind::kShared) s += ", ownership exclusive";
  if (q.destination_order != DestinationOrderKind::kByReceptionTimestamp) s += ", by-source-timestamp";
  if (q.presentation != PresentationScope::kInstance || q.coherent_access || q.ordered_access)
    s += ", presentation " + DescribePresentation(q);
  if (!q.partitions.empty()) s += ", partition " + JoinPartitions(q.partitions);
  return s;
}

std::string DescribeQosFull(const QosSummary& q) {
  return std::string("reliability ") + Name(q.reliability) + ", durability " + Name(q.durability) + ", history " +
         DescribeHistory(q) + ", deadline " + FormatDuration(q.deadline_ns) + ", latency budget " +
         FormatDuration(q.latency_budget_ns) + ", liveliness " + DescribeLiveliness(q) + ", ownership " +
         Name(q.ownership) + (q.ownership == OwnershipKind::kExclusive ? " strength " + std::to_string(q.ownership_strength) : "") +
         ", destination order " + Name(q.destination_order) + ", presentation " + DescribePresentation(q) +
         ", lifespan " + FormatDuration(q.lifespan_ns) + ", partition " + JoinPartitions(q.partitions) +
         ", data representation " + DescribeRepresentation(q.data_representation);
}

std::string Describe(const QosMismatch& m) {
  return m.policy + ": writer offers " + m.offered + ", reader requests " + m.requested;
}

// ---- RxO -------------------------------------------------------------------

namespace {

bool IsWildcard(const std::string& p) { return p.find_first_of("*?[") != std::string::npos; }

// DDS partition matching: the sets share a name; a wildcard on one side
// matches a plain name on the other (two wildcards never match each other).
bool PartitionsMatch(const std::vector<std::string>& offered, const std::vector<std::string>& requested) {
  static const std::vector<std::string> kDefault = {""};
  const auto& w = offered.empty() ? kDefault : offered;
  const auto& r = requested.empty() ? kDefault : requested;
  for (const std::string& a : w) {
    for (const std::string& b : r) {
      const bool wa = IsWildcard(a), wb = IsWildcard(b);
      if (!wa && !wb && a == b) return true;
      if (wa && !wb && fnmatch(a.c_str(), b.c_str(), 0) == 0) return true;
      if (wb && !wa && fnmatch(b.c_str(), a.c_str(), 0) == 0) return true;
    }
  }
  return false;
}

}  // namespace

std::vector<QosMismatch> CheckQosCompatibility(const QosSummary& o, const QosSummary& r) {
  std::vector<QosMismatch> out;
  auto add = [&](const char* policy, std::string offered, std::string requested) {
    out.push_back({policy, std::move(offered), std::move(requested)});
  };
  // Each RxO rule: the offered value must be at least as strong as the requested one.
  if (o.reliability < r.reliability) add("reliability", Name(o.reliability), Name(r.reliability));
  if (o.durability < r.durability) add("durability", Name(o.durability), Name(r.durability));
  // Deadline and latency budget: the writer promises at most the period the reader can live with.
  if (o.deadline_ns > r.deadline_ns) add("deadline", FormatDuration(o.deadline_ns), FormatDuration(r.deadline_ns));
  if (o.latency_budget_ns > r.latency_budget_ns)
    add("latency budget", FormatDuration(o.latency_budget_ns), FormatDuration(r.latency_budget_ns));
  // Liveliness: a kind at least as strict (AUTOMATIC < MANUAL_BY_PARTICIPANT < MANUAL_BY_TOPIC) and a lease no longer.
  if (o.liveliness < r.liveliness || o.lease_ns > r.lease_ns)
    add("liveliness", DescribeLiveliness(o), DescribeLiveliness(r));
  if (o.ownership != r.ownership) add("ownership", Name(o.ownership), Name(r.ownership));
  if (o.destination_order < r.destination_order)
    add("destination order", Name(o.destination_order), Name(r.destination_order));
  if (o.presentation < r.presentation || (r.coherent_access && !o.coherent_access) ||
      (r.ordered_access && !o.ordered_access))
    add("presentation", DescribePresentation(o), DescribePresentation(r));
  if (!PartitionsMatch(o.partitions, r.partitions))
    add("partition", JoinPartitions(o.partitions), JoinPartitions(r.partitions));
  // A writer uses its first representation; the reader must accept it.
  const int16_t used = o.data_representation.empty() ? DDS_DATA_REPRESENTATION_XCDR1 : o.data_representation.front();
  const std::vector<int16_t> accepted =
      r.data_representation.empty() ? std::vector<int16_t>{DDS_DATA_REPRESENTATION_XCDR1} : r.data_representation;
  if (std::find(accepted.begin(), accepted.end(), used) == accepted.end())
    add("data representation", DescribeRepresentation({used}), DescribeRepresentation(accepted));
  return out;
}

// ---- reading QoS -----------------------------------------------------------

QosSummary SummarizeQos(const dds_qos_t* qos, bool writer) {
  QosSummary q = writer ? QosSummary::WriterDefaults() : QosSummary::ReaderDefaults();
  if (qos == nullptr) return q;
  {
    dds_reliability_kind_t k;
    dds_duration_t block;
    if (dds_qget_reliability(qos, &k, &block))
      q.reliability = k == DDS_RELIABILITY_RELIABLE ? ReliabilityKind::kReliable : ReliabilityKind::kBestEffort;
  }
  {
    dds_durability_kind_t k;
    if (dds_qget_durability(qos, &k)) {
      switch (k) {
        case DDS_DURABILITY_VOLATILE: q.durability = DurabilityKind::kVolatile; break;
        case DDS_DURABILITY_TRANSIENT_LOCAL: q.durability = DurabilityKind::kTransientLocal; break;
        case DDS_DURABILITY_TRANSIENT: q.durability = DurabilityKind::kTransient; break;
        case DDS_DURABILITY_PERSISTENT: q.durability = DurabilityKind::kPersistent; break;
      }
    }
  }
  {
    dds_history_kind_t k;
    int32_t depth = 0;
    if (dds_qget_history(qos, &k, &depth)) {
      q.history = k == DDS_HISTORY_KEEP_ALL ? HistoryKind::kKeepAll : HistoryKind::kKeepLast;
      q.depth = depth;
    }
  }
  {
    dds_duration_t d;
    if (dds_qget_deadline(qos, &d)) q.deadline_ns = d;
    if (dds_qget_latency_budget(qos, &d)) q.latency_budget_ns = d;
    if (dds_qget_lifespan(qos, &d)) q.lifespan_ns = d;
  }
  {
    dds_liveliness_kind_t k;
    dds_duration_t lease;
    if (dds_qget_liveliness(qos, &k, &lease)) {
      q.liveliness = k == DDS_LIVELINESS_MANUAL_BY_TOPIC         ? LivelinessKind::kManualByTopic
                     : k == DDS_LIVELINESS_MANUAL_BY_PARTICIPANT ? LivelinessKind::kManualByParticipant
                                                                 : LivelinessKind::kAutomatic;
      q.lease_ns = lease;
    }
  }
  {
    dds_ownership_kind_t k;
    if (dds_qget_ownership(qos, &k))
      q.ownership = k == DDS_OWNERSHIP_EXCLUSIVE ? OwnershipKind::kExclusive : OwnershipKind::kShared;
    int32_t strength = 0;
    if (dds_qget_ownership_strength(qos, &strength)) q.ownership_strength = strength;
  }
  {
    dds_destination_order_kind_t k;
    if (dds_qget_destination_order(qos, &k))
      q.destination_order = k == DDS_DESTINATIONORDER_BY_SOURCE_TIMESTAMP ? DestinationOrderKind::kBySourceTimestamp
                                                                         : DestinationOrderKind::kByReceptionTimestamp;
  }
  {
    dds_presentation_access_scope_kind_t scope;
    bool coherent = false, ordered = false;
    if (dds_qget_presentation(qos, &scope, &coherent, &ordered)) {
      q.presentation = scope == DDS_PRESENTATION_GROUP   ? PresentationScope::kGroup
                       : scope == DDS_PRESENTATION_TOPIC ? PresentationScope::kTopic
                                                         : PresentationScope::kInstance;
      q.coherent_access = coherent;
      q.ordered_access = ordered;
    }
  }
  {
    uint32_t n = 0;
    char** ps = nullptr;
    if (dds_qget_partition(qos, &n, &ps)) {
      for (uint32_t i = 0; i < n; ++i) {
        q.partitions.emplace_back(ps[i]);
        dds_free(ps[i]);
      }
      dds_free(ps);
      // A single "" is the default partition, the same as none.
      if (q.partitions.size() == 1 && q.partitions[0].empty()) q.partitions.clear();
    }
  }
  {
    uint32_t n = 0;
    dds_data_representation_id_t* ids = nullptr;
    if (dds_qget_data_representation(qos, &n, &ids)) {
      for (uint32_t i = 0; i < n; ++i) q.data_representation.push_back(ids[i]);
      dds_free(ids);
    }
  }
  return q;
}

// ---- participants ----------------------------------------------------------

namespace {

const std::string* Property(const ParticipantInfo& p, const char* name) {
  const auto it = p.properties.find(name);
  return it == p.properties.end() || it->second.empty() ? nullptr : &it->second;
}

std::string GuidString(const dds_guid_t& g) {
  char buf[33];
  for (int i = 0; i < 16; ++i) std::snprintf(buf + 2 * i, 3, "%02x", g.v[i]);
  return std::string(buf, 32);
}

}  // namespace

std::string ParticipantHost(const ParticipantInfo& p) {
  if (const std::string* h = Property(p, kPropertyHost)) return *h;
  if (const std::string* h = Property(p, kPropertyCycloneHostname)) return *h;
  return "?";
}

std::string ParticipantComponent(const ParticipantInfo& p) {
  if (const std::string* c = Property(p, kPropertyComponent)) return *c;
  if (!p.entity_name.empty()) return p.entity_name;
  if (const std::string* c = Property(p, kPropertyCycloneProcessName)) return *c;
  return "?";
}

int64_t ParticipantPid(const ParticipantInfo& p) {
  const std::string* s = Property(p, kPropertyCyclonePid);
  if (s == nullptr) return -1;
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(s->c_str(), &end, 10);
  if (errno != 0 || end == s->c_str() || *end != '\0' || v <= 0) return -1;
  return v;
}

void DiscoverySnapshot::Apply(const DiscoveryEvent& e) {
  switch (e.kind) {
    case DiscoveryEvent::Kind::kParticipant:
      if (e.alive) {
        participants[e.handle] = e.participant;
      } else {
        participants.erase(e.handle);
      }
      break;
    case DiscoveryEvent::Kind::kWriter:
    case DiscoveryEvent::Kind::kReader: {
      auto& table = e.kind == DiscoveryEvent::Kind::kWriter ? writers : readers;
      if (e.alive) {
        table[e.handle] = e.endpoint;
      } else {
        table.erase(e.handle);
      }
      break;
    }
  }
}

const ParticipantInfo* DiscoverySnapshot::Owner(const EndpointInfo& e) const {
  const auto it = participants.find(e.participant_handle);
  return it == participants.end() ? nullptr : &it->second;
}

// ---- the built-in readers --------------------------------------------------

Result<DiscoveryReader> DiscoveryReader::Create(const Participant& p) {
  DiscoveryReader r;
  // Built-in readers keep the default built-in QoS (reliable,
  // transient-local): they get everything discovered before they existed.
  const dds_entity_t pp = dds_create_reader(p.get(), DDS_BUILTIN_TOPIC_DCPSPARTICIPANT, nullptr, nullptr);
  if (pp < 0) return DdsCheck(pp, "dds_create_reader(DCPSParticipant)");
  r.participants_ = Entity(pp);
  const dds_entity_t pub = dds_create_reader(p.get(), DDS_BUILTIN_TOPIC_DCPSPUBLICATION, nullptr, nullptr);
  if (pub < 0) return DdsCheck(pub, "dds_create_reader(DCPSPublication)");
  r.publications_ = Entity(pub);
  const dds_entity_t sub = dds_create_reader(p.get(), DDS_BUILTIN_TOPIC_DCPSSUBSCRIPTION, nullptr, nullptr);
  if (sub < 0) return DdsCheck(sub, "dds_create_reader(DCPSSubscription)");
  r.subscriptions_ = Entity(sub);
  dds_instance_handle_t self = 0;
  NRMC_DDS_CHECK(dds_get_instance_handle(p.get(), &self), "dds_get_instance_handle(participant)");
  r.self_handle_ = self;
  dds_guid_t guid;
  NRMC_DDS_CHECK(dds_get_guid(p.get(), &guid), "dds_get_guid(participant)");
  r.self_guid_ = GuidString(guid);
  return r;
}

namespace {

// Takes every sample of one built-in reader; convert(sample, info, &event) fills a valid sample's fields.
template <typename Sample, typename Convert>
Status TakeBuiltin(dds_entity_t reader, DiscoveryEvent::Kind kind, const char* what, std::vector<DiscoveryEvent>* out,
                   Convert&& convert) {
  constexpr int kBatch = 32;
  for (;;) {
    void* samples[kBatch] = {nullptr};
    dds_sample_info_t infos[kBatch];
    const dds_return_t n = dds_take(reader, samples, infos, kBatch, kBatch);
    if (n < 0) return DdsCheck(n, what);
    for (int i = 0; i < n; ++i) {
      DiscoveryEvent e;
      e.kind = kind;
      e.handle = infos[i].instance_handle;
      e.source_timestamp_ns = infos[i].source_timestamp;
      e.alive = infos[i].valid_data && infos[i].instance_state == DDS_IST_ALIVE;
      if (e.alive) convert(*static_cast<const Sample*>(samples[i]), &e);
      out->push_back(std::move(e));
    }
    if (n > 0) dds_return_loan(reader, samples, n);
    if (n < kBatch) return Status::Ok();
  }
}

ParticipantInfo ToParticipant(const dds_builtintopic_participant_t& s, uint64_t handle) {
  ParticipantInfo p;
  p.handle = handle;
  p.guid = GuidString(s.key);
  char* name = nullptr;
  if (dds_qget_entity_name(s.qos, &name) && name != nullptr) {
    p.entity_name = name;
    dds_free(name);
  }
  uint32_t n = 0;
  char** names = nullptr;
  if (dds_qget_propnames(s.qos, &n, &names)) {
    for (uint32_t i = 0; i < n; ++i) {
      char* value = nullptr;
      if (dds_qget_prop(s.qos, names[i], &value) && value != nullptr) {
        p.properties[names[i]] = value;
        dds_free(value);
      }
      dds_free(names[i]);
    }
    dds_free(names);
  }
  return p;
}

EndpointInfo ToEndpoint(const dds_builtintopic_endpoint_t& s, uint64_t handle, bool writer) {
  EndpointInfo e;
  e.handle = handle;
  e.participant_handle = s.participant_instance_handle;
  e.guid = GuidString(s.key);
  e.participant_guid = GuidString(s.participant_key);
  e.topic = s.topic_name ? s.topic_name : "";
  e.type = s.type_name ? s.type_name : "";
  e.writer = writer;
  e.qos = SummarizeQos(s.qos, writer);
  return e;
}

}  // namespace

bool IsBuiltinTopic(const std::string& topic) {
  return topic == "DCPSParticipant" || topic == "DCPSTopic" || topic == "DCPSPublication" ||
         topic == "DCPSSubscription";
}

Result<std::vector<DiscoveryEvent>> DiscoveryReader::Take() {
  std::vector<DiscoveryEvent> events;
  NRMC_RETURN_IF_ERROR(TakeBuiltin<dds_builtintopic_participant_t>(
      participants_.get(), DiscoveryEvent::Kind::kParticipant, "dds_take(DCPSParticipant)", &events,
      [](const dds_builtintopic_participant_t& s, DiscoveryEvent* e) { e->participant = ToParticipant(s, e->handle); }));
  NRMC_RETURN_IF_ERROR(TakeBuiltin<dds_builtintopic_endpoint_t>(
      publications_.get(), DiscoveryEvent::Kind::kWriter, "dds_take(DCPSPublication)", &events,
      [](const dds_builtintopic_endpoint_t& s, DiscoveryEvent* e) { e->endpoint = ToEndpoint(s, e->handle, true); }));
  NRMC_RETURN_IF_ERROR(TakeBuiltin<dds_builtintopic_endpoint_t>(
      subscriptions_.get(), DiscoveryEvent::Kind::kReader, "dds_take(DCPSSubscription)", &events,
      [](const dds_builtintopic_endpoint_t& s, DiscoveryEvent* e) { e->endpoint = ToEndpoint(s, e->handle, false); }));
  // Cyclone lists the built-in readers of local participants (ours too) as
  // readers of DCPS* topics; they are not part of any graph.
  std::vector<DiscoveryEvent> out;
  out.reserve(events.size());
  for (DiscoveryEvent& e : events) {
    if (e.kind != DiscoveryEvent::Kind::kParticipant) {
      if (e.alive && IsBuiltinTopic(e.endpoint.topic)) builtin_endpoints_.insert(e.handle);
      if (builtin_endpoints_.count(e.handle)) {
        if (!e.alive) builtin_endpoints_.erase(e.handle);
        continue;
      }
    }
    out.push_back(std::move(e));
  }
  return out;
}

Result<DiscoverySnapshot> DiscoverFor(const Participant& p, DiscoveryReader* reader, double seconds) {
  DiscoverySnapshot snapshot;
  Loop loop(p);
  // Taking as samples arrive keeps the readers' caches small; the snapshot is the same.
  auto take = [&]() -> Status {
    NRMC_ASSIGN_OR_RETURN(std::vector<DiscoveryEvent> events, reader->Take());
    for (const DiscoveryEvent& e : events) snapshot.Apply(e);
    return Status::Ok();
  };
  NRMC_RETURN_IF_ERROR(loop.Watch(reader->participant_reader(), take));
  NRMC_RETURN_IF_ERROR(loop.Watch(reader->publication_reader(), take));
  NRMC_RETURN_IF_ERROR(loop.Watch(reader->subscription_reader(), take));
  loop.SetTimer(dds_time() + static_cast<dds_duration_t>(seconds * 1e9), [&]() -> Status {
    loop.Stop();
    return Status::Ok();
  });
  NRMC_RETURN_IF_ERROR(loop.Run());
  NRMC_RETURN_IF_ERROR(take());
  return snapshot;
}

// ---- tool readers ----------------------------------------------------------

Qos MakeTapQos(const TapQos& tap) {
  Qos q(dds_create_qos());
  dds_qset_reliability(q.get(), tap.reliable ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT, DDS_SECS(1));
  dds_qset_durability(q.get(), tap.transient_local ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
  dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, std::max(1, tap.depth));
  return q;
}

QosSummary SummarizeTapQos(const TapQos& tap) {
  Qos q = MakeTapQos(tap);
  return SummarizeQos(q.get(), false);
}

}  // namespace nrmc::runtime
