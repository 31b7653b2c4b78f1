// Real video in (docs/design.md, "Real video in"): nrmc-video-source in place
// of camera-sim, composed as its own component with the tracker, the learner
// and the predictor (no servo, no robot: open loop), on a video the test
// writes (camera-sim's render of compose/textured.pbtxt's textured surface at
// the reference pose, FFV1, tracked by LK; the four blobs as a second case)
// with its OpenCV calibration file. The graph learns and predicts; the
// one-frame prediction error it reports is within 1.5x of the same world seen
// through camera-sim (the in-process driver's, same compose, N and seed). And
// the failures: a missing
// and a malformed intrinsics file, a camera that cannot be opened, a video
// that ends early -- each a clear message, and the graph stops cleanly.
// DDS domains 75, 77, 78, 79.
#include <cmath>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "config/config.h"
#include "core/closed_loop.h"
#include "process_util.h"
#include "world_video.h"

namespace nrmc::itest {
namespace {

constexpr unsigned kDomainRun = 77, kDomainEnds = 78, kDomainBad = 79, kDomainTextured = 75;

// learn 4 s, cancel 3 s, settle 1 s at 100 Hz, lockstep (the recorder tests' shortened run).
constexpr char kRun[] = "run { clock: LOCKSTEP rate_hz: 100 learn_seconds: 4 cancel_seconds: 3 settle_seconds: 1 }\n";
constexpr char kLkTracker[] = "feature_tracker { tracking { mode: LK } }\n";
constexpr char kCamera[] = "camera { fx: 400 fy: 400 cx: 160 cy: 120 width: 320 height: 240 }";
// compose/textured.pbtxt's world and tracker (N = 50 natural features, LK) with the test camera.
const std::string kTextured =
    std::string("camera_sim { ") + kCamera +
    " object { num_points: 50 size_m: 1.6 } motion { kind: \"oscillatory\" frequency_hz: 0.5 amplitude_deg: 20 }"
    " render { mode: TEXTURED surface { texture_px: 1536 } } }\n" +
    kLkTracker + "servo_controller { control { mode: PREDICTIVE gain: 10 } }\n";
// The default oscillatory motion's four blobs.
const std::string kBlobs = std::string("camera_sim { ") + kCamera + " }\n";

// The video's graph: video-source, tracker (its section: `tracker`), learner, predictor.
std::string VideoCompose(const std::string& source, const std::string& intrinsics, const std::string& tracker = "") {
  return std::string("name: \"video-open-loop\"\n") + kRun + tracker + "video_source { source: \"" + source +
         "\" intrinsics: \"" + intrinsics +
         "\" }\ncomponent { name: \"video-source\" }\ncomponent { name: \"feature-tracker\" }\n"
         "component { name: \"manifold-learner\" }\ncomponent { name: \"predictor\" }\n";
}

SimulationConfig WorldOf(const std::string& world) {
  auto compose = config::ParseCompose(std::string(kRun) + world, "world.pbtxt");
  EXPECT_TRUE(compose.ok()) << compose.status().ToString();
  if (!compose.ok()) return {};
  auto sim = config::ToSimulationConfig(*compose);
  EXPECT_TRUE(sim.ok()) << sim.status().ToString();
  return sim.ok() ? *sim : SimulationConfig{};
}

// `world`'s frames as a video (camera-sim's render at the reference pose),
// through the graph open loop; its one-frame prediction error against the same
// world through camera-sim (the same compose and seed, in process: == the graph,
// tests/integration).
void OpenLoopAgainstCameraSim(const std::string& world, const std::string& tracker, unsigned domain,
                              const char* what) {
  TempDir tmp("nrmc-video-source");
  ASSERT_TRUE(tmp.ok());
  const SimulationConfig sim = WorldOf(world);
  ASSERT_EQ(WriteWorldVideo(tmp / "world.mkv", sim, 800).size(), 800u);
  WriteCalibration(tmp / "camera.yaml", sim.camera);
  WriteFile(tmp / "video.pbtxt", VideoCompose(tmp / "world.mkv", tmp / "camera.yaml", tracker));
  const LaunchResult run = Launch(tmp / "video.pbtxt", domain, tmp / "out", 120, {"--quiet"});
  ASSERT_EQ(run.run.exit_code, 0) << Tail(run.lines);
  ASSERT_FALSE(run.summary.empty()) << Tail(run.lines);
  std::printf("[video-source] %s: graph summary:\n%s\n", what, run.summary.c_str());
  EXPECT_NE(run.summary.find("\"ended\": \"the cancelling frames are done (300)\""), std::string::npos) << run.summary;
  EXPECT_EQ(JsonNumber(run.summary, "frames").value_or(-1), 700);
  EXPECT_EQ(JsonNumber(run.summary, "cancel_start").value_or(-1), 400);
  EXPECT_EQ(JsonNumber(run.summary, "model_version").value_or(-1), 1);
  const double video_error = JsonNumber(run.summary, "prediction_error_px").value_or(NAN);
  EXPECT_EQ(JsonNumber(run.summary, "prediction_error_frames").value_or(-1), 199);  // frames 501..699 predicted from 500..698
  ASSERT_TRUE(std::isfinite(video_error)) << run.summary;
  // Per horizon, against the tracked features of the frame predicted (no ground truth): each
  // counted over the predictions from settle_seconds on, and better than holding the features still.
  const struct {
    const char* name;
    int count;
  } horizons[] = {{"1_frame", 199}, {"50_ms", 195}, {"150_ms", 185}, {"200_ms", 180}};
  for (const auto& h : horizons) {
    const double e = JsonNested(run.summary, h.name, "rms_px").value_or(NAN);
    const double hold = JsonNested(run.summary, h.name, "hold_rms_px").value_or(NAN);
    std::printf("[video-source] %s: %-7s prediction error %.4f px, holding the features %.4f px\n", what, h.name, e, hold);
    EXPECT_EQ(JsonNested(run.summary, h.name, "count").value_or(-1), h.count) << h.name;
    EXPECT_LT(e, hold) << h.name;
  }
  EXPECT_DOUBLE_EQ(JsonNested(run.summary, "1_frame", "rms_px").value_or(NAN), video_error);

  auto through_sim = RunSimulation(sim);
  ASSERT_TRUE(through_sim.ok()) << through_sim.status().ToString();
  const double sim_error = through_sim->prediction_rms_px;
  std::printf("[video-source] %s: one-frame prediction error: video open loop %.4f px, camera-sim closed loop %.4f px "
              "(%.2fx)\n",
              what, video_error, sim_error, video_error / sim_error);
  EXPECT_LE(video_error, 1.5 * sim_error);
  // The longer horizons too (camera-sim's against the truth, the video's against the features).
  ASSERT_EQ(through_sim->prediction_ahead_rms_px.size(), 3u);
  for (int h = 1; h < 4; ++h) {
    const double video = JsonNested(run.summary, horizons[h].name, "rms_px").value_or(NAN);
    const double sim_h = through_sim->prediction_ahead_rms_px[h - 1];
    std::printf("[video-source] %s: %s prediction error: video open loop %.4f px, camera-sim closed loop %.4f px (%.2fx)\n",
                what, horizons[h].name, video, sim_h, video / sim_h);
    EXPECT_LE(video, 1.5 * sim_h) << horizons[h].name;
  }
}

TEST(VideoSourceTest, OpenLoopOnAGeneratedTexturedVideoTrackedByLkPredictsAsWellAsThroughCameraSim) {
  OpenLoopAgainstCameraSim(kTextured, kLkTracker, kDomainTextured,
                           "textured, 50 LK features");
}

TEST(VideoSourceTest, OpenLoopOnAGeneratedBlobVideoPredictsAsWellAsThroughCameraSim) {
  OpenLoopAgainstCameraSim(kBlobs, "", kDomainRun, "blobs");
}

TEST(VideoSourceTest, AVideoThatEndsStopsTheGraphWithItsSummary) {
  TempDir tmp("nrmc-video-source");
  ASSERT_TRUE(tmp.ok());
  const SimulationConfig sim = WorldOf(kTextured);
  WriteWorldVideo(tmp / "short.mkv", sim, 550);  // 400 learning, 150 of the 300 cancelling frames
  WriteCalibration(tmp / "camera.yaml", sim.camera);
  WriteFile(tmp / "video.pbtxt",
            VideoCompose(tmp / "short.mkv", tmp / "camera.yaml", kLkTracker));
  const LaunchResult run = Launch(tmp / "video.pbtxt", kDomainEnds, tmp / "out", 120, {"--quiet"});
  ASSERT_EQ(run.run.exit_code, 0) << Tail(run.lines);
  EXPECT_NE(run.summary.find("\"ended\": \"the video ended after 550 frames\""), std::string::npos) << run.summary;
  EXPECT_EQ(JsonNumber(run.summary, "frames").value_or(-1), 550);
  EXPECT_TRUE(std::isfinite(JsonNumber(run.summary, "prediction_error_px").value_or(NAN))) << run.summary;
}

TEST(VideoSourceTest, BadIntrinsicsOrCameraFailTheRunNamingIt) {
  TempDir tmp("nrmc-video-source");
  ASSERT_TRUE(tmp.ok());
  const SimulationConfig sim = WorldOf(kBlobs);
  WriteWorldVideo(tmp / "v.mkv", sim, 20);
  WriteCalibration(tmp / "camera.yaml", sim.camera);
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
