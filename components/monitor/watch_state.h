// The event logic of `nrmc-monitor watch`: fed with discovery changes,
// status samples, arrivals on the periodic topics and the passing of time,
// it returns the lines to print (each starting with "nrmc-monitor: ").
// Pure and deterministic (no DDS, no clock of its own), so every rule is
// unit-tested; commands.cc feeds it from the DDS readers.
//
// Lines:
//   participant joined: <component> on <host> (pid <pid>)
//   participant left: ...                  its endpoints were withdrawn before it (a clean exit)
//   participant lost (lease expired): ...  it vanished with its endpoints: a lease expiry removes
//                                          a participant and its endpoints with one source timestamp
//   participant gone (no endpoints, cause unknown): ...
//   host joined: <host> (<component> pid <pid>, ...)   the first participant of a host
//   host lost: <host> (<component> pid <pid>, ...)     the last participant of a host other than
//                                                      our own is gone (left or lost); lists those
//                                                      that went since the host last gained one
//   host back: <host> (<component> pid <pid>, ...)     a participant of a lost host again
//   status: <component> on <host> (pid <pid>): <OLD> -> <NEW> (<detail>)
//   deadline missed: <topic>: gap of ...   no sample for deadline_factor x the period the samples
//   deadline missed: <topic>: no sample for ...  carry (t / frame), only while camera-sim is
//   deadline ok: <topic>: ...             RUNNING; a silence is held deadline_hold_s first
//   incompatible qos: <topic>: ...        a writer/reader pair that cannot match (topics' rules)
// Not thread-safe.
#pragma once

#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "monitor/report.h"
#include "monitor/sample_format.h"
#include "runtime/builtin.h"

namespace nrmc::monitor {

struct WatchOptions {
  std::string own_host;        // the monitor's own nrmc.host: never reported lost
  uint64_t self_handle = 0;    // the monitor's participant (left out)
  double deadline_factor = 5;  // a periodic topic misses its deadline after this many periods
  double verdict_grace_s = 0.5;  // how long a vanished participant's endpoints may take to follow it
  // A silence past the deadline is held this long before it is reported: a
  // run's end (camera-sim says STOPPING a moment after its last frame)
  // cancels it, and a gap that ends meanwhile is reported with its length.
  double deadline_hold_s = 1.0;
};

class WatchState {
 public:
  explicit WatchState(WatchOptions options);

  // The changes of one DiscoveryReader::Take, at monotonic time now_ns.
  std::vector<std::string> OnDiscovery(const std::vector<runtime::DiscoveryEvent>& events, int64_t now_ns);
  // A status sample written by the writer with `publication_handle`.
  std::vector<std::string> OnStatus(const StatusInfo& status, uint64_t publication_handle, int64_t now_ns);
  // An arrival on a deadline-watched topic; `ft` gives its period (t / frame).
  std::vector<std::string> OnTopicSample(const std::string& topic, const FrameTime& ft, int64_t now_ns);
  // Time passes: participant verdicts that are due, deadlines missed.
  std::vector<std::string> OnTick(int64_t now_ns);

  // camera-sim reports RUNNING (deadlines are watched only then).
  bool graph_running() const { return running_; }
  // Participants known (alive or awaiting their verdict).
  size_t participants() const { return participants_.size(); }

 private:
  struct Member {
    std::string component, host;
    int64_t pid = -1;
  };
  struct Tracked {
    Member m;
    bool removed = false;
    int64_t removed_ts = 0;  // source timestamp of its removal
    int64_t decide_at = 0;   // monotonic: verdict at the latest then
  };
  struct Host {
    std::map<uint64_t, Member> present;  // participants by handle
    std::vector<Member> departed;        // gone since the host last gained one
    bool seen = false;
    bool lost = false;
  };
  struct StatusEntry {
    StatusInfo info;
    uint64_t participant = 0;  // its writer's participant (0: unknown)
  };
  struct Deadline {
    enum class State { kOk, kHeld, kMissed };
    double period_s = 0;  // from the samples; 0: unknown
    int64_t last = 0;     // last arrival while running (0: none yet)
    State state = State::kOk;
  };
  std::string DeadlineText(const Deadline& d) const;

  std::string Label(const Member& m) const;
  static std::string Listing(const std::vector<Member>& members);
  void Resolve(int64_t now_ns, std::vector<std::string>* out);
  void Finish(uint64_t handle, const char* verdict, std::vector<std::string>* out);
  void CheckPairs(const std::vector<uint64_t>& added, std::vector<std::string>* out);
  void UpdateRunning();

  WatchOptions options_;
  std::map<uint64_t, Tracked> participants_;
  std::map<uint64_t, runtime::EndpointInfo> endpoints_;   // alive, not ours
  std::map<uint64_t, std::set<uint64_t>> endpoints_of_;   // participant -> its alive endpoints
  std::map<uint64_t, std::vector<int64_t>> removals_of_;  // participant -> source timestamps of endpoint removals
  std::set<uint64_t> had_endpoints_;
  std::set<std::pair<uint64_t, uint64_t>> reported_pairs_;  // (writer, reader)
  std::map<std::string, Host> hosts_;
  std::map<uint64_t, StatusEntry> statuses_;  // by status writer
  std::map<std::string, Deadline> deadlines_;
  bool running_ = false;
};

}  // namespace nrmc::monitor
