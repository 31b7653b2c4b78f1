// runtime/rate_watch.h: a fixed-rate source says once when it cannot keep its rate, why
// (its own work against the frame, or starved), and once when it keeps it again.
#include "runtime/rate_watch.h"

#include <gtest/gtest.h>

namespace nrmc::runtime {
namespace {

constexpr int64_t kUs = 1000;

TEST(RateWatchTest, SaysOnceWhenTheWorkFillsTheFrameAndOnceWhenItKeepsUpAgain) {
  RateWatch watch("camera-sim", 1000);  // windows of 1000 ticks
  std::vector<std::string> said;
  int64_t frame = 0;
  auto run = [&](int ticks, int slip_every, int64_t work_ns) {
    for (int i = 0; i < ticks; ++i, ++frame)
      if (auto line = watch.Tick(slip_every > 0 && i % slip_every == 0, work_ns, frame)) said.push_back(*line);
  };
  run(2000, 0, 300 * kUs);     // 2 s on time
  run(1000, 50, 300 * kUs);    // 2 % slips: not worth a word
  EXPECT_TRUE(said.empty());
  run(3000, 2, 950 * kUs);     // half the ticks slip, the work is 0.95 ms of 1 ms: said once
  ASSERT_EQ(said.size(), 1u);
  EXPECT_EQ(said[0],
            "camera-sim: cannot keep 1000 Hz: 500 of the 1000 frames before frame 3999 came more than a frame late "
            "(a tick's own work: median 0.950 ms of the 1.000 ms frame; the work alone fills the frame: a lower rate, "
            "or the image over shared memory (docs/design.md \"Shared memory\"))");
  run(1000, 20, 300 * kUs);    // 5 %: not yet on time
  EXPECT_EQ(said.size(), 1u);
  run(1000, 0, 300 * kUs);     // a whole window on time
  ASSERT_EQ(said.size(), 2u);
  EXPECT_EQ(said[1], "camera-sim: keeping 1000 Hz again at frame 7999");
  EXPECT_EQ(watch.slips(), 20 + 1500 + 50);
  EXPECT_EQ(watch.slipping_windows(), 3);
}

TEST(RateWatchTest, SlipsWithLittleWorkAreStarvation) {
  RateWatch watch("camera-sim", 100);
  std::optional<std::string> line;
  for (int i = 0; i < 100 && !line; ++i) line = watch.Tick(i % 5 == 0, 2000 * kUs, i);
  ASSERT_TRUE(line);
  EXPECT_NE(line->find("20 of the 100 frames"), std::string::npos) << *line;
  EXPECT_NE(line->find("median 2.000 ms of the 10.000 ms frame; starved of the CPU"), std::string::npos) << *line;
}

}  // namespace
}  // namespace nrmc::runtime
