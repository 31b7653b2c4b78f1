#include "monitor/report.h"

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <set>
#include <tuple>

#include "monitor/sample_format.h"

namespace nrmc::monitor {

using runtime::DiscoverySnapshot;
using runtime::EndpointInfo;
using runtime::QosMismatch;

StatusInfo ToStatusInfo(const nrmc_system_ComponentStatus& m) {
  StatusInfo s;
  s.component = m.component ? m.component : "";
  s.pid = m.pid;
  s.host = m.host ? m.host : "";
  s.state = m.state;
  s.detail = m.detail ? m.detail : "";
  s.frames = m.frames;
  s.dropped = m.dropped;
  return s;
}

std::string FormatTable(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows,
                        const std::vector<bool>& right) {
  std::vector<size_t> width(header.size(), 0);
  for (size_t c = 0; c < header.size(); ++c) width[c] = header[c].size();
  for (const auto& row : rows)
    for (size_t c = 0; c < row.size() && c < width.size(); ++c) width[c] = std::max(width[c], row[c].size());
  auto line = [&](const std::vector<std::string>& cells) {
    std::string out;
    for (size_t c = 0; c < header.size(); ++c) {
      const std::string cell = c < cells.size() ? cells[c] : "";
      const std::string pad(width[c] - std::min(width[c], cell.size()), ' ');
      const bool last = c + 1 == header.size();
      if (c < right.size() && right[c]) {
        out += pad + cell;
      } else {
        out += cell + (last ? "" : pad);
      }
      if (!last) out += "  ";
    }
    return out + "\n";
  };
  std::string out = line(header);
  for (const auto& row : rows) out += line(row);
  return out;
}

// ---- ps -------------------------------------------------------------------

std::vector<PsRow> PsRows(const DiscoverySnapshot& s, uint64_t self, const std::map<uint64_t, StatusInfo>& statuses) {
  // The status of each participant: via its status writer's publication handle.
  std::map<uint64_t, const StatusInfo*> by_participant;
  for (const auto& [handle, status] : statuses) {
    const auto w = s.writers.find(handle);
    if (w != s.writers.end()) by_participant[w->second.participant_handle] = &status;
  }
  std::vector<PsRow> rows;
  for (const auto& [handle, p] : s.participants) {
    if (handle == self) continue;
    PsRow row;
    row.host = runtime::ParticipantHost(p);
    row.pid = runtime::ParticipantPid(p);
    row.component = runtime::ParticipantComponent(p);
    if (const auto it = by_participant.find(handle); it != by_participant.end()) row.status = *it->second;
    rows.push_back(std::move(row));
  }
  std::sort(rows.begin(), rows.end(), [](const PsRow& a, const PsRow& b) {
    return std::tie(a.host, a.component, a.pid) < std::tie(b.host, b.component, b.pid);
  });
  return rows;
}

std::string FormatPs(const std::vector<PsRow>& rows) {
  std::vector<std::vector<std::string>> cells;
  for (const PsRow& r : rows) {
    std::vector<std::string> c = {r.host, r.pid > 0 ? std::to_string(r.pid) : "?", r.component};
    if (r.status) {
      c.insert(c.end(), {StateName(r.status->state), std::to_string(r.status->frames),
                         std::to_string(r.status->dropped), r.status->detail});
    } else {
      c.insert(c.end(), {"-", "-", "-", "(no status)"});
    }
    cells.push_back(std::move(c));
  }
  return FormatTable({"HOST", "PID", "COMPONENT", "STATE", "FRAMES", "DROPPED", "DETAIL"}, cells,
                     {false, true, false, false, true, true, false});
}

// ---- topics ---------------------------------------------------------------

std::string EndpointLabel(const DiscoverySnapshot& s, const EndpointInfo& e) {
  const runtime::ParticipantInfo* p = s.Owner(e);
  if (p == nullptr) return "?@? (participant not discovered)";
  const int64_t pid = runtime::ParticipantPid(*p);
  return runtime::ParticipantComponent(*p) + "@" + runtime::ParticipantHost(*p) +
         (pid > 0 ? " (pid " + std::to_string(pid) + ")" : "");
}

std::string IncompatibilityText(const std::string& topic, const std::string& writer, const std::string& reader,
                                const std::vector<QosMismatch>& reasons) {
  std::string out = topic + ": incompatible QoS between writer " + writer + " and reader " + reader + ": ";
  for (size_t i = 0; i < reasons.size(); ++i) out += (i ? "; " : "") + runtime::Describe(reasons[i]);
  return out;
}

std::vector<QosMismatch> PairProblems(const EndpointInfo& w, const EndpointInfo& r) {
  std::vector<QosMismatch> out;
  if (w.type != r.type) out.push_back({"type", w.type, r.type});
  const std::vector<QosMismatch> qos = runtime::CheckQosCompatibility(w.qos, r.qos);
  out.insert(out.end(), qos.begin(), qos.end());
  return out;
}

namespace {

struct TopicEndpoints {
  std::vector<const EndpointInfo*> writers, readers;
};

// Endpoints by topic (sorted by name), leaving out those of `self`.
std::map<std::string, TopicEndpoints> ByTopic(const DiscoverySnapshot& s, uint64_t self) {
  std::map<std::string, TopicEndpoints> out;
  for (const auto& [h, e] : s.writers)
    if (e.participant_handle != self) out[e.topic].writers.push_back(&e);
  for (const auto& [h, e] : s.readers)
    if (e.participant_handle != self) out[e.topic].readers.push_back(&e);
  return out;
}

std::string JoinLabels(const DiscoverySnapshot& s, const std::vector<const EndpointInfo*>& es) {
  std::set<std::string> labels;
  for (const EndpointInfo* e : es) labels.insert(EndpointLabel(s, *e));
  std::string out;
  for (const std::string& l : labels) out += (out.empty() ? "" : ", ") + l;
  return out;
}

}  // namespace

std::vector<std::string> TopicWarnings(const DiscoverySnapshot& s, uint64_t self) {
  std::vector<std::string> out, info;
  for (const auto& [topic, eps] : ByTopic(s, self)) {
    for (const EndpointInfo* w : eps.writers) {
      for (const EndpointInfo* r : eps.readers) {
        const std::vector<QosMismatch> problems = PairProblems(*w, *r);
        if (!problems.empty())
          out.push_back(IncompatibilityText(topic, EndpointLabel(s, *w), EndpointLabel(s, *r), problems));
      }
    }
    if (eps.readers.empty())
      info.push_back(topic + ": writers but no readers (info): " + JoinLabels(s, eps.writers));
    if (eps.writers.empty())
      info.push_back(topic + ": readers but no writers (info): " + JoinLabels(s, eps.readers));
  }
  out.insert(out.end(), info.begin(), info.end());
  return out;
}

std::string FormatTopics(const DiscoverySnapshot& s, uint64_t self, bool verbose) {
  const auto topics = ByTopic(s, self);
  size_t width = 0;
  for (const auto& [topic, eps] : topics) {
    for (const auto* list : {&eps.writers, &eps.readers})
      for (const EndpointInfo* e : *list) width = std::max(width, EndpointLabel(s, *e).size());
  }
  std::string out;
  for (const auto& [topic, eps] : topics) {
    const std::string type = !eps.writers.empty() ? eps.writers.front()->type : eps.readers.front()->type;
    char counts[64];
    std::snprintf(counts, sizeof counts, "%zu writer%s, %zu reader%s", eps.writers.size(),
                  eps.writers.size() == 1 ? "" : "s", eps.readers.size(), eps.readers.size() == 1 ? "" : "s");
    out += topic + "  " + type + "  (" + counts + ")\n";
    for (const auto& [kind, list] : {std::pair{"writer", &eps.writers}, std::pair{"reader", &eps.readers}}) {
      std::vector<std::pair<std::string, const EndpointInfo*>> sorted;
      for (const EndpointInfo* e : *list) sorted.emplace_back(EndpointLabel(s, *e), e);
      std::sort(sorted.begin(), sorted.end(),
                [](const auto& a, const auto& b) { return a.first < b.first; });
      for (const auto& [label, e] : sorted) {
        const std::string qos = verbose ? runtime::DescribeQosFull(e->qos) : runtime::DescribeQosShort(e->qos);
        out += std::string("  ") + kind + "  " + label + std::string(width - label.size(), ' ') + "  " + qos + "\n";
        if (verbose) out += "          guid " + e->guid + "  participant " + e->participant_guid + "\n";
        if (verbose && e->type != type) out += "          type " + e->type + "\n";
      }
    }
  }
  if (topics.empty()) out += "(no topics discovered)\n";
  out += "WARNINGS\n";
  const std::vector<std::string> warnings = TopicWarnings(s, self);
  if (warnings.empty()) out += "  none\n";
  for (const std::string& w : warnings) out += "  " + w + "\n";
  return out;
}

// ---- hz -------------------------------------------------------------------

std::string FormatHzLine(const std::string& topic, const RateStats& r) {
  char buf[256];
  if (r.samples < 2) {
    std::snprintf(buf, sizeof buf, "%s: no rate yet (%zu sample%s in the window)", topic.c_str(), r.samples,
                  r.samples == 1 ? "" : "s");
  } else {
    std::snprintf(buf, sizeof buf, "%s: %.2f Hz  (min %.1f ms  max %.1f ms  std %.1f ms  window %zu)", topic.c_str(),
                  r.rate_hz, r.min_interval_s * 1e3, r.max_interval_s * 1e3, r.std_interval_s * 1e3, r.samples);
  }
  return buf;
}

std::string FormatHzSummary(const std::string& topic, const RateStats& r, const FrameCoverage* frames) {
  char buf[320];
  if (r.samples < 2) {
    std::snprintf(buf, sizeof buf, "nrmc-monitor hz: %s: no rate: %zu sample%s received", topic.c_str(), r.samples,
                  r.samples == 1 ? "" : "s");
  } else {
    std::snprintf(buf, sizeof buf,
                  "nrmc-monitor hz: %s: mean %.2f Hz over %.2f s (%zu samples; interval min %.1f ms  max %.1f ms  "
                  "std %.1f ms)",
                  topic.c_str(), r.rate_hz, r.span_s, r.samples, r.min_interval_s * 1e3, r.max_interval_s * 1e3,
                  r.std_interval_s * 1e3);
  }
  std::string out = buf;
  if (frames != nullptr && !frames->empty()) {
    std::snprintf(buf, sizeof buf, "; frames %" PRIu64 "..%" PRIu64 ", %" PRIu64 " not received", frames->first(),
                  frames->last(), frames->missing());
    out += buf;
  }
  return out;
}

// ---- latency --------------------------------------------------------------

std::string FormatLatency(const std::vector<LatencyRow>& rows, double duration_s) {
  auto ms = [](double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.3f", v);
    return std::string(b);
  };
  std::vector<std::vector<std::string>> cells;
  for (const LatencyRow& r : rows) {
    std::vector<std::string> c = {r.topic, std::to_string(r.source_ms.count)};
    if (r.source_ms.count == 0) {
      c.insert(c.end(), {"-", "-", "-"});
    } else {
      c.insert(c.end(), {ms(r.source_ms.p50), ms(r.source_ms.p99), ms(r.source_ms.max)});
    }
    if (!r.has_stamps || r.capture_ms.count == 0) {
      c.insert(c.end(), {"-", "-", "-"});
    } else {
      c.insert(c.end(), {ms(r.capture_ms.p50), ms(r.capture_ms.p99), ms(r.capture_ms.max)});
    }
    cells.push_back(std::move(c));
  }
  char head[160];
  std::snprintf(head, sizeof head,
                "latency over %.1f s, ms: source timestamp -> reception; capture (Stamps.capture_ns) -> reception\n",
                duration_s);
  return head + FormatTable({"TOPIC", "SAMPLES", "P50", "P99", "MAX", "CAPTURE_P50", "CAPTURE_P99", "CAPTURE_MAX"},
                            cells, {false, true, true, true, true, true, true, true});
}

}  // namespace nrmc::monitor
