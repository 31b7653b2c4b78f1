// Which host of a multi-host run is gone, from the host watchers' reports.
//
// nrmc-launch --inventory starts `nrmc-monitor watch` on every host that runs
// components (inventory watch_hosts, default on). Each watcher prints
//   nrmc-monitor: host lost: <host> (<component> pid <pid>, ...)
//   nrmc-monitor: host back: <host> (...)
// when the last participant of another host disappears (its lease expired or
// it left) or one of it is discovered again. A cut link looks the same from
// both ends: the watcher on the cut host loses every other host. So a host is
// declared gone only when the watchers of more than half of the OTHER hosts
// have lost it (with three hosts: both others), and back when that is no
// longer so. Every report is passed on, naming the watcher it came from.
//
// Thread-compatible; pure (no I/O).
#pragma once

#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace nrmc::launcher {

struct HostEvent {
  enum class Kind { kJoined, kLost, kBack };
  Kind kind;
  std::string host;
  std::string detail;  // the text in parentheses, e.g. "predictor pid 12, servo-controller pid 13"
};

// The host event in one of nrmc-monitor watch's lines, if it is one.
std::optional<HostEvent> ParseHostEvent(const std::string& line);

class HostWatch {
 public:
  // `watchers`: the hosts that run a watcher.
  explicit HostWatch(std::vector<std::string> watchers);

  // A line printed by the watcher on host `from`; returns the launcher's
  // messages for it (empty for lines that are no host event).
  std::vector<std::string> OnLine(const std::string& from, const std::string& line);

  // The hosts currently declared gone.
  const std::set<std::string>& gone() const { return gone_; }

 private:
  bool Majority(const std::string& host) const;

  std::vector<std::string> watchers_;
  std::map<std::string, std::set<std::string>> lost_by_;  // host -> watchers that lost it
  std::set<std::string> gone_;
};

}  // namespace nrmc::launcher
