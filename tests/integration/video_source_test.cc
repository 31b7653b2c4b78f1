// Real video in (docs/design.md, "Real video in"): nrmc-video-source in place
// of camera-sim, composed as its own component with the tracker, the learner
// and the predictor (no servo, no robot: open loop), on a video the test
// writes (the oscillatory blobs at the reference pose, H.264) with its OpenCV
// calibration file. The graph learns and predicts; the one-frame prediction
// error it reports is within 1.5x of the same motion seen through camera-sim
// (the in-process driver's, same camera and run). And the failures: a missing
// and a malformed intrinsics file, a camera that cannot be opened, a video
// that ends early -- each a clear message, and the graph stops cleanly.
// DDS domains 77, 78, 79.
#include <cmath>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "world_video.h"
#include "config/config.h"
#include "core/closed_loop.h"
#include "process_util.h"

namespace nrmc::itest {
namespace {

constexpr unsigned kDomainRun = 77, kDomainEnds = 78, kDomainBad = 79;

Intrinsics TestCamera() {
  Intrinsics k;
  k.fx = k.fy = 400;
  k.cx = 160;
  k.cy = 120;
  k.width = 320;
  k.height = 240;
  return k;
}

// learn 4 s, cancel 3 s, settle 1 s at 100 Hz, lockstep (the recorder tests' shortened run).
constexpr char kRun[] = "run { clock: LOCKSTEP rate_hz: 100 learn_seconds: 4 cancel_seconds: 3 settle_seconds: 1 }\n";

std::string VideoCompose(const std::string& source, const std::string& intrinsics) {
  return std::string("name: \"video-open-loop\"\n") + kRun + "video_source { source: \"" + source + "\" intrinsics: \"" +
         intrinsics +
         "\" }\ncomponent { name: \"video-source\" }\ncomponent { name: \"feature-tracker\" }\n"
         "component { name: \"manifold-learner\" }\ncomponent { name: \"predictor\" }\n";
}

TEST(VideoSourceTest, OpenLoopOnAGeneratedVideoPredictsAsWellAsThroughCameraSim) {
  TempDir tmp("nrmc-video-source");
  ASSERT_TRUE(tmp.ok());
  const Intrinsics k = TestCamera();
  WriteBlobVideo(tmp / "oscillatory.mkv", k, 800, 100);
  WriteCalibration(tmp / "camera.yaml", k);
  WriteFile(tmp / "video.pbtxt", VideoCompose(tmp / "oscillatory.mkv", tmp / "camera.yaml"));
  const LaunchResult run = Launch(tmp / "video.pbtxt", kDomainRun, tmp / "out", 120, {"--quiet"});
  ASSERT_EQ(run.run.exit_code, 0) << Tail(run.lines);
  ASSERT_FALSE(run.summary.empty()) << Tail(run.lines);
  std::printf("[video-source] graph summary:\n%s\n", run.summary.c_str());
  EXPECT_NE(run.summary.find("\"ended\": \"the cancelling frames are done (300)\""), std::string::npos) << run.summary;
  EXPECT_EQ(JsonNumber(run.summary, "frames").value_or(-1), 700);
  EXPECT_EQ(JsonNumber(run.summary, "cancel_start").value_or(-1), 400);
  EXPECT_EQ(JsonNumber(run.summary, "model_version").value_or(-1), 1);
  const double video_error = JsonNumber(run.summary, "prediction_error_px").value_or(NAN);
  EXPECT_EQ(JsonNumber(run.summary, "prediction_error_frames").value_or(-1), 199);  // frames 501..699 predicted from 500..698
  ASSERT_TRUE(std::isfinite(video_error)) << run.summary;

  // The same motion through camera-sim: the same camera and run, in process (== the graph, tests/integration).
  auto compose = config::ParseCompose(std::string(kRun) +
                                          "camera_sim { camera { fx: 400 fy: 400 cx: 160 cy: 120 width: 320 height: 240 } }\n",
                                      "camera-sim.pbtxt");
  ASSERT_TRUE(compose.ok()) << compose.status().ToString();
  auto sim = config::ToSimulationConfig(*compose);
  ASSERT_TRUE(sim.ok()) << sim.status().ToString();
  auto through_sim = RunSimulation(*sim);
  ASSERT_TRUE(through_sim.ok()) << through_sim.status().ToString();
  const double sim_error = through_sim->prediction_rms_px;
  std::printf("[video-source] one-frame prediction error: video open loop %.4f px, camera-sim closed loop %.4f px (%.2fx)\n",
              video_error, sim_error, video_error / sim_error);
  EXPECT_LE(video_error, 1.5 * sim_error);
}

TEST(VideoSourceTest, AVideoThatEndsStopsTheGraphWithItsSummary) {
  TempDir tmp("nrmc-video-source");
  ASSERT_TRUE(tmp.ok());
  const Intrinsics k = TestCamera();
  WriteBlobVideo(tmp / "short.mkv", k, 550, 100);  // 400 learning, 150 of the 300 cancelling frames
  WriteCalibration(tmp / "camera.yaml", k);
  WriteFile(tmp / "video.pbtxt", VideoCompose(tmp / "short.mkv", tmp / "camera.yaml"));
  const LaunchResult run = Launch(tmp / "video.pbtxt", kDomainEnds, tmp / "out", 120, {"--quiet"});
  ASSERT_EQ(run.run.exit_code, 0) << Tail(run.lines);
  EXPECT_NE(run.summary.find("\"ended\": \"the video ended after 550 frames\""), std::string::npos) << run.summary;
  EXPECT_EQ(JsonNumber(run.summary, "frames").value_or(-1), 550);
  EXPECT_TRUE(std::isfinite(JsonNumber(run.summary, "prediction_error_px").value_or(NAN))) << run.summary;
}

TEST(VideoSourceTest, BadIntrinsicsOrCameraFailTheRunNamingIt) {
  TempDir tmp("nrmc-video-source");
  ASSERT_TRUE(tmp.ok());
  const Intrinsics k = TestCamera();
  WriteBlobVideo(tmp / "v.mkv", k, 20, 100);
  WriteCalibration(tmp / "camera.yaml", k);
  WriteFile(tmp / "malformed.yaml", "%YAML:1.0\nimage_width: 320\ncamera_matrix: [ 1, 2\n");
  const auto fails = [&](const std::string& name, const std::string& source, const std::string& intrinsics,
                         const std::string& says) {
    WriteFile(tmp / (name + ".pbtxt"), VideoCompose(source, intrinsics));
    const LaunchResult run = Launch(tmp / (name + ".pbtxt"), kDomainBad, tmp / ("out-" + name), 60, {"--quiet"});
    EXPECT_EQ(run.run.exit_code, 1) << name << "\n" << Tail(run.lines);
    EXPECT_NE(run.run.output.find("launcher: run failed: video-source failed"), std::string::npos) << name << "\n"
                                                                                                    << run.run.output;
    EXPECT_NE(run.run.output.find(says), std::string::npos) << name << "\n" << run.run.output;
    std::printf("[video-source] %s: exit %d after %.1f s\n", name.c_str(), run.run.exit_code, run.run.seconds);
  };
  fails("missing-intrinsics", tmp / "v.mkv", tmp / "none.yaml", "calibration " + tmp / "none.yaml" + ": no such file");
  fails("malformed-intrinsics", tmp / "v.mkv", tmp / "malformed.yaml",
        "calibration " + tmp / "malformed.yaml" + ": does not parse");
  fails("no-camera", "camera:97", tmp / "camera.yaml", "video source camera:97: the camera cannot be opened");
}

// As every component's (cli_test.cc): a bad configuration is file:line and field, exit 2.
TEST(VideoSourceTest, CliRejectsBadConfigurationsAndFlags) {
  const std::string binary = std::string(NRMC_BUILD_DIR) + "/bin/nrmc-video-source";
  const RunResult range = RunCommand({binary, "--config", DataFile("bad-range-component.pbtxt"), "--domain", "79"}, 20);
  ASSERT_TRUE(range.started) << range.output;
  EXPECT_EQ(range.exit_code, 2) << range.output;
  EXPECT_NE(range.output.find("bad-range-component.pbtxt:4:"), std::string::npos) << range.output;
  EXPECT_NE(range.output.find("run.rate_hz"), std::string::npos) << range.output;
  TempDir tmp("nrmc-video-source");
  ASSERT_TRUE(tmp.ok());
  WriteFile(tmp / "empty-source.pbtxt", "intrinsics: \"camera.yaml\"\n");
  const RunResult empty = RunCommand({binary, "--config", tmp / "empty-source.pbtxt", "--domain", "79"}, 20);
  EXPECT_EQ(empty.exit_code, 2) << empty.output;
  EXPECT_NE(empty.output.find("source: empty: a video file, camera:N or /dev/videoN"), std::string::npos) << empty.output;
  const RunResult unknown = RunCommand({binary, "--bogus"}, 20);
  EXPECT_EQ(unknown.exit_code, 2) << unknown.output;
  EXPECT_NE(unknown.output.find("unknown argument '--bogus'"), std::string::npos) << unknown.output;
}

}  // namespace
}  // namespace nrmc::itest
