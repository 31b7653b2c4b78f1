// nrmc-replay: republishes a recording's samples in file order on the same
// topics and types, with the writer QoS the recording names (the project's
// ports, runtime::KnownTopics).
//
// Rate: `original` keeps the recorded gaps between consecutive replayed
// samples (measured from the previous write, so a wait elsewhere does not
// make the replay race to catch up); `max` adds no delays and goes as fast as
// the readers take the samples: its writers keep all samples until every
// reliable reader acknowledged them (history keep-all instead of the port's
// keep-last -- not a matching policy, the same readers match), so Cyclone's
// flow control blocks a write exactly while a reader lags and no sample is
// dropped from a writer's history; at the end it waits for every
// acknowledgement (dds_wait_for_acks). (Waiting for acknowledgements after
// every sample instead was measured at ~100 ms per sample: Cyclone requests
// them with its heartbeats.) Transient-local topics keep their keep-last
// history, so a late joiner gets the latest sample as in the graph. A reader
// whose own history is keep-last can still drop samples it does not take in
// time, as it could in the original run: use lockstep for a system under test.
//
// Lockstep (--step-after STEP --wait-for ANSWER...): deterministic replays
// through a system under test (e.g. a fresh feature-tracker + predictor fed
// with the recorded images, object model and model). The recording holds the
// original run's answers too (the ANSWER topics: features, predictions), and
// they say what to wait for: before writing a sample, the replay waits until
// the system under test has sent, on every ANSWER topic, as many samples as
// the original run had sent before that sample was written (by source
// timestamp: the order in which the writers wrote, which is causal in a
// lockstep run; the order in which the recorder happened to receive them is
// not: the tracker's small features for an image can reach the recorder
// before that image, still being reassembled there from its fragments). With STEP = nrmc/camera/image and ANSWER =
// nrmc/vision/features and nrmc/control/prediction this means: before image
// k+1 (and before the model), every features sample up to frame k, and every
// prediction up to frame k of the cancelling phase (none in the learning
// phase: the predictor publishes nothing then), twice for a frame camera-sim
// sent twice (a lockstep resend) -- no phase flags. A second reader scans the
// file ahead of the replay (2 s of reception time) to find the answers, so
// memory stays small. Answers written before the first STEP sample (a
// recorder that started late) and answers to a STEP sample that could not be
// decoded (skipped) are not expected; an ANSWER topic the recording does not
// hold falls back to one sample per STEP sample. Missing answers are an error
// after --timeout, naming the step. Source timestamps come from the writers'
// clocks: on several hosts they must agree to better than one step.
//
// The one thing the answers cannot show: whether the system under test has
// consumed an input that produces no answer (the predictor stores the last
// learning frames to warm its phase tracker when the model comes, and
// publishes nothing for them). So before writing a sample that is not a step
// sample (the model, between the last learning image and the first
// cancelling one) the replay also waits --settle seconds with nothing
// written, as the original run waited for the learner. That is the only
// timing-dependent rule; the default (0.5 s) is ~1000x what a node needs to
// take a sample on loopback.
//
// Start: the writers are created, then the replay waits up to
// --match-timeout for readers on every replayed topic (in lockstep the STEP
// topic and every ANSWER topic must match, else it fails), then --settle
// (discovery completes on both sides), then replays.
//
// Damaged files: a torn last record is a warning naming the file and offset
// (everything before it is replayed); a corrupt record is an error naming the
// file and offset, after replaying what came before it; a sample that does
// not decode as its topic's type is reported and skipped. Dispose/unregister
// records are counted and not replayed (the graph's only ones are its
// writers unregistering as their processes end).
// Single-threaded.
#pragma once

#include <cstdint>
#include <set>
#include <string>
#include <vector>

#include "core/status.h"
#include "recording.pb.h"

namespace nrmc::recorder {

struct ReplayOptions {
  std::string file;
  uint32_t domain = 0;
  std::string security_dir;        // --security DIR: DDS Security as `identity`
  std::string identity = "bridge"; // --identity NAME: a tool's (read-only) or the recorded writer's
  std::vector<std::string> topics;  // empty: every recorded topic except the --wait-for topics
  bool max_rate = false;            // --rate max (default original)
  std::string step_after;           // lockstep when not empty
  std::vector<std::string> wait_for;
  double timeout_s = 10;        // lockstep answers, acknowledgements
  double settle_s = 0.5;        // see the file comment
  double match_timeout_s = 10;  // discovery at the start
  bool help = false;
};

const char* ReplayUsage();
// Parses the arguments after argv[0]. Errors are usage errors (exit 2).
Result<ReplayOptions> ParseReplayArgs(const std::vector<std::string>& args);
// Replays; returns the exit code: 0 done (also a truncated file, with the
// warning), 1 failed (corrupt record, missing answers, DDS), 128 + signal
// when interrupted.
int RunReplay(const ReplayOptions& options);

// The replay's order and pacing decisions from the records alone (no DDS;
// unit-tested): which records are written, which answers the original run
// had given before each of them, and what must happen before each write.
class Pacer {
 public:
  struct Config {
    std::vector<bool> replayed;      // per header topic
    int step = -1;                   // header index of the STEP topic; -1: no lockstep
    std::vector<int> answers;        // header index per ANSWER topic; -1: not in the recording
    bool original_rate = false;
    int64_t settle_ns = 0;
  };
  struct Wait {
    bool answers = false;      // until AnswersComplete()
    int64_t until_ns = 0;      // until this monotonic time (0: no wait)
  };

  explicit Pacer(Config config);
  // A record of the replayed stream (file order): whether to write it (a
  // replayed topic, valid data; dispose/unregister records are counted).
  bool Replays(const recording::Sample& s);
  // A record of the scan ahead (same file, same order): an ANSWER sample of
  // the original run is remembered by its source timestamp.
  void Scanned(const recording::Sample& s);
  // What must happen before writing `s` (Replays(s)) at monotonic time now_ns.
  // The scan must be at least kScanAheadNs of reception time past `s`.
  Wait Before(const recording::Sample& s, int64_t now_ns);
  // At the end of the file (the scan is at the end too): the answers still due.
  Wait BeforeEnd();
  // `s` was written at now_ns (decoded = false: skipped as undecodable).
  void Written(const recording::Sample& s, bool decoded, int64_t now_ns);
  // n more samples of ANSWER topic #answer came from the system under test.
  void Received(size_t answer, uint64_t n) { received_[answer] += n; }
  bool AnswersComplete() const;
  // "nrmc/... (0 of 1 received)" for the topics still short (names from `names`).
  std::string Missing(const std::vector<std::string>& names) const;

  static constexpr int64_t kScanAheadNs = 2'000'000'000;
  bool lockstep() const { return config_.step >= 0; }
  uint64_t steps() const { return steps_; }
  uint64_t dropped_invalid() const { return dropped_invalid_; }
  const std::vector<uint64_t>& expected() const { return expected_; }
  const std::vector<uint64_t>& received() const { return received_; }

 private:
  // Moves the scanned answers written before source time `before_ns` into the expected counts.
  void Due(int64_t before_ns);
  Config config_;
  std::vector<uint64_t> expected_, received_;
  std::vector<std::multiset<int64_t>> pending_;  // scanned answers not yet due, by source time
  uint64_t steps_ = 0, dropped_invalid_ = 0;
  bool started_ = false;          // the first step sample was written
  int64_t first_step_ns_ = 0;     // its source time: earlier answers are not expected
  bool skipped_ = false;          // the last step sample was undecodable ...
  int64_t skipped_ns_ = 0;        // ... from this source time on its answers are not expected
  bool settled_ = false;          // the settle since the last step is done
  int64_t settle_until_ns_ = 0;   // set when the settle starts
  bool have_last_ = false;
  int64_t last_write_ns_ = 0, last_record_ns_ = 0;
};

}  // namespace nrmc::recorder
