// A component that joins after the model was published still gets it: the
// model topic is transient-local, so a predictor started late receives model
// v1 and the run cancels (tests/integration/data/late-predictor.pbtxt).
//
// DDS domains (one per test; every integration test has its own, 100..229):
//   110 LatePredictorGetsModel
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "process_util.h"

namespace nrmc::itest {
namespace {

constexpr unsigned kDomainLatePredictor = 110;

TEST(LateJoinTest, LatePredictorGetsModel) {
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  const auto start = Clock::now();
  std::string error;
  std::unique_ptr<Process> launch =
      Process::Start({LaunchBinary(), DataFile("late-predictor.pbtxt"), "--domain", std::to_string(kDomainLatePredictor),
                      "--out", tmp / "out", "--timeout", "90"},
                     &error);
  ASSERT_NE(launch, nullptr) << error;
  ASSERT_TRUE(launch->Wait(120)) << "nrmc-launch still running after 120 s\n" << Tail(launch->lines());
  std::printf("[integration] late predictor run: %.1f s\n", SecondsSince(start));
  const std::vector<std::string>& lines = launch->lines();
  ASSERT_EQ(launch->exit_code(), 0) << Tail(lines, 80);

  // The order in the launcher's output: model published, then the predictor started.
  const long published = FindLine(lines, "[manifold-learner] model v1 published");
  const long started = FindLine(lines, "launcher: started predictor");
  const long got = FindLine(lines, "[predictor] predictor: model v1");
  ASSERT_GE(published, 0) << Tail(lines, 80);
  ASSERT_GE(started, 0) << Tail(lines, 80);
  ASSERT_GE(got, 0) << "the late predictor never got the model\n" << Tail(lines, 80);
  EXPECT_LT(published, started) << "the predictor started before the model was published: the test proves nothing\n"
                                << Tail(lines, 80);
  EXPECT_LT(started, got);
  // The servo waited for the predictions: frame 1000 (the first cancelling
  // frame) was sent again until the late predictor answered it.
  EXPECT_GE(FindLine(lines, "lockstep: no twist for frame 1000"), published);

  const std::string summary = ReadFile(tmp / "out/summary.json");
  ASSERT_FALSE(summary.empty());
  const std::optional<double> ratio = JsonNumber(summary, "ratio");
  ASSERT_TRUE(ratio.has_value()) << summary;
  std::printf("[integration] late predictor: ratio %.5f, resends %.0f\n", *ratio,
              JsonNumber(summary, "lockstep_resends").value_or(-1));
  EXPECT_LT(*ratio, 0.1);
  EXPECT_GT(*ratio, 0.0);
  EXPECT_GT(JsonNumber(summary, "lockstep_resends").value_or(0), 0);
  EXPECT_EQ(JsonNumber(summary, "cancel_frames").value_or(0), 600);
  for (const Started& s : StartedPids(lines)) EXPECT_TRUE(ProcessGone(s.pid)) << s.name << " left behind";
}

}  // namespace
}  // namespace nrmc::itest
