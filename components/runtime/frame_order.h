// The frame order of one periodic input (docs/design.md, "Clocks"): a sample
// for a frame that cannot be the next is refused, so one forged sample for a
// later frame cannot make a stage take the real frames for old ones (it once
// stalled a lockstep run for ever).
// - Lockstep: frames are contiguous (frame k + 1 is rendered after the twist
//   for k), so after frame L only L + 1 can come, or L again (a resend, which
//   the stage answers from its cache). Older frames are refused (replayed or
//   out of order) in both clocks.
// - Realtime: frames may be skipped, never faster than the clock. A frame
//   more than slack (max(2, 0.1 s of frames)) ahead of where the clock could
//   have brought the frames since the first sample (rate_hz + 1 %) is refused;
//   when the frames stay behind the clock for half a second (the sender
//   stalled and restarted its schedule) the reference moves back to them; a
//   late burst that catches up (this node stalled) leaves it where it is.
// The first sample (a node that starts or restarts) sets the reference. When
// that first sample was itself late (this node took it long after it came:
// a slow start), every frame after it looks ahead of the clock, by as much as
// the first one was late; so an unbroken run of frames that are all ahead,
// newer each time and keeping to the clock among themselves, for
// kAheadHoldNs (and at least kAheadHoldFrames) moves the reference to them.
// One forged frame cannot do that: the next real frame is within the clock
// and breaks the run.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

namespace nrmc::runtime {

class FrameOrder {
 public:
  FrameOrder(bool realtime, double rate_hz) : realtime_(realtime), rate_hz_(rate_hz) {}
  // Why `frame`, received at `now_ns`, cannot be the next one; nothing when it can
  // (and it becomes the last frame when it is newer).
  std::optional<std::string> Check(uint64_t frame, int64_t now_ns);
  // The newest frame accepted, if any.
  std::optional<uint64_t> last() const { return last_; }
  // Realtime: the frames between accepted ones that never came (a keep-last
  // reader kept a newer one, or the sender skipped them), and the frames accepted.
  uint64_t skipped() const { return skipped_; }
  uint64_t accepted() const { return accepted_; }

 private:
  bool realtime_;
  double rate_hz_;
  std::optional<uint64_t> last_;
  uint64_t skipped_ = 0, accepted_ = 0;
  void Accept(uint64_t frame);  // a newer frame becomes the last
  static constexpr int64_t kBehindHoldNs = 500'000'000;
  uint64_t anchor_frame_ = 0;  // realtime: a frame and when it came
  int64_t anchor_ns_ = 0;
  std::optional<int64_t> behind_since_ns_;  // when the frames fell behind the clock
  static constexpr int64_t kAheadHoldNs = 100'000'000;
  static constexpr int kAheadHoldFrames = 3;
  struct AheadRun {
    uint64_t first_frame, last_frame;
    int64_t first_ns;
    int count;
  };
  std::optional<AheadRun> ahead_;  // the frames ahead of the clock since the last one within it
  double Slack() const { return rate_hz_ * 0.1 > 2.0 ? rate_hz_ * 0.1 : 2.0; }  // frames
  // The highest frame the clock allows at now_ns, counted from a frame and when it came.
  double Reachable(uint64_t from_frame, int64_t from_ns, int64_t now_ns) const;
};

}  // namespace nrmc::runtime
