// Which frame can be the next one (runtime/frame_order.h, docs/design.md
// "Clocks"): pure, no DDS.
#include "runtime/frame_order.h"

#include <gtest/gtest.h>

namespace nrmc::runtime {
namespace {

constexpr int64_t kMs = 1000000;

TEST(FrameOrderTest, LockstepTakesOnlyTheNextFrameOrARepeat) {
  FrameOrder order(false, 100);
  EXPECT_FALSE(order.Check(40, 0));  // the first sets the reference (a node that starts late)
  EXPECT_FALSE(order.Check(41, 0));
  EXPECT_FALSE(order.Check(41, 0));  // a resend
  const auto future = order.Check(43, 0);
  ASSERT_TRUE(future);
  EXPECT_EQ(*future, "frame 43 cannot be the next after frame 41 (lockstep frames are contiguous)");
  const auto ahead = order.Check(141, 0);
  ASSERT_TRUE(ahead);
  const auto old = order.Check(20, 0);
  ASSERT_TRUE(old);
  EXPECT_EQ(*old, "frame 20 is older than the last frame 41 (replayed or out of order)");
  EXPECT_EQ(order.last(), 41u);  // refused frames change nothing
  EXPECT_FALSE(order.Check(42, 0));
}

TEST(FrameOrderTest, RealtimeFramesMaySkipButNotOutrunTheClock) {
  FrameOrder order(true, 100);  // slack max(2, 10) frames
  EXPECT_FALSE(order.Check(0, 0));
  EXPECT_FALSE(order.Check(3, 30 * kMs));    // images dropped on the way
  EXPECT_FALSE(order.Check(14, 40 * kMs));   // within the slack
  const auto flood = order.Check(1000000000, 50 * kMs);
  ASSERT_TRUE(flood);
  EXPECT_NE(flood->find("frame 1000000000 is ahead of the clock (at most frame 15 by now at 100 Hz)"), std::string::npos)
      << *flood;
  EXPECT_TRUE(order.Check(40, 50 * kMs));
  // The sender stalled 2 s and restarted its schedule: the frames come 200 later and stay
  // behind; reachable, and after half a second behind the reference moves back to them.
  uint64_t k = 60;
  for (int64_t t = 2000; t <= 2500; t += 10) EXPECT_FALSE(order.Check(k++, t * kMs)) << k;
  EXPECT_FALSE(order.Check(k, 2510 * kMs));
  EXPECT_TRUE(order.Check(k + 100, 2520 * kMs));  // the clock cannot have got there since the stall
  EXPECT_TRUE(order.Check(50, 2520 * kMs));       // older than the last
  EXPECT_EQ(order.last(), k);
}

// The frames that never came between accepted ones are counted (the node says so at the
// end of a realtime run: where in the graph a dropped frame was lost); refused and repeated
// frames are not.
TEST(FrameOrderTest, RealtimeCountsTheFramesThatNeverCame) {
  FrameOrder order(true, 100);
  EXPECT_FALSE(order.Check(5, 0));  // the first: nothing before it counts
  EXPECT_FALSE(order.Check(6, 10 * kMs));
  EXPECT_FALSE(order.Check(9, 40 * kMs));  // 7 and 8 never came
  EXPECT_FALSE(order.Check(9, 41 * kMs));  // a repeat
  EXPECT_TRUE(order.Check(8, 42 * kMs));   // older: refused
  EXPECT_TRUE(order.Check(100000, 50 * kMs));  // ahead of the clock: refused
  EXPECT_FALSE(order.Check(10, 50 * kMs));
  EXPECT_EQ(order.skipped(), 2u);
  EXPECT_EQ(order.accepted(), 4u);
}

// This node stalled 1 s: the 16 frames its reader kept come at once, late, then the frames
// come on time again. None is refused (the reference stays: the first late frame of the
// burst once became the reference, and the on-time frames after it looked ahead).
TEST(FrameOrderTest, RealtimeBurstAfterThisNodeStalledIsAccepted) {
  FrameOrder order(true, 100);
  for (uint64_t k = 0; k <= 100; ++k) ASSERT_FALSE(order.Check(k, static_cast<int64_t>(k) * 10 * kMs)) << k;
  for (uint64_t k = 185; k <= 200; ++k) ASSERT_FALSE(order.Check(k, 2000 * kMs)) << k;  // the backlog
  for (uint64_t k = 201; k <= 400; ++k) ASSERT_FALSE(order.Check(k, static_cast<int64_t>(k) * 10 * kMs)) << k;
  // And the clock still bounds what may come.
  EXPECT_TRUE(order.Check(500, 4010 * kMs));
}

// This node took its first frame 300 ms after it came (a slow start at 1 kHz): every
// frame after it looked ahead of the clock by 200 frames beyond the slack, and the
// 1 % rate margin would have taken 20 000 frames to absorb that. A run of frames all
// ahead, keeping to the clock among themselves, moves the reference after 0.1 s.
TEST(FrameOrderTest, RealtimeLateFirstFrameIsNotTheReferenceForLong) {
  FrameOrder order(true, 1000);  // slack 100 frames
  EXPECT_FALSE(order.Check(0, 300 * kMs));
  int refused = 0;
  for (uint64_t k = 300; k <= 1300; ++k) {
    const auto why = order.Check(k, static_cast<int64_t>(k + 1) * kMs);
    if (why) {
      ++refused;
      EXPECT_NE(why->find("ahead of the clock"), std::string::npos) << *why;
      EXPECT_LT(k, 420u) << "still refused after the hold: " << *why;
    }
  }
  EXPECT_GE(refused, 95);  // refused until the hold (0.1 s) is over, not longer
  EXPECT_LE(refused, 101);
  EXPECT_EQ(order.last(), 1300u);
  // The new reference still bounds what may come.
  EXPECT_TRUE(order.Check(5000, 1302 * kMs));
  EXPECT_FALSE(order.Check(1301, 1302 * kMs));
}

// Forged frames far ahead, however many and for however long, never move the reference
// while the real frames keep coming: each real frame is within the clock and ends the run.
TEST(FrameOrderTest, RealtimeForgedFramesAheadNeverBecomeTheReference) {
  FrameOrder order(true, 100);
  for (uint64_t k = 0; k <= 300; ++k) {
    const int64_t t = static_cast<int64_t>(k) * 10 * kMs;
    ASSERT_FALSE(order.Check(k, t)) << k;
    ASSERT_TRUE(order.Check(1'000'000 + k, t + kMs)) << k;
    ASSERT_TRUE(order.Check(1'000'000 + k, t + 2 * kMs)) << k;
  }
  EXPECT_EQ(order.last(), 300u);
  // A run ahead that outruns its own clock (a jump every sample) does not move it either.
  for (uint64_t i = 0; i < 100; ++i)
    ASSERT_TRUE(order.Check(2'000'000 + 1000 * i, (3010 + static_cast<int64_t>(i) * 10) * kMs)) << i;
  EXPECT_EQ(order.last(), 300u);
}

}  // namespace
}  // namespace nrmc::runtime
