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

}  // namespace
}  // namespace nrmc::runtime
