// Host-loss verdicts from the watchers' lines (see host_watch.h).
#include "launcher/host_watch.h"

#include <algorithm>
#include <utility>

namespace nrmc::launcher {
namespace {

std::string JoinAnd(const std::set<std::string>& names) {
  std::string out;
  size_t i = 0;
  for (const std::string& n : names) {
    out += (i == 0 ? "" : i + 1 == names.size() ? " and " : ", ") + n;
    ++i;
  }
  return out;
}

}  // namespace

std::optional<HostEvent> ParseHostEvent(const std::string& line) {
  static const std::pair<const char*, HostEvent::Kind> kPrefixes[] = {
      {"nrmc-monitor: host lost: ", HostEvent::Kind::kLost},
      {"nrmc-monitor: host back: ", HostEvent::Kind::kBack},
      {"nrmc-monitor: host joined: ", HostEvent::Kind::kJoined},
  };
  for (const auto& [prefix, kind] : kPrefixes) {
    const std::string p(prefix);
    if (line.rfind(p, 0) != 0) continue;
    std::string rest = line.substr(p.size());
    std::string detail;
    if (const size_t open = rest.find(" ("); open != std::string::npos && !rest.empty() && rest.back() == ')') {
      detail = rest.substr(open + 2, rest.size() - open - 3);
      rest = rest.substr(0, open);
    }
    if (rest.empty() || rest.find(' ') != std::string::npos) return std::nullopt;
    return HostEvent{kind, rest, detail};
  }
  return std::nullopt;
}

HostWatch::HostWatch(std::vector<std::string> watchers) : watchers_(std::move(watchers)) {}

bool HostWatch::Majority(const std::string& host) const {
  const size_t others = static_cast<size_t>(
      std::count_if(watchers_.begin(), watchers_.end(), [&](const std::string& w) { return w != host; }));
  const auto it = lost_by_.find(host);
  const size_t reporters = it == lost_by_.end() ? 0 : it->second.size();
  return others > 0 && 2 * reporters > others;
}

std::vector<std::string> HostWatch::OnLine(const std::string& from, const std::string& line) {
  const std::optional<HostEvent> event = ParseHostEvent(line);
  if (!event || event->host == from) return {};
  const std::string detail = event->detail.empty() ? "" : " (" + event->detail + ")";
  std::vector<std::string> messages;
  switch (event->kind) {
    case HostEvent::Kind::kJoined:
      return {};  // in the watcher's log; the components' own lines say they started
    case HostEvent::Kind::kLost:
      lost_by_[event->host].insert(from);
      messages.push_back("host " + event->host + " unreachable from " + from + detail);
      if (!gone_.count(event->host) && Majority(event->host)) {
        gone_.insert(event->host);
        messages.push_back("host " + event->host + " is gone: lost from " + JoinAnd(lost_by_[event->host]) +
                           " (link or machine down; its components no longer take part)");
      }
      break;
    case HostEvent::Kind::kBack:
      if (auto it = lost_by_.find(event->host); it != lost_by_.end()) it->second.erase(from);
      messages.push_back("host " + event->host + " reachable again from " + from + detail);
      if (gone_.count(event->host) && !Majority(event->host)) {
        gone_.erase(event->host);
        messages.push_back("host " + event->host + " is back: discovery recovered");
      }
      break;
  }
  return messages;
}

}  // namespace nrmc::launcher
