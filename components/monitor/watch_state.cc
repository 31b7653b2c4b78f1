#include "monitor/watch_state.h"

#include <algorithm>
#include <cstdio>

namespace nrmc::monitor {

using runtime::DiscoveryEvent;

namespace {
constexpr const char* kPrefix = "nrmc-monitor: ";
}  // namespace

WatchState::WatchState(WatchOptions options) : options_(std::move(options)) {}

std::string WatchState::Label(const Member& m) const {
  return m.component + " on " + m.host + " (pid " + (m.pid > 0 ? std::to_string(m.pid) : "?") + ")";
}

std::string WatchState::Listing(const std::vector<Member>& members) {
  std::string out;
  for (const Member& m : members)
    out += (out.empty() ? "" : ", ") + m.component + " pid " + (m.pid > 0 ? std::to_string(m.pid) : "?");
  return out;
}

std::vector<std::string> WatchState::OnDiscovery(const std::vector<DiscoveryEvent>& events, int64_t now_ns) {
  std::vector<std::string> out;
  std::vector<std::string> gained;  // hosts that gained a participant, in order
  std::vector<uint64_t> added;      // endpoints added
  for (const DiscoveryEvent& e : events) {
    switch (e.kind) {
      case DiscoveryEvent::Kind::kParticipant: {
        if (e.handle == options_.self_handle) break;
        const auto it = participants_.find(e.handle);
        if (e.alive) {
          Member m{runtime::ParticipantComponent(e.participant), runtime::ParticipantHost(e.participant),
                   runtime::ParticipantPid(e.participant)};
          if (it != participants_.end()) {
            if (!it->second.removed) it->second.m = m;  // a QoS update: nothing to say
            break;
          }
          participants_[e.handle].m = m;
          out.push_back(std::string(kPrefix) + "participant joined: " + Label(m));
          Host& h = hosts_[m.host];
          h.present[e.handle] = m;
          if (std::find(gained.begin(), gained.end(), m.host) == gained.end()) gained.push_back(m.host);
        } else if (it != participants_.end() && !it->second.removed) {
          it->second.removed = true;
          it->second.removed_ts = e.source_timestamp_ns;
          it->second.decide_at = now_ns + static_cast<int64_t>(options_.verdict_grace_s * 1e9);
        }
        break;
      }
      case DiscoveryEvent::Kind::kWriter:
      case DiscoveryEvent::Kind::kReader: {
        if (e.alive) {
          if (e.endpoint.participant_handle == options_.self_handle) break;
          const bool fresh = !endpoints_.count(e.handle);
          endpoints_[e.handle] = e.endpoint;
          endpoints_of_[e.endpoint.participant_handle].insert(e.handle);
          had_endpoints_.insert(e.endpoint.participant_handle);
          if (fresh) added.push_back(e.handle);
        } else {
          const auto it = endpoints_.find(e.handle);
          if (it == endpoints_.end()) break;
          const uint64_t owner = it->second.participant_handle;
          endpoints_of_[owner].erase(e.handle);
          removals_of_[owner].push_back(e.source_timestamp_ns);
          endpoints_.erase(it);
          statuses_.erase(e.handle);  // a status writer withdrawn: its component no longer reports
        }
        break;
      }
    }
  }
  CheckPairs(added, &out);
  for (const std::string& host : gained) {
    Host& h = hosts_[host];
    std::vector<Member> present;
    for (const auto& [handle, m] : h.present) present.push_back(m);
    if (!h.seen) {
      h.seen = true;
      out.push_back(std::string(kPrefix) + "host joined: " + host + " (" + Listing(present) + ")");
    } else if (h.lost) {
      h.lost = false;
      out.push_back(std::string(kPrefix) + "host back: " + host + " (" + Listing(present) + ")");
    }
    h.departed.clear();  // the host gained one: a later loss lists only what went after this
  }
  Resolve(now_ns, &out);
  UpdateRunning();
  return out;
}

void WatchState::CheckPairs(const std::vector<uint64_t>& added, std::vector<std::string>* out) {
  auto label = [&](const runtime::EndpointInfo& e) {
    const auto it = participants_.find(e.participant_handle);
    if (it == participants_.end()) return std::string("?@?");
    const Member& m = it->second.m;
    return m.component + "@" + m.host + " (pid " + (m.pid > 0 ? std::to_string(m.pid) : "?") + ")";
  };
  for (uint64_t h : added) {
    const auto found = endpoints_.find(h);
    if (found == endpoints_.end()) continue;  // gone again in the same batch
    const runtime::EndpointInfo& e = found->second;
    for (const auto& [unused, other] : endpoints_) {
      if (other.writer == e.writer || other.topic != e.topic) continue;
      const runtime::EndpointInfo& w = e.writer ? e : other;
      const runtime::EndpointInfo& r = e.writer ? other : e;
      const std::pair<uint64_t, uint64_t> key{w.handle, r.handle};
      if (reported_pairs_.count(key)) continue;
      const std::vector<runtime::QosMismatch> problems = PairProblems(w, r);
      if (problems.empty()) continue;
      reported_pairs_.insert(key);
      out->push_back(std::string(kPrefix) + "incompatible qos: " +
                     IncompatibilityText(e.topic, label(w), label(r), problems));
    }
  }
}

void WatchState::Resolve(int64_t now_ns, std::vector<std::string>* out) {
  std::vector<std::pair<uint64_t, const char*>> done;
  for (auto& [handle, t] : participants_) {
    if (!t.removed) continue;
    const std::vector<int64_t>& removals = removals_of_[handle];
    const bool with_it = std::find(removals.begin(), removals.end(), t.removed_ts) != removals.end();
    const bool remaining = !endpoints_of_[handle].empty();
    if (with_it) {
      done.emplace_back(handle, "lost (lease expired)");
    } else if (!remaining) {
      done.emplace_back(handle, had_endpoints_.count(handle) ? "left" : "gone (no endpoints, cause unknown)");
    } else if (now_ns >= t.decide_at) {
      // Its endpoints were never withdrawn: they can only have gone with it.
      done.emplace_back(handle, "lost (lease expired)");
    }
  }
  for (const auto& [handle, verdict] : done) Finish(handle, verdict, out);
}

void WatchState::Finish(uint64_t handle, const char* verdict, std::vector<std::string>* out) {
  const Member m = participants_.at(handle).m;
  out->push_back(std::string(kPrefix) + "participant " + verdict + ": " + Label(m));
  for (uint64_t e : endpoints_of_[handle]) {
    endpoints_.erase(e);
    statuses_.erase(e);
  }
  for (auto it = statuses_.begin(); it != statuses_.end();) {
    it = it->second.participant == handle ? statuses_.erase(it) : std::next(it);
  }
  UpdateRunning();
  endpoints_of_.erase(handle);
  removals_of_.erase(handle);
  had_endpoints_.erase(handle);
  participants_.erase(handle);

  Host& h = hosts_[m.host];
  h.present.erase(handle);
  h.departed.push_back(m);
  if (!h.present.empty()) return;
  if (m.host != options_.own_host && !h.lost) {
    h.lost = true;
    out->push_back(std::string(kPrefix) + "host lost: " + m.host + " (" + Listing(h.departed) + ")");
  }
  h.departed.clear();
}

std::vector<std::string> WatchState::OnStatus(const StatusInfo& s, uint64_t publication_handle, int64_t now_ns) {
  std::vector<std::string> out;
  StatusEntry& entry = statuses_[publication_handle];
  const bool first = entry.info.component.empty();
  const nrmc_system_ComponentState old = entry.info.state;
  entry.info = s;
  if (const auto w = endpoints_.find(publication_handle); w != endpoints_.end())
    entry.participant = w->second.participant_handle;
  Member m{s.component, s.host, s.pid};
  if (const auto p = participants_.find(entry.participant); p != participants_.end()) {
    m.host = p->second.m.host;  // nrmc.host: the sample's host is the kernel's hostname
    if (m.pid <= 0) m.pid = p->second.m.pid;
  }
  if (first || old != s.state) {
    std::string line = std::string(kPrefix) + "status: " + Label(m) + ": ";
    if (!first) line += std::string(StateName(old)) + " -> ";
    line += StateName(s.state);
    if (!s.detail.empty()) line += " (" + s.detail + ")";
    out.push_back(line);
  }
  UpdateRunning();
  (void)now_ns;
  return out;
}

void WatchState::UpdateRunning() {
  bool running = false;
  for (const auto& [handle, entry] : statuses_)
    running = running || (entry.info.component == "camera-sim" && entry.info.state == nrmc_system_STATE_RUNNING);
  if (running_ && !running) {
    // A stopped graph sends nothing: forget the arrivals (and a held silence:
    // it was the run's end), so a restart does not count the pause.
    for (auto& [topic, d] : deadlines_) {
      d.last = 0;
      d.state = Deadline::State::kOk;
    }
  }
  running_ = running;
}

std::string WatchState::DeadlineText(const Deadline& d) const {
  char buf[96];
  std::snprintf(buf, sizeof buf, "(deadline %.1f ms = %g x period %.2f ms)", options_.deadline_factor * d.period_s * 1e3,
                options_.deadline_factor, d.period_s * 1e3);
  return buf;
}

std::vector<std::string> WatchState::OnTopicSample(const std::string& topic, const FrameTime& ft, int64_t now_ns) {
  std::vector<std::string> out;
  Deadline& d = deadlines_[topic];
  if (ft.known && ft.frame > 0 && ft.t > 0) d.period_s = ft.t / static_cast<double>(ft.frame);
  if (!running_) return out;
  char buf[256];
  const double silent_s = static_cast<double>(now_ns - d.last) * 1e-9;
  if (d.state == Deadline::State::kHeld) {
    std::snprintf(buf, sizeof buf, "%sdeadline missed: %s: gap of %.3f s %s", kPrefix, topic.c_str(), silent_s,
                  DeadlineText(d).c_str());
    out.push_back(buf);
  } else if (d.state == Deadline::State::kMissed) {
    std::snprintf(buf, sizeof buf, "%sdeadline ok: %s: samples again after %.3f s", kPrefix, topic.c_str(), silent_s);
    out.push_back(buf);
  }
  d.state = Deadline::State::kOk;
  d.last = now_ns;
  return out;
}

std::vector<std::string> WatchState::OnTick(int64_t now_ns) {
  std::vector<std::string> out;
  Resolve(now_ns, &out);
  if (!running_) return out;
  for (auto& [topic, d] : deadlines_) {
    if (d.last == 0 || d.period_s <= 0 || d.state == Deadline::State::kMissed) continue;
    const double deadline_s = options_.deadline_factor * d.period_s;
    const double silent_s = static_cast<double>(now_ns - d.last) * 1e-9;
    if (d.state == Deadline::State::kOk && silent_s > deadline_s) d.state = Deadline::State::kHeld;
    if (d.state == Deadline::State::kHeld && silent_s > deadline_s + options_.deadline_hold_s) {
      d.state = Deadline::State::kMissed;
      char buf[256];
      std::snprintf(buf, sizeof buf, "%sdeadline missed: %s: no sample for %.3f s %s", kPrefix, topic.c_str(),
                    silent_s, DeadlineText(d).c_str());
      out.push_back(buf);
    }
  }
  return out;
}

}  // namespace nrmc::monitor
