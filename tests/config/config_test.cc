// The configuration library: every rejection names file, line and field;
// compose files are checked as a whole; the schema's defaults are the core's.
#include "config/config.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <sys/stat.h>

#include <gtest/gtest.h>

namespace nrmc::config {
namespace {

// Whether `text` contains `part` (the message shows both when not).
::testing::AssertionResult Contains(const std::string& text, const std::string& part) {
  if (text.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "'" << text << "' does not contain '" << part << "'";
}

// Parses `text` as a compose and returns the error message ("" if it parsed).
std::string ComposeError(const std::string& text) {
  auto r = ParseCompose(text, "file.pbtxt");
  return r.ok() ? "" : r.status().message();
}

std::string TempPath(const std::string& name) {
  return ::testing::TempDir() + "/" + name;
}

void WriteFile(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

// ---------------------------------------------------------------- parsing

TEST(ParseTextConfigTest, UnknownFieldNamesFileLineAndField) {
  Compose c;
  const Status st = ParseTextConfig("run {\n  rate_hz: 50\n  bogus_rate: 3\n}\n", "file.pbtxt", &c);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.code(), Code::kInvalidArgument);
  EXPECT_TRUE(Contains(st.message(), "file.pbtxt:3:"));
  EXPECT_TRUE(Contains(st.message(), "bogus_rate"));
}

TEST(ParseTextConfigTest, WrongTypeNamesFileLineAndColumn) {
  config::Run run;
  const Status st = ParseTextConfig("seed: 3\nrate_hz: \"fast\"\n", "run.pbtxt", &run);
  ASSERT_FALSE(st.ok());
  EXPECT_TRUE(Contains(st.message(), "run.pbtxt:2:"));
  EXPECT_TRUE(Contains(st.message(), "double"));
}

TEST(ParseTextConfigTest, SyntaxErrorNamesLine) {
  Compose c;
  const Status st = ParseTextConfig("run {\n  rate_hz: 50\n\n", "file.pbtxt", &c);
  ASSERT_FALSE(st.ok());
  EXPECT_TRUE(Contains(st.message(), "file.pbtxt:4:"));
}

TEST(ParseTextConfigTest, OutOfRangeNamesLineFieldValueAndRange) {
  Compose c;
  const Status st = ParseTextConfig("name: \"x\"\nrun {\n  seed: 2\n  rate_hz: -5\n}\n", "file.pbtxt", &c);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "file.pbtxt:4: field run.rate_hz = -5 is out of range (0, 10000]");
}

TEST(ParseTextConfigTest, InclusiveAndExclusiveBounds) {
  config::Run run;
  EXPECT_TRUE(ParseTextConfig("rate_hz: 10000", "f", &run).ok());
  EXPECT_EQ(run.rate_hz(), 10000);
  EXPECT_TRUE(ParseTextConfig("settle_seconds: 0", "f", &run).ok());
  const Status st = ParseTextConfig("intrinsics_error: 0.5", "f", &run);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "f:1: field intrinsics_error = 0.5 is out of range [0, 0.5)");
}

TEST(ParseTextConfigTest, NonFiniteDoublesAreRejected) {
  Compose c;
  Status st = ParseTextConfig("run {\n  learn_seconds: nan\n}\n", "file.pbtxt", &c);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "file.pbtxt:2: field run.learn_seconds = nan is not finite");
  // A field without a declared range too.
  st = ParseTextConfig("camera_sim {\n  reference_pose {\n    translation_m { x: inf }\n  }\n}\n", "file.pbtxt", &c);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "file.pbtxt:3: field camera_sim.reference_pose.translation_m.x = inf is not finite");
}

TEST(ParseTextConfigTest, NestedRangeNamesDottedPath) {
  Compose c;
  const Status st = ParseTextConfig("camera_sim {\n  camera {\n    fy: 700\n    fx: 0\n  }\n}\n", "file.pbtxt", &c);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "file.pbtxt:4: field camera_sim.camera.fx = 0 is out of range (0, 1000000]");
}

TEST(ParseTextConfigTest, IntegerAndRepeatedFieldsAreRangeChecked) {
  Compose c;
  Status st = ParseTextConfig("domain_id: 231\n", "file.pbtxt", &c);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "file.pbtxt:1: field domain_id = 231 is out of range [0, 230]");
  st = ParseTextConfig(
      "component { name: \"camera-sim\" }\n"
      "component {\n"
      "  name: \"predictor\"\n"
      "  restart { max_restarts: 5000 }\n"
      "}\n",
      "file.pbtxt", &c);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "file.pbtxt:4: field component[1].restart.max_restarts = 5000 is out of range [0, 1000]");
}

TEST(ParseTextConfigTest, UnspecifiedEnumIsRejected) {
  Compose c;
  const Status st =
      ParseTextConfig("servo_controller {\n  control {\n    mode: MODE_UNSPECIFIED\n  }\n}\n", "file.pbtxt", &c);
  ASSERT_FALSE(st.ok());
  EXPECT_TRUE(Contains(st.message(), "file.pbtxt:3: field servo_controller.control.mode = MODE_UNSPECIFIED"));
  EXPECT_TRUE(Contains(st.message(), "PASSIVE|FEEDBACK|PREDICTIVE|ORACLE"));
}

TEST(ParseTextConfigTest, SchemaRangesAgreeWithTheCore) {
  // The core's motion model rejects amplitudes above 80 degrees; so does the schema.
  CameraSimConfig c;
  Status st = ParseTextConfig("motion {\n  amplitude_deg: 85\n}\n", "sim.pbtxt", &c);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "sim.pbtxt:2: field motion.amplitude_deg = 85 is out of range [0, 80]");
  st = ParseTextConfig("depth { relative_error: 0.9 }\n", "sim.pbtxt", &c);
  ASSERT_FALSE(st.ok());
  EXPECT_TRUE(Contains(st.message(), "field depth.relative_error = 0.9 is out of range [0, 0.9)"));
  st = ParseTextConfig("object { num_points: 2 }\n", "sim.pbtxt", &c);
  ASSERT_FALSE(st.ok());
  EXPECT_TRUE(Contains(st.message(), "field object.num_points = 2 is out of range [3, 100000]"));
}

TEST(ParseTextConfigTest, MessageIsUnchangedOnError) {
  config::Run run;
  run.set_rate_hz(42);
  run.set_seed(9);
  EXPECT_FALSE(ParseTextConfig("rate_hz: 50\nseed: \"x\"\n", "f", &run).ok());  // parse error
  EXPECT_FALSE(ParseTextConfig("seed: 3\nrate_hz: -1\n", "f", &run).ok());       // range error
  EXPECT_FALSE(ParseTextConfig("seed: 3\nrate_hz: nan\n", "f", &run).ok());      // non-finite
  EXPECT_EQ(run.rate_hz(), 42);
  EXPECT_EQ(run.seed(), 9u);
  EXPECT_FALSE(run.has_learn_seconds());
}

TEST(ParseTextConfigTest, SuccessReplacesTheMessage) {
  config::Run run;
  run.set_seed(9);
  ASSERT_TRUE(ParseTextConfig("rate_hz: 50  # comment\n", "f", &run).ok());
  EXPECT_EQ(run.rate_hz(), 50);
  EXPECT_FALSE(run.has_seed());  // parse, not merge
}

TEST(LoadTextConfigTest, ReadsFileAndNamesItInErrors) {
  const std::string path = TempPath("tracker.pbtxt");
  WriteFile(path, "detect {\n  threshold: 30\n}\ntracking {\n  gate_px: -1\n}\n");
  FeatureTrackerConfig c;
  const Status st = LoadTextConfig(path, &c);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), path + ":5: field tracking.gate_px = -1 is out of range (0, 10000]");
  WriteFile(path, "detect {\n  threshold: 30\n}\n");
  ASSERT_TRUE(LoadTextConfig(path, &c).ok());
  EXPECT_EQ(c.detect().threshold(), 30);
  std::remove(path.c_str());
}

TEST(LoadTextConfigTest, UnreadableFile) {
  config::Run run;
  const Status st = LoadTextConfig("/nonexistent/dir/run.pbtxt", &run);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "cannot read /nonexistent/dir/run.pbtxt: No such file or directory");
}

// Hostile "files": a FIFO with no writer (would block a plain open), a
// device (endless bytes), a directory, a file over the size cap; each is an
// error naming the path at once.
TEST(LoadTextConfigTest, RefusesWhatIsNotASmallRegularFile) {
  config::Run run;
  const std::string fifo = TempPath("fifo.pbtxt");
  std::remove(fifo.c_str());
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  Status st = LoadTextConfig(fifo, &run);
  EXPECT_TRUE(Contains(st.message(), fifo + ": not a regular file")) << st.message();
  std::remove(fifo.c_str());
  for (const char* device : {"/dev/zero", "/dev/urandom", "/tmp"}) {
    st = LoadTextConfig(device, &run);
    EXPECT_TRUE(Contains(st.message(), std::string(device) + ": not a regular file")) << st.message();
  }
  const std::string big = TempPath("big.pbtxt");
  WriteFile(big, std::string((1 << 20) + 10, ' '));
  st = LoadTextConfig(big, &run);
  EXPECT_TRUE(Contains(st.message(), big + ": more than 1048576 bytes")) << st.message();
  auto compose = LoadCompose(big);
  EXPECT_TRUE(Contains(compose.status().message(), "more than 1048576 bytes")) << compose.status().message();
  std::remove(big.c_str());
}

// An empty compose file (or only comments) is refused: it would silently
// run the whole default graph. ParseCompose("") in code stays the default.
TEST(ComposeTest, EmptyComposeFileIsRefused) {
  const std::string path = TempPath("empty.pbtxt");
  for (const std::string& text : {std::string(""), std::string("  \n# only a comment\n\n")}) {
    WriteFile(path, text);
    auto r = LoadCompose(path);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().message(), path + ": empty compose file (no run, no component); compose/oscillatory.pbtxt "
                                           "is the default run");
  }
  std::remove(path.c_str());
}

TEST(CheckFieldsTest, ChecksMessagesBuiltInCode) {
  Compose c;
  c.mutable_run()->set_rate_hz(-1);
  EXPECT_EQ(CheckFields(c, "flags").message(), "flags: field run.rate_hz = -1 is out of range (0, 10000]");
  c.mutable_run()->set_rate_hz(100);
  EXPECT_TRUE(CheckFields(c, "flags").ok());
}

// ---------------------------------------------------------------- compose

TEST(ComposeTest, EmptyComposeGetsAllFiveComponents) {
  auto r = ParseCompose("", "empty.pbtxt");
  ASSERT_TRUE(r.ok()) << r.status().message();
  ASSERT_EQ(r->component_size(), 5);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(r->component(i).name(), KnownComponents()[i]);
  EXPECT_EQ(KnownComponents(), (std::vector<std::string>{"camera-sim", "feature-tracker", "manifold-learner",
                                                           "predictor", "servo-controller"}));
}

TEST(ComposeTest, AcceptsAFullComposeFile) {
  const std::string text = R"pb(
    name: "oscillatory-predictive"
    description: "the reference run"
    domain_id: 7
    run { clock: LOCKSTEP rate_hz: 50 learn_seconds: 8 cancel_seconds: 10 settle_seconds: 1 seed: 3 }
    camera_sim {
      motion { kind: "cardiac" heart_rate_hz: 1.1 }
      camera { fx: 600 fy: 600 }
      working_pose { translation_m { x: 0.01 } }
      summary_path: "/tmp/summary.json"
    }
    feature_tracker { detect { threshold: 30 } }
    manifold_learner { manifold { knots: 30 } }
    predictor { phase { gate_cycles: 0.2 } }
    servo_controller { control { mode: FEEDBACK gain: 5 } }
    component { name: "camera-sim" }
    component { name: "feature-tracker" restart { when: ON_FAILURE } }
    component { name: "servo-controller" start_delay_s: 0.5 }
  )pb";
  auto r = ParseCompose(text, "full.pbtxt");
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r->component_size(), 3);  // not filled in when given
  EXPECT_EQ(r->domain_id(), 7u);
  EXPECT_EQ(r->component(1).restart().when(), RestartPolicy::ON_FAILURE);
}

TEST(ComposeTest, UnknownComponentNamesLineAndField) {
  const std::string e = ComposeError(
      "component { name: \"camera-sim\" }\n"
      "component {\n"
      "  name: \"predicter\"\n"
      "}\n");
  EXPECT_TRUE(Contains(e, "file.pbtxt:3: field component[1].name: unknown component 'predicter'"));
  EXPECT_TRUE(Contains(e, "camera-sim, feature-tracker, manifold-learner, predictor, servo-controller"));
}

TEST(ComposeTest, ComponentWithoutName) {
  EXPECT_TRUE(Contains(ComposeError("component { name: \"camera-sim\" }\ncomponent { host: \"a\" }\n"),
              "file.pbtxt:2: field component[1].name: missing"));
}

TEST(ComposeTest, DuplicateComponentNamesBothLines) {
  const std::string e = ComposeError(
      "component { name: \"camera-sim\" }\n"
      "component { name: \"predictor\" }\n"
      "component { name: \"feature-tracker\" }\n"
      "component { name: \"predictor\" }\n");
  EXPECT_EQ(e, "file.pbtxt:4: field component[3].name: duplicate component 'predictor' (first on line 2)");
}

TEST(ComposeTest, MissingCameraSim) {
  const std::string e = ComposeError(
      "run { rate_hz: 100 }\n"
      "component { name: \"feature-tracker\" }\n"
      "component { name: \"predictor\" }\n");
  EXPECT_TRUE(Contains(e, "file.pbtxt:2: field component: no camera-sim component"));
}

TEST(ComposeTest, DisabledCameraSim) {
  EXPECT_TRUE(Contains(ComposeError("component {\n  name: \"camera-sim\"\n  enabled: false\n}\n"),
              "file.pbtxt:3: field component[0].enabled: camera-sim cannot be disabled"));
}

TEST(ComposeTest, VideoSourceInPlaceOfCameraSim) {
  const std::string video = "video_source { source: \"v.mp4\" intrinsics: \"cam.yaml\" }\n";
  auto ok = ParseCompose(video + "component { name: \"video-source\" }\ncomponent { name: \"feature-tracker\" }\n",
                         "file.pbtxt");
  ASSERT_TRUE(ok.ok()) << ok.status().message();
  EXPECT_EQ(RunSource(*ok), "video-source");
  // Its configuration waits for the others, as camera-sim's does.
  auto text = ComponentConfigText(*ok, "video-source");
  ASSERT_TRUE(text.ok());
  VideoSourceConfig c;
  ASSERT_TRUE(ParseTextConfig(*text, "v", &c).ok());
  EXPECT_EQ(c.source(), "v.mp4");
  ASSERT_EQ(c.await_components_size(), 1);
  EXPECT_EQ(c.await_components(0), "feature-tracker");
  EXPECT_TRUE(Contains(ComposeError(video + "component { name: \"video-source\" }\ncomponent { name: \"camera-sim\" }\n"),
                       "camera-sim and video-source exclude each other"));
  EXPECT_TRUE(Contains(ComposeError("component { name: \"video-source\" }\n"),
                       "field video_source.source: empty: a video file, camera:N or /dev/videoN"));
  EXPECT_TRUE(Contains(ComposeError("video_source { source: \"v.mp4\" }\ncomponent { name: \"video-source\" }\n"),
                       "field video_source.intrinsics: empty"));
  EXPECT_TRUE(Contains(ComposeError(video + "security: true\ncomponent { name: \"video-source\" }\n"),
                       "not with video-source yet"));
  EXPECT_TRUE(Contains(ComposeError(video + "component { name: \"video-source\" enabled: false }\n"),
                       "video-source cannot be disabled"));
  EXPECT_EQ(c.features(), TrackingConfig::BLOBS);  // the tracker's default mode
  // Natural features: video-source's model takes the tracker's mode (no camera_sim.render needed).
  const std::string lk = "feature_tracker { tracking { mode: LK } }\n";
  auto natural = ParseCompose(video + lk + "component { name: \"video-source\" }\ncomponent { name: \"feature-tracker\" }\n",
                              "file.pbtxt");
  ASSERT_TRUE(natural.ok()) << natural.status().message();
  auto natural_text = ComponentConfigText(*natural, "video-source");
  ASSERT_TRUE(natural_text.ok());
  ASSERT_TRUE(ParseTextConfig(*natural_text, "v", &c).ok());
  EXPECT_EQ(c.features(), TrackingConfig::LK);
  EXPECT_EQ(c.num_features(), 50);
  EXPECT_TRUE(Contains(ComposeError("video_source { source: \"v.mp4\" intrinsics: \"cam.yaml\" features: BLOBS }\n" + lk +
                                    "component { name: \"video-source\" }\n"),
                       "field video_source.features: BLOBS, but feature_tracker.tracking.mode is LK (they must agree)"));
}

TEST(ComposeTest, RunInsideAComponentSection) {
  const std::string e = ComposeError(
      "run { rate_hz: 100 }\n"
      "feature_tracker {\n"
      "  detect { threshold: 30 }\n"
      "  run { rate_hz: 50 }\n"
      "}\n");
  EXPECT_EQ(e, "file.pbtxt:4: field feature_tracker.run: set run in the compose file's top-level run section");
  EXPECT_TRUE(Contains(ComposeError("camera_sim {\n  run {}\n}\n"),
              "file.pbtxt:2: field camera_sim.run: set run in the compose file's top-level run section"));
}

TEST(ComposeTest, BadMotionKind) {
  const std::string e = ComposeError(
      "camera_sim {\n"
      "  object { num_points: 9 }\n"
      "  motion {\n"
      "    frequency_hz: 1\n"
      "    kind: \"spiral\"\n"
      "  }\n"
      "}\n");
  EXPECT_EQ(e, "file.pbtxt:5: field camera_sim.motion.kind: 'spiral' is not one of "
               "oscillatory|throbbing|cardiac|nonrigid");
}

TEST(ComposeTest, ZeroMotionAxis) {
  EXPECT_TRUE(Contains(ComposeError("camera_sim {\n  motion {\n    axis_w { x: 0 }\n  }\n}\n"),
              "file.pbtxt:3: field camera_sim.motion.axis_w: must be a finite non-zero vector"));
}

TEST(ComposeTest, SettleMustBeShorterThanCancel) {
  const std::string e = ComposeError("run {\n  cancel_seconds: 5\n  settle_seconds: 5\n}\n");
  EXPECT_EQ(e, "file.pbtxt:3: field run.settle_seconds: settle_seconds = 5 must be < cancel_seconds = 5");
  // Only cancel_seconds in the file: that is the field to blame.
  EXPECT_TRUE(Contains(ComposeError("run {\n  cancel_seconds: 1\n}\n"), "file.pbtxt:2: field run.cancel_seconds:"));
}

TEST(ComposeTest, LearningNeedsTwoFramesPerKnot) {
  std::string e = ComposeError("run {\n  rate_hz: 10\n  learn_seconds: 7\n}\n");
  EXPECT_TRUE(Contains(e, "file.pbtxt:3: field run.learn_seconds:"));
  EXPECT_TRUE(Contains(e, "gives 70 frames, too few for manifold_learner.manifold.knots = 40"));
  e = ComposeError("manifold_learner {\n  manifold {\n    knots: 600\n  }\n}\n");
  EXPECT_TRUE(Contains(e, "file.pbtxt:3: field manifold_learner.manifold.knots:"));
  EXPECT_TRUE(ComposeError("run { rate_hz: 10 learn_seconds: 8 }").empty());  // 80 frames, 40 knots
}

TEST(ComposeTest, PeriodSearchRange) {
  EXPECT_TRUE(Contains(ComposeError("manifold_learner {\n  manifold { min_period_s: 30 }\n}\n"),
              "file.pbtxt:2: field manifold_learner.manifold.min_period_s: min_period_s = 30 must be < "
                        "max_period_s = 20"));
}

TEST(ComposeTest, DetectAreaOrder) {
  EXPECT_TRUE(Contains(ComposeError("feature_tracker {\n  detect {\n    max_area_px: 2\n  }\n}\n"),
              "file.pbtxt:3: field feature_tracker.detect.max_area_px: max_area_px = 2 must be >= "
                        "min_area_px = 3"));
}

TEST(ComposeTest, RenderContrast) {
  EXPECT_TRUE(Contains(ComposeError("camera_sim {\n  render {\n    background: 100\n    peak: 90\n  }\n}\n"),
              "file.pbtxt:4: field camera_sim.render.peak:"));
}

TEST(ComposeTest, ErrorsBeforeTheWholeChecksWin) {
  // A range error is reported before any compose rule.
  EXPECT_EQ(ComposeError("component { name: \"bogus\" }\nrun { rate_hz: 0 }\n"),
            "file.pbtxt:2: field run.rate_hz = 0 is out of range (0, 10000]");
}

TEST(ComposeTest, LoadComposeNamesThePath) {
  const std::string path = TempPath("compose.pbtxt");
  WriteFile(path, "component { name: \"camera-sim\" }\ncomponent { name: \"camera-sim\" }\n");
  auto r = LoadCompose(path);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().message(), path + ":2: field component[1].name: duplicate component 'camera-sim' (first on line 1)");
  WriteFile(path, "run { seed: 5 }\n");
  r = LoadCompose(path);
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r->run().seed(), 5u);
  std::remove(path.c_str());
  EXPECT_TRUE(Contains(LoadCompose(path).status().message(), "cannot read " + path + ": "));
}

// ---------------------------------------------------------------- component texts

TEST(ComponentConfigTextTest, CopiesRunAndRoundTrips) {
  auto compose = ParseCompose(
      "run { rate_hz: 50 seed: 11 clock: REALTIME }\n"
      "camera_sim { motion { kind: \"throbbing\" snr_db: 20 } summary_path: \"s.json\" }\n"
      "feature_tracker { tracking { gate_px: 12 } }\n"
      "manifold_learner { pca { theta: 0.95 } }\n"
      "predictor { phase { window_frames: 20 } }\n"
      "servo_controller { control { gain: 3 } }\n",
      "c.pbtxt");
  ASSERT_TRUE(compose.ok()) << compose.status().message();

  auto text = ComponentConfigText(*compose, "camera-sim");
  ASSERT_TRUE(text.ok());
  CameraSimConfig sim;
  ASSERT_TRUE(ParseTextConfig(*text, "camera-sim", &sim).ok()) << *text;
  EXPECT_EQ(sim.run().rate_hz(), 50);
  EXPECT_EQ(sim.run().seed(), 11u);
  EXPECT_EQ(sim.run().clock(), REALTIME);
  EXPECT_EQ(sim.motion().kind(), "throbbing");
  EXPECT_EQ(sim.motion().snr_db(), 20);
  EXPECT_EQ(sim.summary_path(), "s.json");
  EXPECT_FALSE(sim.publish_oracle());  // predictive mode
  EXPECT_TRUE(ValidateCameraSim(sim, "camera-sim").ok());

  text = ComponentConfigText(*compose, "feature-tracker");
  ASSERT_TRUE(text.ok());
  FeatureTrackerConfig tracker;
  ASSERT_TRUE(ParseTextConfig(*text, "t", &tracker).ok()) << *text;
  EXPECT_EQ(tracker.run().rate_hz(), 50);
  EXPECT_EQ(tracker.tracking().gate_px(), 12);

  ManifoldLearnerConfig learner;
  ASSERT_TRUE(ParseTextConfig(*ComponentConfigText(*compose, "manifold-learner"), "l", &learner).ok());
  EXPECT_EQ(learner.run().seed(), 11u);
  EXPECT_EQ(learner.pca().theta(), 0.95);

  PredictorConfig predictor;
  ASSERT_TRUE(ParseTextConfig(*ComponentConfigText(*compose, "predictor"), "p", &predictor).ok());
  EXPECT_EQ(predictor.run().clock(), REALTIME);
  EXPECT_EQ(predictor.phase().window_frames(), 20);

  ServoControllerConfig servo;
  ASSERT_TRUE(ParseTextConfig(*ComponentConfigText(*compose, "servo-controller"), "s", &servo).ok());
  EXPECT_EQ(servo.run().rate_hz(), 50);
  EXPECT_EQ(servo.control().gain(), 3);
}

TEST(ComponentConfigTextTest, OracleModePublishesTheOracle) {
  auto compose = ParseCompose("servo_controller { control { mode: ORACLE } }", "c.pbtxt");
  ASSERT_TRUE(compose.ok()) << compose.status().message();
  CameraSimConfig sim;
  ASSERT_TRUE(ParseTextConfig(*ComponentConfigText(*compose, "camera-sim"), "s", &sim).ok());
  EXPECT_TRUE(sim.publish_oracle());
}

// camera-sim refuses twists faster than the servo's limits (docs/design.md, "Safety envelope").
TEST(ComponentConfigTextTest, CameraSimGetsTheServoLimitsAsItsEnvelope) {
  auto compose = ParseCompose("servo_controller { control { max_linear_mps: 0.5 max_angular_radps: 1.5 } }", "c.pbtxt");
  ASSERT_TRUE(compose.ok()) << compose.status().message();
  CameraSimConfig sim;
  ASSERT_TRUE(ParseTextConfig(*ComponentConfigText(*compose, "camera-sim"), "s", &sim).ok());
  EXPECT_EQ(sim.twist_limits().max_linear_mps(), 0.5);
  EXPECT_EQ(sim.twist_limits().max_angular_radps(), 1.5);
  Compose defaults;
  ASSERT_TRUE(ParseTextConfig(*ComponentConfigText(defaults, "camera-sim"), "s", &sim).ok());
  EXPECT_EQ(sim.twist_limits().max_linear_mps(), 2);
  EXPECT_EQ(sim.twist_limits().max_angular_radps(), 4);
}

TEST(ComponentConfigTextTest, RunIsSetEvenWhenTheComposeHasNone) {
  Compose compose;
  auto text = ComponentConfigText(compose, "predictor");
  ASSERT_TRUE(text.ok());
  PredictorConfig p;
  ASSERT_TRUE(ParseTextConfig(*text, "p", &p).ok());
  EXPECT_TRUE(p.has_run());
  EXPECT_EQ(p.run().rate_hz(), 100);
  EXPECT_EQ(p.run().clock(), LOCKSTEP);
}

TEST(ComponentConfigTextTest, UnknownComponent) {
  auto text = ComponentConfigText(Compose(), "camera_sim");
  ASSERT_FALSE(text.ok());
  EXPECT_EQ(text.status().code(), Code::kNotFound);
  EXPECT_TRUE(Contains(text.status().message(), "camera_sim"));
}

// ---------------------------------------------------------------- per-executable validation

TEST(ValidateTest, EachExecutablesRules) {
  EXPECT_TRUE(ValidateCameraSim(CameraSimConfig(), "s").ok());
  EXPECT_TRUE(ValidateFeatureTracker(FeatureTrackerConfig(), "s").ok());
  EXPECT_TRUE(ValidateManifoldLearner(ManifoldLearnerConfig(), "s").ok());
  EXPECT_TRUE(ValidatePredictor(PredictorConfig(), "s").ok());
  EXPECT_TRUE(ValidateServoController(ServoControllerConfig(), "s").ok());

  CameraSimConfig sim;
  sim.mutable_motion()->set_kind("wobble");
  EXPECT_EQ(ValidateCameraSim(sim, "sim.pbtxt").message(),
            "sim.pbtxt: field motion.kind: 'wobble' is not one of oscillatory|throbbing|cardiac|nonrigid");
  sim = CameraSimConfig();
  sim.mutable_reference_pose()->mutable_rotation_rad()->set_x(NAN);
  EXPECT_TRUE(Contains(ValidateCameraSim(sim, "sim.pbtxt").message(),
              "sim.pbtxt: field reference_pose.rotation_rad.x = nan is not finite"));

  ManifoldLearnerConfig learner;
  learner.mutable_manifold()->set_max_period_s(0.01);
  EXPECT_TRUE(Contains(ValidateManifoldLearner(learner, "l").message(), "l: field manifold.min_period_s:"));
  learner = ManifoldLearnerConfig();
  learner.mutable_run()->set_learn_seconds(0.5);
  EXPECT_TRUE(Contains(ValidateManifoldLearner(learner, "l").message(), "l: field run.learn_seconds:"));

  PredictorConfig predictor;
  predictor.mutable_run()->set_settle_seconds(30);
  EXPECT_TRUE(Contains(ValidatePredictor(predictor, "p").message(), "p: field run.settle_seconds:"));

  ServoControllerConfig servo;
  servo.mutable_control()->set_mode(MODE_UNSPECIFIED);
  EXPECT_TRUE(Contains(ValidateServoController(servo, "c").message(), "c: field control.mode = MODE_UNSPECIFIED"));

  FeatureTrackerConfig tracker;
  tracker.mutable_detect()->set_min_area_px(5000);
  EXPECT_TRUE(Contains(ValidateFeatureTracker(tracker, "t").message(), "t: field detect.max_area_px:"));
}

// The update trigger's, the model update's and the motion change's schema
// defaults are the core's.
TEST(ValidateTest, UpdateAndMotionChangeDefaultsAndRules) {
  const ::nrmc::UpdateTriggerOptions t = ToCore(UpdateTriggerConfig());
  const ::nrmc::UpdateTriggerOptions td;
  EXPECT_EQ(t.threshold_px, td.threshold_px);
  EXPECT_EQ(t.rearm_px, td.rearm_px);
  EXPECT_EQ(t.window_frames, 0);  // one model period, set by the predictor
  EXPECT_EQ(t.request_frames, td.request_frames);
  EXPECT_EQ(t.cooldown_s, td.cooldown_s);
  EXPECT_EQ(t.relative_threshold, td.relative_threshold);
  const ::nrmc::ModelUpdateOptions u = ToCore(ModelUpdateConfig(), PcaConfig(), ManifoldConfig());
  const ::nrmc::ModelUpdateOptions ud;
  EXPECT_EQ(u.pca.forgetting, ud.pca.forgetting);
  EXPECT_EQ(u.prior_weight, ud.prior_weight);
  EXPECT_EQ(u.min_periods, ud.min_periods);
  EXPECT_EQ(u.rank.theta, ud.rank.theta);
  EXPECT_EQ(u.rank.max_residual_rms, ud.rank.max_residual_rms);
  EXPECT_EQ(u.manifold.knots, ud.manifold.knots);
  MotionConfig m;
  m.mutable_change()->set_at_s(5);
  const ::nrmc::MotionChange c = ToCore(m).change;
  const ::nrmc::MotionChange cd;
  EXPECT_EQ(c.at_s, 5);
  EXPECT_EQ(c.transition_s, cd.transition_s);
  EXPECT_EQ(c.amplitude_scale, cd.amplitude_scale);
  EXPECT_EQ(c.frequency_scale, cd.frequency_scale);
  EXPECT_EQ(c.new_mode_amplitude, cd.new_mode_amplitude);

  PredictorConfig p;
  p.mutable_update()->set_rearm_px(3.5);
  EXPECT_TRUE(Contains(ValidatePredictor(p, "p").message(), "p: field update.rearm_px: rearm_px = 3.5 must be < threshold_px"));
  p = PredictorConfig();
  p.mutable_update()->set_window_frames(50);
  p.mutable_update()->set_request_frames(20);
  EXPECT_TRUE(Contains(ValidatePredictor(p, "p").message(), "p: field update.request_frames:"));
  ManifoldLearnerConfig l;
  l.mutable_update()->set_max_frames(20);
  EXPECT_TRUE(Contains(ValidateManifoldLearner(l, "l").message(), "l: field update.max_frames:"));
  CameraSimConfig sim;
  sim.mutable_motion()->mutable_change()->set_amplitude_scale(1.5);
  EXPECT_TRUE(Contains(ValidateCameraSim(sim, "s").message(), "s: field motion.change: at_s"));
  EXPECT_TRUE(Contains(ComposeError("camera_sim { motion { change { at_s: 5 amplitude_scale: -1 } } }"),
                       "amplitude_scale"));
}

// ---------------------------------------------------------------- conversions

TEST(ToCoreTest, PoseIsRotationVectorAndTranslation) {
  PoseConfig p;
  EXPECT_TRUE(ToCore(p).isApprox(Pose::Identity()));
  p.mutable_rotation_rad()->set_z(M_PI / 2);
  p.mutable_translation_m()->set_x(0.1);
  p.mutable_translation_m()->set_z(-0.2);
  const Pose T = ToCore(p);
  EXPECT_TRUE(T.linear().isApprox(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix()));
  EXPECT_TRUE(T.translation().isApprox(Eigen::Vector3d(0.1, 0, -0.2)));
  EXPECT_TRUE((T * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d(0.1, 1, -0.2)));
}

TEST(ToCoreTest, UnsetVectorsKeepTheCoreDefaultsSetOnesAreTaken) {
  MotionConfig m;
  EXPECT_EQ(ToCore(m).pivot_offset_m, Eigen::Vector3d(0, 0.5, 0));
  EXPECT_EQ(ToCore(m).axis_w, Eigen::Vector3d(0.25, 0, 1));
  m.mutable_axis_w()->set_y(1);  // x, z default to 0 inside a set Vec3
  EXPECT_EQ(ToCore(m).axis_w, Eigen::Vector3d(0, 1, 0));
  ObjectConfig o;
  EXPECT_EQ(ToCore(o).center_w, Eigen::Vector3d(0, 0, 1));
  o.mutable_center_w()->set_z(2);
  EXPECT_EQ(ToCore(o).center_w, Eigen::Vector3d(0, 0, 2));
}

TEST(ToCoreTest, EnumsMap) {
  EXPECT_EQ(ToCore(PASSIVE), ::nrmc::ControlMode::kPassive);
  EXPECT_EQ(ToCore(FEEDBACK), ::nrmc::ControlMode::kFeedback);
  EXPECT_EQ(ToCore(PREDICTIVE), ::nrmc::ControlMode::kPredictive);
  EXPECT_EQ(ToCore(ORACLE), ::nrmc::ControlMode::kOracle);
  DepthConfig d;
  EXPECT_EQ(ToCore(d).source, "model");
  d.set_source(DepthConfig::SENSOR);
  EXPECT_EQ(ToCore(d).source, "sensor");
}

TEST(ToSimulationConfigTest, EveryFieldIsCarried) {
  const std::string text = R"pb(
    run { rate_hz: 50 learn_seconds: 8 cancel_seconds: 12 settle_seconds: 3 seed: 5 horizon_s: 0.04
          intrinsics_error: 0.02 }
    camera_sim {
      object { num_points: 9 size_m: 0.3 center_w { x: 0.1 y: 0.2 z: 1.5 } }
      motion { kind: "nonrigid" seed: 4 frequency_hz: 0.7 amplitude_deg: 15 pivot_offset_m { y: 0.3 }
               axis_w { z: 1 } scale_amplitude: 0.2 snr_db: 30 noise_rate_hz: 50 heart_rate_hz: 1.5
               heart_rate_variability: 0.1 heart_scale_amplitude: 0.05 respiration_hz: 0.3
               respiration_amplitude_m: 0.01 wave_amplitude_m: 0.03 wave_length_m: 0.5 }
      camera { fx: 700 fy: 710 cx: 300 cy: 250 width: 600 height: 500 }
      reference_pose { translation_m { z: 0.1 } }
      working_pose { rotation_rad { y: 0.1 } }
      render { blob_radius_px: 4 background: 10 peak: 200 noise_sigma: 2 blur_sigma_px: 0.5 }
      depth { source: SENSOR relative_error: 0.1 seed: 8 }
    }
    feature_tracker {
      detect { background: 12 threshold: 35 min_area_px: 4 max_area_px: 1500 }
      tracking { gate_px: 15 init_gate_px: 80 gate_growth_px: 5 max_lost_frames: 7 coast_velocity_damping: 0.6
                 velocity_smoothing: 0.4 gate: FIXED gate_chi2: 20 accel_sigma_px: 0.8 min_noise_px: 0.2
                 noise_smoothing: 0.1 min_gate_px: 4 max_gate_px: 90 }
    }
    manifold_learner {
      pca { theta: 0.98 max_residual_rms: 1e-5 noise_floor_factor: 5 max_k: 6 }
      manifold { knots: 30 smoothing: 1e-3 min_period_s: 0.1 max_period_s: 10 refine_period: false }
    }
    predictor { phase { gate_cycles: 0.15 rate_noise: 0.03 phase_noise: 2e-3 min_measurement_sigma: 2e-5
                        sigma_smoothing: 0.1 reacquire_distance: 0.5 reacquire_frames: 6 window_frames: 12
                        rate_tolerance: 0.2 huber_delta: 2.5 }
                depth { method: PAPER bins: 16 prior_relative_sigma: 0.1 image_sigma: 2e-4 memory: 30 } }
    servo_controller { control { mode: FEEDBACK gain: 8 max_linear_mps: 1.5 max_angular_radps: 3 damping: 1e-5 } }
  )pb";
  auto compose = ParseCompose(text, "all.pbtxt");
  ASSERT_TRUE(compose.ok()) << compose.status().message();
  auto r = ToSimulationConfig(*compose);
  ASSERT_TRUE(r.ok()) << r.status().message();
  const SimulationConfig& s = *r;
  EXPECT_EQ(s.frame_rate_hz, 50);
  EXPECT_EQ(s.learn_seconds, 8);
  EXPECT_EQ(s.cancel_seconds, 12);
  EXPECT_EQ(s.settle_seconds, 3);
  EXPECT_EQ(s.seed, 5u);
  EXPECT_EQ(s.horizon_s, 0.04);
  EXPECT_EQ(s.intrinsics_error, 0.02);
  EXPECT_EQ(s.delay_frames, 0);
  EXPECT_EQ(s.object.num_points, 9);
  EXPECT_EQ(s.object.size_m, 0.3);
  EXPECT_EQ(s.object.center_w, Eigen::Vector3d(0.1, 0.2, 1.5));
  EXPECT_EQ(s.motion.kind, "nonrigid");
  EXPECT_EQ(s.motion.seed, 4u);
  EXPECT_EQ(s.motion.frequency_hz, 0.7);
  EXPECT_EQ(s.motion.amplitude_deg, 15);
  EXPECT_EQ(s.motion.pivot_offset_m, Eigen::Vector3d(0, 0.3, 0));
  EXPECT_EQ(s.motion.axis_w, Eigen::Vector3d(0, 0, 1));
  EXPECT_EQ(s.motion.scale_amplitude, 0.2);
  EXPECT_EQ(s.motion.snr_db, 30);
  EXPECT_EQ(s.motion.noise_rate_hz, 50);
  EXPECT_EQ(s.motion.heart_rate_hz, 1.5);
  EXPECT_EQ(s.motion.heart_rate_variability, 0.1);
  EXPECT_EQ(s.motion.heart_scale_amplitude, 0.05);
  EXPECT_EQ(s.motion.respiration_hz, 0.3);
  EXPECT_EQ(s.motion.respiration_amplitude_m, 0.01);
  EXPECT_EQ(s.motion.wave_amplitude_m, 0.03);
  EXPECT_EQ(s.motion.wave_length_m, 0.5);
  EXPECT_EQ(s.camera.fx, 700);
  EXPECT_EQ(s.camera.fy, 710);
  EXPECT_EQ(s.camera.cx, 300);
  EXPECT_EQ(s.camera.cy, 250);
  EXPECT_EQ(s.camera.width, 600);
  EXPECT_EQ(s.camera.height, 500);
  EXPECT_TRUE(s.reference_pose.translation().isApprox(Eigen::Vector3d(0, 0, 0.1)));
  EXPECT_TRUE(s.reference_pose.linear().isIdentity());
  EXPECT_TRUE(s.working_pose.translation().isZero());
  EXPECT_TRUE(s.working_pose.linear().isApprox(Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitY()).toRotationMatrix()));
  EXPECT_EQ(s.render.width, 600);
  EXPECT_EQ(s.render.height, 500);
  EXPECT_EQ(s.render.blob_radius_px, 4);
  EXPECT_EQ(s.render.background, 10);
  EXPECT_EQ(s.render.peak, 200);
  EXPECT_EQ(s.render.noise_sigma, 2);
  EXPECT_EQ(s.render.blur_sigma_px, 0.5);
  EXPECT_EQ(s.depth.source, "sensor");
  EXPECT_EQ(s.depth.relative_error, 0.1);
  EXPECT_EQ(s.depth.seed, 8u);
  EXPECT_EQ(s.detect.background, 12);
  EXPECT_EQ(s.detect.threshold, 35);
  EXPECT_EQ(s.detect.min_area_px, 4);
  EXPECT_EQ(s.detect.max_area_px, 1500);
  EXPECT_EQ(s.tracker.gate_px, 15);
  EXPECT_EQ(s.tracker.init_gate_px, 80);
  EXPECT_EQ(s.tracker.gate_growth_px, 5);
  EXPECT_EQ(s.tracker.max_lost_frames, 7);
  EXPECT_EQ(s.tracker.coast_velocity_damping, 0.6);
  EXPECT_EQ(s.tracker.velocity_smoothing, 0.4);
  EXPECT_FALSE(s.tracker.covariance_gate);
  EXPECT_EQ(s.tracker.gate_chi2, 20);
  EXPECT_EQ(s.tracker.accel_sigma_px, 0.8);
  EXPECT_EQ(s.tracker.min_noise_px, 0.2);
  EXPECT_EQ(s.tracker.noise_smoothing, 0.1);
  EXPECT_EQ(s.tracker.min_gate_px, 4);
  EXPECT_EQ(s.tracker.max_gate_px, 90);
  EXPECT_EQ(s.learn.pca.theta, 0.98);
  EXPECT_EQ(s.learn.pca.max_residual_rms, 1e-5);
  EXPECT_EQ(s.learn.pca.noise_floor_factor, 5);
  EXPECT_EQ(s.learn.pca.max_k, 6);
  EXPECT_EQ(s.learn.manifold.knots, 30);
  EXPECT_EQ(s.learn.manifold.smoothing, 1e-3);
  EXPECT_EQ(s.learn.manifold.min_period_s, 0.1);
  EXPECT_EQ(s.learn.manifold.max_period_s, 10);
  EXPECT_FALSE(s.learn.manifold.refine_period);
  EXPECT_EQ(s.phase.gate_cycles, 0.15);
  EXPECT_EQ(s.phase.rate_noise, 0.03);
  EXPECT_EQ(s.phase.phase_noise, 2e-3);
  EXPECT_EQ(s.phase.min_measurement_sigma, 2e-5);
  EXPECT_EQ(s.phase.sigma_smoothing, 0.1);
  EXPECT_EQ(s.phase.reacquire_distance, 0.5);
  EXPECT_EQ(s.phase.reacquire_frames, 6);
  EXPECT_EQ(s.phase.window_frames, 12);
  EXPECT_EQ(s.phase.rate_tolerance, 0.2);
  EXPECT_EQ(s.phase.huber_delta, 2.5);
  EXPECT_FALSE(s.manifold_depth.parallax);
  EXPECT_EQ(s.manifold_depth.bins, 16);
  EXPECT_EQ(s.manifold_depth.prior_relative_sigma, 0.1);
  EXPECT_EQ(s.manifold_depth.image_sigma, 2e-4);
  EXPECT_EQ(s.manifold_depth.memory, 30);
  EXPECT_EQ(s.control.mode, ::nrmc::ControlMode::kFeedback);
  EXPECT_EQ(s.control.gain, 8);
  EXPECT_EQ(s.control.max_linear_mps, 1.5);
  EXPECT_EQ(s.control.max_angular_radps, 3);
  EXPECT_EQ(s.control.damping, 1e-5);
  EXPECT_TRUE(ValidateSimulationConfig(s).ok());
}

// What only the graph had before the stages were shared: windowed detection
// and the model update (trigger and service) reach the in-process driver too.
TEST(ToSimulationConfigTest, WindowAndUpdateAreCarried) {
  const std::string text = R"pb(
    feature_tracker { detect { window_px: 24 } }
    predictor { update { threshold_px: 4 rearm_px: 2 window_frames: 30 request_frames: 300 cooldown_s: 3
                         relative_threshold: 2 } }
    manifold_learner { update { forgetting: 0.4 prior_weight: 0.01 min_periods: 3 min_frames: 60 max_frames: 900 }
                       pca { theta: 0.97 } manifold { knots: 30 } }
  )pb";
  auto compose = ParseCompose(text, "update.pbtxt");
  ASSERT_TRUE(compose.ok()) << compose.status().message();
  auto r = ToSimulationConfig(*compose);
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(r->detect_window_px, 24);
  EXPECT_TRUE(r->update_enabled);
  EXPECT_EQ(r->trigger.threshold_px, 4);
  EXPECT_EQ(r->trigger.rearm_px, 2);
  EXPECT_EQ(r->trigger.window_frames, 30);
  EXPECT_EQ(r->trigger.request_frames, 300);
  EXPECT_EQ(r->trigger.cooldown_s, 3);
  EXPECT_EQ(r->trigger.relative_threshold, 2);
  EXPECT_EQ(r->model_update.pca.forgetting, 0.4);
  EXPECT_EQ(r->model_update.prior_weight, 0.01);
  EXPECT_EQ(r->model_update.min_periods, 3);
  EXPECT_EQ(r->min_update_frames, 60);
  EXPECT_EQ(r->max_update_frames, 900);
  // The update cuts its subspace and fits its manifold with the learner's rules.
  const LearnerStageOptions learner = LearnerOptionsFor(*r);
  EXPECT_EQ(learner.update.rank.theta, 0.97);
  EXPECT_EQ(learner.update.manifold.knots, 30);
  // Either end off turns the update off.
  auto off = ParseCompose("predictor { update { enabled: false } }", "off.pbtxt");
  ASSERT_TRUE(off.ok());
  EXPECT_FALSE(ToSimulationConfig(*off)->update_enabled);
  off = ParseCompose("manifold_learner { update { enabled: false } }", "off.pbtxt");
  ASSERT_TRUE(off.ok());
  EXPECT_FALSE(ToSimulationConfig(*off)->update_enabled);
}

// A node's own configuration maps through the same function: its section
// and run, every other section at its defaults.
TEST(ToSimulationConfigTest, ANodesSectionMapsAsInTheCompose) {
  config::FeatureTrackerConfig tracker;
  tracker.mutable_run()->set_rate_hz(50);
  tracker.mutable_detect()->set_window_px(16);
  auto s = ToSimulationConfig(tracker);
  ASSERT_TRUE(s.ok()) << s.status().message();
  EXPECT_EQ(s->frame_rate_hz, 50);
  EXPECT_EQ(s->detect_window_px, 16);
  const TrackerStageOptions t = TrackerOptionsFor(*s);
  EXPECT_EQ(t.window_px, 16);
  EXPECT_EQ(t.rate_hz, 50);
}

TEST(ToSimulationConfigTest, WorkingPoseDefaultsToTheReferencePose) {
  Compose c;
  c.mutable_camera_sim()->mutable_reference_pose()->mutable_translation_m()->set_y(0.05);
  auto s = ToSimulationConfig(c);
  ASSERT_TRUE(s.ok());
  EXPECT_TRUE(s->working_pose.isApprox(s->reference_pose));
  EXPECT_DOUBLE_EQ(s->working_pose.translation().y(), 0.05);
}

// The schema's defaults are the in-process driver's: an empty compose file is
// the default SimulationConfig, field by field.
TEST(ToSimulationConfigTest, EmptyComposeIsTheCoreDefault) {
  auto r = ToSimulationConfig(Compose());
  ASSERT_TRUE(r.ok()) << r.status().message();
  const SimulationConfig& s = *r;
  const SimulationConfig d;
  EXPECT_EQ(s.frame_rate_hz, d.frame_rate_hz);
  EXPECT_EQ(s.learn_seconds, d.learn_seconds);
  EXPECT_EQ(s.cancel_seconds, d.cancel_seconds);
  EXPECT_EQ(s.settle_seconds, d.settle_seconds);
  EXPECT_EQ(s.seed, d.seed);
  EXPECT_EQ(s.intrinsics_error, d.intrinsics_error);
  EXPECT_EQ(s.horizon_s, d.horizon_s);
  EXPECT_EQ(s.delay_frames, d.delay_frames);
  EXPECT_EQ(s.record_trace, d.record_trace);
  EXPECT_EQ(s.late_window_s, d.late_window_s);
  EXPECT_LT(s.motion.change.at_s, 0);  // no change unless configured
  EXPECT_TRUE(s.reference_pose.isApprox(d.reference_pose));
  EXPECT_TRUE(s.working_pose.isApprox(d.working_pose));

  EXPECT_EQ(s.object.num_points, d.object.num_points);
  EXPECT_EQ(s.object.size_m, d.object.size_m);
  EXPECT_EQ(s.object.center_w, d.object.center_w);

  EXPECT_EQ(s.motion.kind, d.motion.kind);
  EXPECT_EQ(s.motion.seed, d.motion.seed);
  EXPECT_EQ(s.motion.frequency_hz, d.motion.frequency_hz);
  EXPECT_EQ(s.motion.amplitude_deg, d.motion.amplitude_deg);
  EXPECT_EQ(s.motion.pivot_offset_m, d.motion.pivot_offset_m);
  EXPECT_EQ(s.motion.axis_w, d.motion.axis_w);
  EXPECT_EQ(s.motion.scale_amplitude, d.motion.scale_amplitude);
  EXPECT_EQ(s.motion.snr_db, d.motion.snr_db);
  EXPECT_EQ(s.motion.noise_rate_hz, d.motion.noise_rate_hz);
  EXPECT_EQ(s.motion.heart_rate_hz, d.motion.heart_rate_hz);
  EXPECT_EQ(s.motion.heart_rate_variability, d.motion.heart_rate_variability);
  EXPECT_EQ(s.motion.heart_scale_amplitude, d.motion.heart_scale_amplitude);
  EXPECT_EQ(s.motion.respiration_hz, d.motion.respiration_hz);
  EXPECT_EQ(s.motion.respiration_amplitude_m, d.motion.respiration_amplitude_m);
  EXPECT_EQ(s.motion.wave_amplitude_m, d.motion.wave_amplitude_m);
  EXPECT_EQ(s.motion.wave_length_m, d.motion.wave_length_m);

  EXPECT_EQ(s.camera.fx, d.camera.fx);
  EXPECT_EQ(s.camera.fy, d.camera.fy);
  EXPECT_EQ(s.camera.cx, d.camera.cx);
  EXPECT_EQ(s.camera.cy, d.camera.cy);
  EXPECT_EQ(s.camera.width, d.camera.width);
  EXPECT_EQ(s.camera.height, d.camera.height);

  EXPECT_EQ(s.render.width, d.render.width);
  EXPECT_EQ(s.render.height, d.render.height);
  EXPECT_EQ(s.render.blob_radius_px, d.render.blob_radius_px);
  EXPECT_EQ(s.render.background, d.render.background);
  EXPECT_EQ(s.render.peak, d.render.peak);
  EXPECT_EQ(s.render.noise_sigma, d.render.noise_sigma);
  EXPECT_EQ(s.render.blur_sigma_px, d.render.blur_sigma_px);

  EXPECT_EQ(s.detect.background, d.detect.background);
  EXPECT_EQ(s.detect.threshold, d.detect.threshold);
  EXPECT_EQ(s.detect.min_area_px, d.detect.min_area_px);
  EXPECT_EQ(s.detect.max_area_px, d.detect.max_area_px);

  EXPECT_EQ(s.tracker.gate_px, d.tracker.gate_px);
  EXPECT_EQ(s.tracker.init_gate_px, d.tracker.init_gate_px);
  EXPECT_EQ(s.tracker.gate_growth_px, d.tracker.gate_growth_px);
  EXPECT_EQ(s.tracker.max_lost_frames, d.tracker.max_lost_frames);
  EXPECT_EQ(s.tracker.coast_velocity_damping, d.tracker.coast_velocity_damping);
  EXPECT_EQ(s.tracker.velocity_smoothing, d.tracker.velocity_smoothing);
  EXPECT_EQ(s.tracker.covariance_gate, d.tracker.covariance_gate);
  EXPECT_EQ(s.tracker.gate_chi2, d.tracker.gate_chi2);
  EXPECT_EQ(s.tracker.accel_sigma_px, d.tracker.accel_sigma_px);
  EXPECT_EQ(s.tracker.min_noise_px, d.tracker.min_noise_px);
  EXPECT_EQ(s.tracker.noise_smoothing, d.tracker.noise_smoothing);
  EXPECT_EQ(s.tracker.min_gate_px, d.tracker.min_gate_px);
  EXPECT_EQ(s.tracker.max_gate_px, d.tracker.max_gate_px);

  EXPECT_EQ(s.learn.pca.theta, d.learn.pca.theta);
  EXPECT_EQ(s.learn.pca.max_residual_rms, d.learn.pca.max_residual_rms);
  EXPECT_EQ(s.learn.pca.noise_floor_factor, d.learn.pca.noise_floor_factor);
  EXPECT_EQ(s.learn.pca.max_k, d.learn.pca.max_k);
  EXPECT_EQ(s.learn.manifold.knots, d.learn.manifold.knots);
  EXPECT_EQ(s.learn.manifold.smoothing, d.learn.manifold.smoothing);
  EXPECT_EQ(s.learn.manifold.min_period_s, d.learn.manifold.min_period_s);
  EXPECT_EQ(s.learn.manifold.max_period_s, d.learn.manifold.max_period_s);
  EXPECT_EQ(s.learn.manifold.refine_period, d.learn.manifold.refine_period);

  EXPECT_EQ(s.phase.gate_cycles, d.phase.gate_cycles);
  EXPECT_EQ(s.phase.rate_noise, d.phase.rate_noise);
  EXPECT_EQ(s.phase.phase_noise, d.phase.phase_noise);
  EXPECT_EQ(s.phase.min_measurement_sigma, d.phase.min_measurement_sigma);
  EXPECT_EQ(s.phase.sigma_smoothing, d.phase.sigma_smoothing);
  EXPECT_EQ(s.phase.reacquire_distance, d.phase.reacquire_distance);
  EXPECT_EQ(s.phase.reacquire_frames, d.phase.reacquire_frames);
  EXPECT_EQ(s.phase.window_frames, d.phase.window_frames);
  EXPECT_EQ(s.phase.rate_tolerance, d.phase.rate_tolerance);
  EXPECT_EQ(s.phase.huber_delta, d.phase.huber_delta);
  EXPECT_EQ(s.manifold_depth.parallax, d.manifold_depth.parallax);
  EXPECT_EQ(s.manifold_depth.bins, d.manifold_depth.bins);
  EXPECT_EQ(s.manifold_depth.prior_relative_sigma, d.manifold_depth.prior_relative_sigma);
  EXPECT_EQ(s.manifold_depth.image_sigma, d.manifold_depth.image_sigma);
  EXPECT_EQ(s.manifold_depth.memory, d.manifold_depth.memory);

  EXPECT_EQ(s.control.mode, d.control.mode);
  EXPECT_EQ(s.control.gain, d.control.gain);
  EXPECT_EQ(s.control.max_linear_mps, d.control.max_linear_mps);
  EXPECT_EQ(s.control.max_angular_radps, d.control.max_angular_radps);
  EXPECT_EQ(s.control.damping, d.control.damping);

  EXPECT_EQ(s.depth.source, d.depth.source);
  EXPECT_EQ(s.depth.relative_error, d.depth.relative_error);
  EXPECT_EQ(s.depth.seed, d.depth.seed);

  EXPECT_TRUE(ValidateSimulationConfig(s).ok());
}

TEST(ToSimulationConfigTest, UnspecifiedEnumsHaveNoCoreEquivalent) {
  Compose c;
  c.mutable_servo_controller()->mutable_control()->set_mode(MODE_UNSPECIFIED);
  auto r = ToSimulationConfig(c);
  ASSERT_FALSE(r.ok());
  EXPECT_TRUE(Contains(r.status().message(), "servo_controller.control.mode"));
}

// The textured surface and natural features (docs/design.md, "Textured
// surface", "Natural features"): every field carried; the two modes only together.
TEST(ToSimulationConfigTest, TexturedSurfaceAndNaturalFeaturesAreCarried) {
  const std::string text = R"pb(
    camera_sim { render { mode: TEXTURED surface { mesh_cells: 40 texture_px: 512 texture_seed: 3 ambient: 0.2
                                                   diffuse: 0.8 specular: 50 shininess: 12 light_circle_hz: 0.4
                                                   blur_samples: 3 exposure_s: 0.02 } } }
    feature_tracker { tracking { mode: LK max_lost_frames: 7
                                 lk { window_px: 15 pyramid_levels: 2 max_fb_error_px: 0.7
                                      max_flow_deviation_px: 3 neighbours: 5 reacquire_gate_px: 4 } } }
  )pb";
  auto compose = ParseCompose(text, "textured.pbtxt");
  ASSERT_TRUE(compose.ok()) << compose.status().message();
  auto r = ToSimulationConfig(*compose);
  ASSERT_TRUE(r.ok()) << r.status().message();
  const ::nrmc::SurfaceOptions& f = r->render.surface;
  EXPECT_EQ(r->render.mode, ::nrmc::RenderOptions::Mode::kTextured);
  EXPECT_EQ(f.mesh_cells, 40);
  EXPECT_EQ(f.texture_px, 512);
  EXPECT_EQ(f.texture_seed, 3u);
  EXPECT_EQ(f.ambient, 0.2);
  EXPECT_EQ(f.diffuse, 0.8);
  EXPECT_EQ(f.specular, 50);
  EXPECT_EQ(f.shininess, 12);
  EXPECT_EQ(f.light_circle_hz, 0.4);
  EXPECT_EQ(f.blur_samples, 3);
  EXPECT_EQ(f.exposure_s, 0.02);
  EXPECT_EQ(r->tracking_mode, ::nrmc::TrackingMode::kLk);
  EXPECT_EQ(r->lk.window_px, 15);
  EXPECT_EQ(r->lk.pyramid_levels, 2);
  EXPECT_EQ(r->lk.max_fb_error_px, 0.7);
  EXPECT_EQ(r->lk.max_flow_deviation_px, 3);
  EXPECT_EQ(r->lk.neighbours, 5);
  EXPECT_EQ(r->lk.reacquire_gate_px, 4);
  EXPECT_EQ(r->lk.max_lost_frames, 7);
  EXPECT_TRUE(::nrmc::ValidateSimulationConfig(*r).ok());
  // The defaults: blobs both ways.
  auto d = ToSimulationConfig(Compose());
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d->render.mode, ::nrmc::RenderOptions::Mode::kBlobs);
  EXPECT_EQ(d->tracking_mode, ::nrmc::TrackingMode::kBlobs);
}

TEST(ToSimulationConfigTest, TexturedSurfaceNeedsNaturalFeaturesAndAnOddWindow) {
  for (const char* text : {"camera_sim { render { mode: TEXTURED } }", "feature_tracker { tracking { mode: LK } }"})
    EXPECT_TRUE(Contains(ComposeError(text),
                         "camera_sim.render.mode TEXTURED goes with feature_tracker.tracking.mode LK"));
  EXPECT_TRUE(Contains(ComposeError("feature_tracker { tracking { lk { window_px: 20 } } }"),
                       "feature_tracker.tracking.lk.window_px: 20 must be odd"));
}

// ---------------------------------------------------------------- warnings

TEST(ComposeWarningsTest, TheShippedComposeFilesHaveNone) {
  for (const auto& entry : std::filesystem::directory_iterator(std::string(NRMC_SOURCE_DIR) + "/compose")) {
    if (entry.path().extension() != ".pbtxt") continue;
    auto compose = LoadCompose(entry.path().string());
    ASSERT_TRUE(compose.ok()) << compose.status().message();
    EXPECT_EQ(ComposeWarnings(*compose), std::vector<std::string>{}) << entry.path();
  }
}

TEST(ComposeWarningsTest, AMotionOutOfTheImageWarnsNamingThePointTimeAndPixel) {
  auto compose = ParseCompose("camera_sim { motion { kind: \"oscillatory\" amplitude_deg: 80 } }\n", "file.pbtxt");
  ASSERT_TRUE(compose.ok()) << compose.status().message();
  // Point 1 (the +x, -y corner) crosses the right edge first, 0.12 s into learning.
  EXPECT_EQ(ComposeWarnings(*compose),
            std::vector<std::string>{"camera_sim.motion: point 1 leaves the image at t = 0.12 s (u = 641.2 px, width "
                                     "640) seen from the reference pose; the tracker will lose it and the run fail"});
}

TEST(ComposeWarningsTest, TheOutOfViewTestRunWarns) {
  auto compose = LoadCompose(std::string(NRMC_SOURCE_DIR) + "/tests/integration/data/oscillatory-out-of-view.pbtxt");
  ASSERT_TRUE(compose.ok()) << compose.status().message();
  const std::vector<std::string> warnings = ComposeWarnings(*compose);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_TRUE(Contains(warnings[0], "camera_sim.motion: point 1 leaves the image at t = 0.37 s (u = 640.6 px"));
}

TEST(ComposeWarningsTest, OnlyTheLearningTimeAtTheReferencePoseCounts) {
  // 30 deg leaves the image at 0.44 s: not within 0.3 s of learning.
  auto compose = ParseCompose(
      "run { learn_seconds: 0.3 }\ncamera_sim { motion { kind: \"oscillatory\" amplitude_deg: 30 } }\n"
      "manifold_learner { manifold { knots: 8 } }\n",
      "file.pbtxt");
  ASSERT_TRUE(compose.ok()) << compose.status().message();
  EXPECT_EQ(ComposeWarnings(*compose), std::vector<std::string>{});
  compose->mutable_run()->set_learn_seconds(0.5);
  EXPECT_EQ(ComposeWarnings(*compose).size(), 1u);
}

TEST(ComposeWarningsTest, PointsBehindTheCameraAndBelowTheImage) {
  auto behind = ParseCompose("camera_sim { reference_pose { translation_m { z: -2 } } }\n", "file.pbtxt");
  ASSERT_TRUE(behind.ok()) << behind.status().message();
  EXPECT_EQ(ComposeWarnings(*behind),
            std::vector<std::string>{"camera_sim.motion: point 0 goes behind the camera at t = 0.00 s (depth -1.000 m) "
                                     "with 3 other points seen from the reference pose; the tracker will lose it and "
                                     "the run fail"});
  auto low = ParseCompose("camera_sim { reference_pose { translation_m { y: 0.25 } } }\n", "file.pbtxt");
  ASSERT_TRUE(low.ok()) << low.status().message();
  const std::vector<std::string> warnings = ComposeWarnings(*low);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_TRUE(Contains(warnings[0], "leaves the image at t = 0.00 s (v = "));
  EXPECT_TRUE(Contains(warnings[0], " px, height 480)"));
}

}  // namespace
}  // namespace nrmc::config
