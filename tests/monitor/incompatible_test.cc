// A real incompatible pair: camera-sim configured for a realtime run (the
// image best-effort, keep-last 2) and feature-tracker left at lockstep (it
// reads the image reliable). They never match; `topics` and `watch` say why.
//
// DDS domains (tests/monitor: 180..189, one per test):
//   184 RealtimeCameraAndLockstepTracker
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "monitor_util.h"

namespace nrmc::itest {
namespace {

constexpr unsigned kDomainIncompatible = 184;

TEST(MonitorIncompatibleTest, RealtimeCameraAndLockstepTracker) {
  unsetenv("NRMC_HOST");
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  WriteFile(tmp / "realtime.pbtxt", "run { clock: REALTIME }\n");
  const std::string d = std::to_string(kDomainIncompatible);
  std::string error;
  std::unique_ptr<Process> watch = Process::Start({MonitorBinary(), "watch", "--domain", d}, &error);
  ASSERT_NE(watch, nullptr) << error;
  ASSERT_TRUE(watch->WaitForLine("nrmc-monitor: watching domain", 10).has_value()) << watch->output();
  std::unique_ptr<Process> camera =
      Process::Start({ComponentBinary("camera-sim"), "--config", tmp / "realtime.pbtxt", "--domain", d}, &error);
  ASSERT_NE(camera, nullptr) << error;
  std::unique_ptr<Process> tracker = Process::Start({ComponentBinary("feature-tracker"), "--domain", d}, &error);
  ASSERT_NE(tracker, nullptr) << error;
  const std::string host = KernelHostName();
  const std::string why = "nrmc/camera/image: incompatible QoS between writer camera-sim@" + host + " (pid " +
                          std::to_string(camera->pid()) + ") and reader feature-tracker@" + host + " (pid " +
                          std::to_string(tracker->pid()) +
                          "): reliability: writer offers best-effort, reader requests reliable";

  const std::optional<std::string> line = watch->WaitForLine("nrmc-monitor: incompatible qos: ", 15);
  ASSERT_TRUE(line.has_value()) << watch->output();
  EXPECT_EQ(*line, "nrmc-monitor: incompatible qos: " + why);

  const RunResult topics = RunMonitor({"topics"}, kDomainIncompatible);
  ASSERT_EQ(topics.exit_code, 0) << topics.output;
  const std::vector<std::string> lines = SplitLines(topics.output);
  const long warnings = FindLine(lines, "WARNINGS");
  ASSERT_GE(warnings, 0) << topics.output;
  EXPECT_GT(FindLine(lines, "  " + why), warnings) << topics.output;
  EXPECT_EQ(CountLines(lines, "incompatible QoS"), 1) << "only the image pair\n" << topics.output;
  // The other topics of the pair still match.
  const auto seen = ParseTopics(topics.output);
  ASSERT_TRUE(seen.count("nrmc/camera/object_model"));
  EXPECT_TRUE(seen.at("nrmc/camera/object_model").writers.count("camera-sim"));
  EXPECT_TRUE(seen.at("nrmc/camera/object_model").readers.count("feature-tracker"));
  EXPECT_EQ(topics.output.find("nrmc/camera/object_model: incompatible"), std::string::npos);
  std::printf("[monitor] nrmc-monitor topics (realtime camera, lockstep tracker):\n%s", topics.output.c_str());
}

}  // namespace
}  // namespace nrmc::itest
