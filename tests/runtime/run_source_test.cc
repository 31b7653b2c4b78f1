// The run source's end (runtime/run_source.h, docs/design.md "Run phases"):
// the summary files, the model's timeout and what the loop ends with. No DDS.
#include "runtime/run_source.h"

#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "runtime/topic_table.h"
#include "temp_dir.h"

namespace nrmc::runtime {
namespace {

std::string Read(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(RunSourceTest, TheSummaryGoesToTheJsonFileAndItsTextBesideIt) {
  TempDir tmp("nrmc-run-source");
  ASSERT_TRUE(tmp.ok());
  JsonObject j;
  j.Add("frames", 700.0);
  ASSERT_TRUE(WriteRunSummary(tmp / "summary.json", j, "the summary\n").ok());
  EXPECT_EQ(Read(tmp / "summary.json"), j.ToString() + "\n");
  EXPECT_EQ(Read(tmp / "summary.txt"), "the summary\n");
  ASSERT_TRUE(WriteRunSummary(tmp / "plain", j, "text\n").ok());  // no .json: .txt appended
  EXPECT_EQ(Read(tmp / "plain.txt"), "text\n");
  EXPECT_TRUE(WriteRunSummary("", j, "stdout only\n").ok());
  const Status bad = WriteRunSummary(tmp / "no-such-dir/summary.json", j, "x\n");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.message(), "cannot write the summary to " + tmp / "no-such-dir/summary.json");
}

TEST(RunSourceTest, TheLoopEndsOkOnlyOnceTheRunWasSummarised) {
  EXPECT_TRUE(RunSourceLoopEnd(Status::Ok(), true, "camera-sim").ok());
  const Status early = RunSourceLoopEnd(Status::Ok(), false, "camera-sim");
  ASSERT_FALSE(early.ok());
  EXPECT_EQ(early.message(), "stopped before the run ended");
  const Status failed = RunSourceLoopEnd(Status::Io("frame 3: no disk"), true, "video-source");
  ASSERT_FALSE(failed.ok());
  EXPECT_EQ(failed.message(), "frame 3: no disk");  // the loop's error wins
  EXPECT_EQ(NoModelWithin(2.5).message(), "no model on " + std::string(topics::kModel) + " after 2.500000 s (model_timeout_s)");
}

}  // namespace
}  // namespace nrmc::runtime
