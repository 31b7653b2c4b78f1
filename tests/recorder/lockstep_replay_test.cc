// The issue's acceptance test: a lockstep run of the whole graph recorded by
// nrmc-record, then replayed by nrmc-replay (lockstep: after each image, the
// answers the original run gave) into a fresh feature-tracker and predictor
// only: their features and predictions are bit-identical to the recorded
// ones, frame by frame. Then the same with the recording cut in the middle
// of a chunk: the replay stops at the last whole chunk with a warning
// naming the file and offset, and what came out until then is still
// identical.
//
// Bit-identical means: the serialized bytes are equal once the wall-clock
// stamps each node writes when it handles a frame are set to 0 on both sides
// -- Stamps.tracker_in_ns / tracker_out_ns (features and predictions) and
// Stamps.predictor_in_ns / predictor_out_ns (predictions). Everything else is
// compared byte for byte, capture_ns included (it comes with the replayed
// image). The test checks that those stamps really differ, and that
// re-encoding a recorded sample reproduces its bytes exactly (so the
// comparison is of the recorded bytes themselves).
//
// The scenario is compose/oscillatory.pbtxt shortened (4 s learning, 3 s
// cancelling, a 320x240 camera): 700 frames, 300 of them predicted.
//
// DDS domains: 190 the original run, 191 the replay, 192 the truncated replay;
// 20 RecorderMcapJudgeTest's run; 75 RecorderVideoTest's run.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "process_util.h"
#include "foxglove/views.h"
#include "recorder/recording.h"
#include "runtime/participant.h"
#include "runtime/raw_topic.h"
#include "runtime/types.h"

namespace nrmc::itest {
namespace {

constexpr unsigned kDomainGraph = 190;
constexpr unsigned kDomainReplay = 191;
constexpr unsigned kDomainTruncated = 192;
constexpr unsigned kDomainJudge = 20;
constexpr unsigned kDomainVideo = 75;

namespace topics = runtime::topics;

std::string RecordBinary() { return NRMC_RECORD_BINARY; }
std::string ReplayBinary() { return NRMC_REPLAY_BINARY; }

std::string Replace(std::string s, const std::string& from, const std::string& to) {
  const size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << "\"" << from << "\" not in the compose file";
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

// compose/oscillatory.pbtxt, shortened for the test.
std::string ShortCompose() {
  std::string c = ReadFile(ComposeFile("oscillatory.pbtxt"));
  c = Replace(c, "learn_seconds: 10", "learn_seconds: 4");
  c = Replace(c, "cancel_seconds: 20", "cancel_seconds: 3");
  c = Replace(c, "settle_seconds: 2", "settle_seconds: 1");
  c = Replace(c, "camera_sim {\n", "camera_sim {\n  camera { fx: 400 fy: 400 cx: 160 cy: 120 width: 320 height: 240 }\n");
  return c;
}

// The serialized samples of one topic, in order.
using Samples = std::vector<std::string>;

struct Recorded {
  Samples images, features, predictions;
  std::vector<uint64_t> offsets;       // of every sample's chunk
  std::vector<std::string> topic_of;   // topic of every sample
  uint64_t file_bytes = 0;
};

Recorded Load(const std::string& path) {
  Recorded r;
  auto reader = recorder::RecordingReader::Open(path);
  EXPECT_TRUE(reader.ok()) << reader.status().ToString();
  if (!reader.ok()) return r;
  recording::Sample s;
  uint64_t offset = 0;
  for (;;) {
    auto more = reader->Next(&s, &offset);
    EXPECT_TRUE(more.ok()) << more.status().ToString();
    if (!more.ok() || !*more) break;
    const std::string& topic = reader->header().topics(static_cast<int>(s.topic())).name();
    r.offsets.push_back(offset);
    r.topic_of.push_back(topic);
    if (topic == topics::kImage) r.images.push_back(s.cdr());
    if (topic == topics::kFeatures) r.features.push_back(s.cdr());
    if (topic == topics::kPrediction) r.predictions.push_back(s.cdr());
  }
  r.file_bytes = fs::file_size(path);
  return r;
}

const dds_topic_descriptor_t* Desc(const char* topic) { return runtime::FindTopic(topic)->descriptor; }

// The bytes with the per-node wall-clock stamps zeroed (see the file comment).
std::string Canonical(const char* topic, const std::string& cdr) {
  auto d = runtime::DecodeCdr(Desc(topic), cdr);
  EXPECT_TRUE(d.ok()) << d.status().ToString();
  if (!d.ok()) return "";
  EXPECT_EQ(runtime::EncodeCdr(Desc(topic), d->get()), cdr) << "re-encoding changed the bytes";
  nrmc_common_Stamps* stamps = std::string(topic) == topics::kFeatures
                                   ? &d->as<nrmc_vision_Features>()->stamps
                                   : &d->as<nrmc_control_Prediction>()->stamps;
  stamps->tracker_in_ns = stamps->tracker_out_ns = 0;
  if (std::string(topic) == topics::kPrediction) stamps->predictor_in_ns = stamps->predictor_out_ns = 0;
  return runtime::EncodeCdr(Desc(topic), d->get());
}

uint64_t FrameOf(const char* topic, const std::string& cdr) {
  auto d = runtime::DecodeCdr(Desc(topic), cdr);
  if (!d.ok()) return UINT64_MAX;
  if (std::string(topic) == topics::kImage) return d->as<nrmc_camera_Image>()->state.frame;
  if (std::string(topic) == topics::kFeatures) return d->as<nrmc_vision_Features>()->state.frame;
  return d->as<nrmc_control_Prediction>()->frame;
}

int64_t TrackerOut(const char* topic, const std::string& cdr) {
  auto d = runtime::DecodeCdr(Desc(topic), cdr);
  if (!d.ok()) return 0;
  return std::string(topic) == topics::kFeatures ? d->as<nrmc_vision_Features>()->stamps.tracker_out_ns
                                                 : d->as<nrmc_control_Prediction>()->stamps.tracker_out_ns;
}

// Compares replayed with recorded samples frame by frame; `prefix`: the
// replay may stop early (a truncated recording) -- then only its samples are
// compared with the recording's first ones. Returns the number compared.
size_t ExpectIdentical(const char* topic, const Samples& recorded, const Samples& replayed, bool prefix) {
  if (!prefix) {
    EXPECT_EQ(replayed.size(), recorded.size()) << topic;
  }
  EXPECT_LE(replayed.size(), recorded.size()) << topic;
  const size_t n = std::min(recorded.size(), replayed.size());
  size_t differ = 0, stamps_differ = 0;
  for (size_t i = 0; i < n; ++i) {
    if (Canonical(topic, recorded[i]) != Canonical(topic, replayed[i])) {
      if (++differ <= 5)
        ADD_FAILURE() << topic << " #" << i << ": recorded frame " << FrameOf(topic, recorded[i]) << " and replayed frame "
                      << FrameOf(topic, replayed[i]) << " differ beyond the wall-clock stamps";
    }
    stamps_differ += TrackerOut(topic, recorded[i]) != TrackerOut(topic, replayed[i]);
  }
  EXPECT_EQ(differ, 0u) << topic << ": " << differ << " of " << n << " samples differ";
  // The excluded stamps are real wall-clock times of two different runs.
  if (n > 0) {
    EXPECT_GT(stamps_differ, n / 2) << topic << ": the excluded stamps do not differ?";
  }
  std::printf("[recorder] %s: %zu of %zu replayed samples identical to the recording (%zu recorded)\n", topic,
              n - differ, replayed.size(), recorded.size());
  return n;
}

struct ReplayRun {
  RunResult replay;
  Samples features, predictions;
};

// A fresh feature-tracker and predictor on `domain` (configured as the
// launcher configured them), fed by nrmc-replay in lockstep; their outputs
// are collected by this process's readers (matched before the replay starts).
ReplayRun ReplayThrough(const std::string& recording, unsigned domain, const std::string& config_dir) {
  ReplayRun out;
  auto participant = runtime::Participant::Create(domain, "replay-test");
  EXPECT_TRUE(participant.ok()) << participant.status().ToString();
  if (!participant.ok()) return out;
  const runtime::TopicInfo* features = runtime::FindTopic(topics::kFeatures);
  const runtime::TopicInfo* prediction = runtime::FindTopic(topics::kPrediction);
  runtime::Qos fq = runtime::RecorderReaderQos(features->lockstep), pq = runtime::RecorderReaderQos(prediction->lockstep);
  auto fr = runtime::RawReader::Create(*participant, *features, fq.get());
  auto pr = runtime::RawReader::Create(*participant, *prediction, pq.get());
  EXPECT_TRUE(fr.ok() && pr.ok());
  if (!fr.ok() || !pr.ok()) return out;
  const std::string d = std::to_string(domain);
  std::unique_ptr<Process> tracker = Process::Start(
      {ComponentBinary("feature-tracker"), "--config", config_dir + "/feature-tracker.pbtxt", "--domain", d});
  std::unique_ptr<Process> predictor =
      Process::Start({ComponentBinary("predictor"), "--config", config_dir + "/predictor.pbtxt", "--domain", d});
  EXPECT_TRUE(tracker && predictor);
  if (!tracker || !predictor) return out;
  const auto start = Clock::now();
  while ((fr->Matched() == 0 || pr->Matched() == 0) && SecondsSince(start) < 20) {
    tracker->Pump(0.01);
    predictor->Pump(0.01);
  }
  EXPECT_GT(fr->Matched(), 0) << "the tracker's features writer did not match";
  EXPECT_GT(pr->Matched(), 0) << "the predictor's prediction writer did not match";
  out.replay = RunCommand({ReplayBinary(), recording, "--domain", d, "--topic", topics::kImage, "--topic",
                           topics::kObjectModel, "--topic", topics::kModel, "--rate", "max", "--step-after",
                           topics::kImage, "--wait-for", topics::kFeatures, "--wait-for", topics::kPrediction},
                          180);
  std::printf("[recorder] nrmc-replay (domain %u): exit %d after %.1f s\n%s", domain, out.replay.exit_code,
              out.replay.seconds, out.replay.output.c_str());
  tracker->ReadFor(0.3);  // answers to the last image still on their way
  std::vector<runtime::RawSample> got;
  EXPECT_TRUE(fr->Take(&got).ok());
  for (const auto& s : got)
    if (s.kind == runtime::SampleKind::kData) out.features.push_back(s.cdr);
  got.clear();
  EXPECT_TRUE(pr->Take(&got).ok());
  for (const auto& s : got)
    if (s.kind == runtime::SampleKind::kData) out.predictions.push_back(s.cdr);
  for (Process* p : {tracker.get(), predictor.get()}) {
    p->Signal(SIGINT);
    EXPECT_TRUE(p->Wait(20));
    EXPECT_EQ(p->exit_code(), 0) << p->output();
  }
  return out;
}

// The shortened run (ShortCompose) on `domain`, recorded from before its start to
// tmp/run.mcap by nrmc-record with `flags`, which closed it cleanly on SIGINT; its
// output in *recorder_output. Use under ASSERT_NO_FATAL_FAILURE.
void RecordShortRun(const TempDir& tmp, unsigned domain, const std::vector<std::string>& flags,
                    std::string* recorder_output) {
  WriteFile(tmp / "short.pbtxt", ShortCompose());
  std::vector<std::string> argv = {RecordBinary(), "--domain", std::to_string(domain), "--out", tmp / "run.mcap"};
  argv.insert(argv.end(), flags.begin(), flags.end());
  std::unique_ptr<Process> recorder = Process::Start(argv);
  ASSERT_TRUE(recorder);
  ASSERT_TRUE(recorder->WaitForLine("nrmc-record: recording 12 topics", 20)) << recorder->output();
  const LaunchResult run = Launch(tmp / "short.pbtxt", domain, tmp / "out", 120, {"--quiet"});
  ASSERT_EQ(run.run.exit_code, 0) << Tail(run.lines);
  ASSERT_EQ(recorder->Signal(SIGINT), 0);
  ASSERT_TRUE(recorder->Wait(30));
  *recorder_output = recorder->output();
  ASSERT_EQ(recorder->exit_code(), 0) << recorder->output();
  EXPECT_NE(recorder->output().find("stopped by SIGINT; closed cleanly"), std::string::npos) << recorder->output();
}

TEST(RecorderLockstepReplayTest, TrackerAndPredictorReproduceTheRunBitForBit) {
  TempDir tmp("nrmc-lockstep-replay");
  ASSERT_TRUE(tmp.ok());
  const auto t0 = Clock::now();

  // 1. The original run, recorded from before its start (the samples alone: this test is
  // about the replay; RecorderMcapJudgeTest records the views too).
  const std::string recording = tmp / "run.mcap";
  std::string recorded;
  ASSERT_NO_FATAL_FAILURE(RecordShortRun(tmp, kDomainGraph, {"--no-views"}, &recorded));
  std::printf("[recorder] original run recorded in %.1f s: %s", SecondsSince(t0), recorded.c_str());

  const Recorded original = Load(recording);
  // The recording is complete: every frame's image and features, a prediction per cancelling frame.
  ASSERT_EQ(original.images.size(), 700u) << "the recorder lost images";
  ASSERT_EQ(original.features.size(), 700u) << "the recorder lost features";
  ASSERT_EQ(original.predictions.size(), 300u) << "the recorder lost predictions";
  for (size_t k = 0; k < 700; ++k) {
    ASSERT_EQ(FrameOf(topics::kImage, original.images[k]), k);
    ASSERT_EQ(FrameOf(topics::kFeatures, original.features[k]), k);
  }
  for (size_t k = 0; k < 300; ++k) ASSERT_EQ(FrameOf(topics::kPrediction, original.predictions[k]), 400 + k);

  // 2. Replayed through a fresh tracker and predictor.
  const auto t1 = Clock::now();
  const ReplayRun replay = ReplayThrough(recording, kDomainReplay, tmp / "out");
  std::printf("[recorder] lockstep replay through feature-tracker + predictor: %.1f s\n", SecondsSince(t1));
  ASSERT_EQ(replay.replay.exit_code, 0) << replay.replay.output;
  EXPECT_NE(replay.replay.output.find("answers nrmc/vision/features 700/700 nrmc/control/prediction 300/300"),
            std::string::npos)
      << replay.replay.output;
  ExpectIdentical(topics::kFeatures, original.features, replay.features, false);
  ExpectIdentical(topics::kPrediction, original.predictions, replay.predictions, false);

  // 3. The recording cut in the middle of a chunk three quarters in (cancelling phase).
  std::vector<uint64_t> chunks = original.offsets;
  chunks.erase(std::unique(chunks.begin(), chunks.end()), chunks.end());
  const size_t victim = chunks.size() * 3 / 4;
  ASSERT_LT(victim + 1, chunks.size());
  const uint64_t at = chunks[victim];
  const uint64_t cut = at + (chunks[victim + 1] - at) / 2;
  const std::string truncated = tmp / "truncated.mcap";
  fs::copy_file(recording, truncated);
  fs::resize_file(truncated, cut);
  size_t features_before = 0, predictions_before = 0;
  for (size_t i = 0; i < original.offsets.size() && original.offsets[i] < at; ++i) {
    features_before += original.topic_of[i] == topics::kFeatures;
    predictions_before += original.topic_of[i] == topics::kPrediction;
  }
  ASSERT_GT(predictions_before, 0u) << "the cut is not in the cancelling phase";
  const auto t2 = Clock::now();
  const ReplayRun cut_replay = ReplayThrough(truncated, kDomainTruncated, tmp / "out");
  std::printf("[recorder] truncated replay (cut at byte %llu, in the chunk at offset %llu): %.1f s\n",
              static_cast<unsigned long long>(cut), static_cast<unsigned long long>(at), SecondsSince(t2));
  EXPECT_EQ(cut_replay.replay.exit_code, 0) << cut_replay.replay.output;
  EXPECT_NE(cut_replay.replay.output.find("warning: " + truncated + ": truncated record at offset " + std::to_string(at)),
            std::string::npos)
      << cut_replay.replay.output;
  // Up to the cut: what the recording holds before it, plus at most the
  // answers to the last image (whose recorded answers were cut off).
  EXPECT_GE(cut_replay.features.size(), features_before);
  EXPECT_LE(cut_replay.features.size(), features_before + 1);
  EXPECT_GE(cut_replay.predictions.size(), predictions_before);
  EXPECT_LE(cut_replay.predictions.size(), predictions_before + 1);
  ExpectIdentical(topics::kFeatures, original.features, cut_replay.features, true);
  ExpectIdentical(topics::kPrediction, original.predictions, cut_replay.predictions, true);
  std::printf("[recorder] whole test: %.1f s\n", SecondsSince(t0));
}

// Third-party code as the judge of the recordings (docs/design.md,
// "Recordings"): a recording of a whole lockstep run is read by the npm
// package @mcap/core with its indexed reader (summary, chunk indexes, chunk
// CRCs), every message of every channel is decoded by Foxglove's omgidl
// decoder (@foxglove/omgidl-serialization 1.0.3) from the schema the file
// carries, and each recorded sample equals, field by field, what
// `nrmc-record inspect --json` prints from Cyclone's own decoding; the
// Foxglove views match the samples they come from. A flipped byte in a chunk
// is reported, and a file cut in a chunk is refused by the indexed reader
// while the stream reader still yields its whole samples, the ones ours reads.
// deploy/npm-judge.sh installs the packages (pinned) under the build tree when missing.
TEST(RecorderMcapJudgeTest, ThirdPartyReaderDecodesEveryMessage) {
  const std::string npm_dir = std::string(NRMC_BUILD_DIR) + "/npm-judge";
  const RunResult npm = RunCommand({"/bin/bash", std::string(NRMC_SOURCE_DIR) + "/deploy/npm-judge.sh", npm_dir}, 600);
  std::printf("%s", npm.output.c_str());
  ASSERT_EQ(npm.exit_code, 0) << npm.output;
  const std::string judge = std::string(NRMC_SOURCE_DIR) + "/tests/recorder/mcap_judge.js";
  const auto node = [&](const std::vector<std::string>& args) {
    std::vector<std::string> argv = {"/usr/bin/env", "NODE_PATH=" + npm_dir + "/node_modules", "node", judge};
    argv.insert(argv.end(), args.begin(), args.end());
    RunResult r = RunCommand(argv, 600);
    std::printf("[recorder] node mcap_judge.js %s: exit %d after %.1f s\n%s", args[0].c_str(), r.exit_code, r.seconds,
                r.output.c_str());
    return r;
  };
  // `nrmc-record inspect --json FILE > OUT`.
  const auto expected = [&](const std::string& file, const std::string& out) {
    const RunResult r = RunCommand({"/bin/bash", "-c", "\"$0\" inspect --json \"$1\" > \"$2\"", RecordBinary(), file, out}, 300);
    EXPECT_EQ(r.exit_code, 0) << r.output;
  };

  TempDir tmp("nrmc-mcap-judge");
  ASSERT_TRUE(tmp.ok());
  const std::string recording = tmp / "run.mcap";
  std::string recorded;
  ASSERT_NO_FATAL_FAILURE(RecordShortRun(tmp, kDomainJudge, {}, &recorded));
  const Recorded original = Load(recording);
  ASSERT_EQ(original.images.size(), 700u);
  ASSERT_EQ(original.predictions.size(), 300u);

  // 1. The whole recording.
  expected(recording, tmp / "expected.jsonl");
  const RunResult whole = node({"full", recording, tmp / "expected.jsonl"});
  EXPECT_EQ(whole.exit_code, 0) << whole.output;
  EXPECT_NE(whole.output.find("recorded samples decoded with the omgidl decoder equal the C++ side's values"),
            std::string::npos)
      << whole.output;
  EXPECT_NE(whole.output.find("views: 700 images, 700 poses, 700 feature"), std::string::npos) << whole.output;

  // 2. A flipped byte inside a chunk's records (its CRC no longer matches): reported by both readers.
  std::vector<uint64_t> chunks = original.offsets;
  chunks.erase(std::unique(chunks.begin(), chunks.end()), chunks.end());
  ASSERT_GT(chunks.size(), 4u);
  const std::string flipped = tmp / "flipped.mcap";
  {
    std::string bytes = ReadFile(recording);
    bytes[chunks[chunks.size() / 2] + 9 + 40 + 1000] ^= 0x10;
    WriteFile(flipped, bytes);
  }
  const RunResult damaged = node({"damaged", flipped});
  EXPECT_EQ(damaged.exit_code, 0) << damaged.output;
  EXPECT_NE(damaged.output.find("judge: reported: Incorrect chunk CRC"), std::string::npos) << damaged.output;
  const RunResult ours = RunCommand({RecordBinary(), "inspect", flipped}, 60);
  EXPECT_EQ(ours.exit_code, 1) << ours.output;
  EXPECT_NE(ours.output.find("corrupt chunk: CRC mismatch at offset " + std::to_string(chunks[chunks.size() / 2])),
            std::string::npos)
      << ours.output;

  // 3. Cut in the middle of a chunk (a killed recorder): the whole samples before it.
  const size_t victim = chunks.size() * 3 / 4;
  const std::string cut = tmp / "cut.mcap";
  fs::copy_file(recording, cut);
  fs::resize_file(cut, chunks[victim] + (chunks[victim + 1] - chunks[victim]) / 2);
  expected(cut, tmp / "expected-cut.jsonl");
  size_t before = 0;
  for (uint64_t at : original.offsets) before += at < chunks[victim];
  const RunResult torn = node({"truncated", cut, tmp / "expected-cut.jsonl"});
  EXPECT_EQ(torn.exit_code, 0) << torn.output;
  EXPECT_NE(torn.output.find("judge: stream reader: " + std::to_string(before) + " whole samples before the cut"),
            std::string::npos)
      << torn.output;
}

// ffprobe's value of `key` in its JSON ("" when absent): `"key": "v"` or `"key": 12`.
std::string ProbeField(const std::string& json, const std::string& key) {
  const size_t at = json.find("\"" + key + "\": ");
  if (at == std::string::npos) return "";
  size_t b = at + key.size() + 4;
  const bool quoted = json[b] == '"';
  b += quoted;
  const size_t e = json.find_first_of(quoted ? "\"" : ",\n}", b);
  return json.substr(b, e - b);
}

// The feature's colour in the still: within `tolerance` of the drawn BGR colour.
bool Near(const cv::Vec3b& p, const cv::Vec3b& c, int tolerance) {
  return std::abs(p[0] - c[0]) <= tolerance && std::abs(p[1] - c[1]) <= tolerance && std::abs(p[2] - c[2]) <= tolerance;
}

// The video of a run (docs/design.md, "Recordings", Video of a run): a lockstep
// run recorded (the graph's topics alone, --no-views: the video decodes the
// samples, not the views) is turned into an MP4 by `nrmc-record video`, and
// ffprobe (Debian ffmpeg, deploy/install.sh) is the judge: the codec, as many
// frames as were rendered, the composed frame's size, the run's frame rate;
// --every 7 thins to 100 frames. A lossless still (PNG) of a cancelling frame
// shows the recorded features where the recording has them: green at the
// tracked features, red on the ring of the predicted ones, blue at the desired
// squares' corners, and the strip chart's two series. Then the failures: a
// missing, a damaged and an image-less recording, an output that cannot be
// written, a wrong extension (nothing left behind); a torn recording gives the
// video of its whole frames with the warning.
TEST(RecorderVideoTest, FfprobeReadsTheVideoOfALockstepRun) {
  TempDir tmp("nrmc-video");
  ASSERT_TRUE(tmp.ok());
  const std::string recording = tmp / "run.mcap";
  std::string recorded;
  ASSERT_NO_FATAL_FAILURE(RecordShortRun(tmp, kDomainVideo, {"--no-views"}, &recorded));
  const Recorded original = Load(recording);
  // A recorder descheduled under load loses images (docs/record-replay.md): the video has
  // every frame the recording holds, so the counts below are the recording's.
  std::set<uint64_t> image_frames;
  for (const std::string& cdr : original.images) image_frames.insert(FrameOf(topics::kImage, cdr));
  const size_t n = image_frames.size();
  ASSERT_GT(n, 450u) << "the recorder lost most images";
  if (n != 700) std::printf("[recorder] the recorder lost %zu of 700 images (load); the video has the %zu it holds\n", 700 - n, n);

  // What the recording says of each frame, through the views' geometry.
  foxglove::ViewConverter views;
  std::map<uint64_t, std::vector<foxglove::OverlayPoint>> tracked, predicted;
  std::vector<foxglove::OverlayPoint> desired;
  {
    auto reader = recorder::RecordingReader::Open(recording);
    ASSERT_TRUE(reader.ok());
    recording::Sample s;
    while (*reader->Next(&s)) {
      const std::string& topic = reader->header().topics(static_cast<int>(s.topic())).name();
      if (topic != topics::kFeatures && topic != topics::kPrediction && topic != topics::kDesiredFeatures) continue;
      auto d = runtime::DecodeCdr(Desc(topic.c_str()), s.cdr());
      ASSERT_TRUE(d.ok());
      if (topic == topics::kDesiredFeatures) {
        views.OnDesired(*d->as<nrmc_vision_Features>());
        desired = views.Desired();
      } else if (topic == topics::kFeatures) {
        const nrmc_vision_Features& f = *d->as<nrmc_vision_Features>();
        views.OnFeatures(f, nullptr);
        tracked[f.state.frame] = foxglove::ViewConverter::Tracked(f);
      } else if (auto p = views.Predicted(*d->as<nrmc_control_Prediction>())) {
        predicted[d->as<nrmc_control_Prediction>()->frame] = *p;
      }
    }
  }
  // The still: frame 600 (cancelling, after the 400 learning frames), or the nearest one recorded whole.
  int64_t still_frame = -1;
  for (int64_t f = 600, step = 1; f >= 450 && f < 700; f += (step % 2 ? step : -step), ++step)
    if (image_frames.count(f) && tracked.count(f) && predicted.count(f)) {
      still_frame = f;
      break;
    }
  ASSERT_GE(still_frame, 0) << "no cancelling frame recorded with its image, features and prediction";

  // 1. The video, and the still.
  const std::string video = tmp / "run.mp4", still = tmp / "still.png";
  const RunResult made = RunCommand(
      {RecordBinary(), "video", recording, video, "--still", still, "--still-frame", std::to_string(still_frame)}, 300);
  std::printf("[recorder] nrmc-record video: exit %d after %.1f s\n%s", made.exit_code, made.seconds, made.output.c_str());
  ASSERT_EQ(made.exit_code, 0) << made.output;
  // 320 x 240 images above a 200 px strip chart.
  EXPECT_NE(made.output.find(std::to_string(n) + " frames (of " + std::to_string(n) +
                             " recorded, every 1) 320x440 at 100 fps (run 100 Hz)"),
            std::string::npos)
      << made.output;
  const bool h264 = made.output.find("h264 (avc1)") != std::string::npos;
  EXPECT_TRUE(h264 || made.output.find("mpeg4 (mp4v)") != std::string::npos) << made.output;
  std::printf("[recorder] codec found: %s\n", h264 ? "H.264 (avc1)" : "MPEG-4 Part 2 (mp4v): no H.264 encoder");

  // 2. ffprobe judges.
  const RunResult which = RunCommand({"/bin/sh", "-c", "command -v ffprobe"}, 10);
  if (which.exit_code != 0) {
    if (std::getenv("CI") != nullptr) FAIL() << "ffprobe is missing in CI: deploy/install.sh installs it (Debian ffmpeg)";
    GTEST_SKIP() << "ffprobe is missing: `bash deploy/install.sh` installs it (Debian package ffmpeg)";
  }
  const std::string ffprobe = which.output.substr(0, which.output.find('\n'));
  const auto probe = [&](const std::string& file) {
    const RunResult r = RunCommand({ffprobe, "-v", "error", "-select_streams", "v:0", "-show_streams", "-count_frames",
                                    "-of", "json", file},
                                   120);
    EXPECT_EQ(r.exit_code, 0) << r.output;
    return r.output;
  };
  const std::string json = probe(video);
  std::printf("[recorder] ffprobe: codec_name %s, nb_read_frames %s, %sx%s, r_frame_rate %s, pix_fmt %s\n",
              ProbeField(json, "codec_name").c_str(), ProbeField(json, "nb_read_frames").c_str(),
              ProbeField(json, "width").c_str(), ProbeField(json, "height").c_str(),
              ProbeField(json, "r_frame_rate").c_str(), ProbeField(json, "pix_fmt").c_str());
  EXPECT_EQ(ProbeField(json, "codec_name"), h264 ? "h264" : "mpeg4") << json;
  EXPECT_EQ(ProbeField(json, "nb_read_frames"), std::to_string(n)) << json;
  EXPECT_EQ(ProbeField(json, "width"), "320") << json;
  EXPECT_EQ(ProbeField(json, "height"), "440") << json;
  EXPECT_EQ(ProbeField(json, "r_frame_rate"), "100/1") << json;
  const std::string thinned = tmp / "every7.mp4";
  const RunResult every = RunCommand({RecordBinary(), "video", "--every", "7", recording, thinned}, 300);
  ASSERT_EQ(every.exit_code, 0) << every.output;
  const std::string n7 = std::to_string((n + 6) / 7);
  EXPECT_NE(every.output.find(n7 + " frames (of " + std::to_string(n) + " recorded, every 7)"), std::string::npos)
      << every.output;
  EXPECT_EQ(ProbeField(probe(thinned), "nb_read_frames"), n7);

  // 3. The still shows the frame's recorded features (pixel centres at integers, the image at the top left).
  const cv::Mat img = cv::imread(still, cv::IMREAD_COLOR);
  ASSERT_EQ(img.cols, 320);
  ASSERT_EQ(img.rows, 440);
  ASSERT_EQ(tracked[still_frame].size(), 4u);
  ASSERT_EQ(predicted[still_frame].size(), 4u);
  ASSERT_EQ(desired.size(), 4u);
  const cv::Vec3b green(51, 230, 26), red(51, 51, 255), blue(255, 128, 51);
  const auto at = [&](double u, double v) { return img.at<cv::Vec3b>(static_cast<int>(std::lround(v)), static_cast<int>(std::lround(u))); };
  for (const auto& p : tracked[still_frame])
    EXPECT_TRUE(Near(at(p.u, p.v), green, 10)) << "tracked (" << p.u << ", " << p.v << "): " << at(p.u, p.v);
  for (const auto& p : predicted[still_frame]) {
    int on_ring = 0;  // the ring of radius 4 px (2 r at this size) around the predicted position
    for (int deg = 0; deg < 360; deg += 10)
      on_ring += Near(at(p.u + 4 * std::cos(deg * M_PI / 180), p.v + 4 * std::sin(deg * M_PI / 180)), red, 90);
    EXPECT_GE(on_ring, 6) << "predicted (" << p.u << ", " << p.v << ")";
  }
  for (const auto& p : desired) EXPECT_TRUE(Near(at(p.u - 6, p.v - 6), blue, 60)) << "desired (" << p.u << ", " << p.v << ")";
  int passive = 0, residual = 0;  // the chart's series (tab10 orange and blue, experiment/plot.h)
  for (int r = 240; r < img.rows; ++r)
    for (int c = 0; c < img.cols; ++c) {
      passive += Near(img.at<cv::Vec3b>(r, c), cv::Vec3b(14, 127, 255), 8);
      residual += Near(img.at<cv::Vec3b>(r, c), cv::Vec3b(180, 119, 31), 8);
    }
  EXPECT_GT(passive, 200);
  EXPECT_GT(residual, 200);

  // 4. Failures: a clear message, exit 1 (2 for usage), nothing left behind.
  const auto fails = [&](const std::vector<std::string>& args, int code, const std::string& says) {
    std::vector<std::string> argv = {RecordBinary(), "video"};
    argv.insert(argv.end(), args.begin(), args.end());
    const RunResult r = RunCommand(argv, 120);
    EXPECT_EQ(r.exit_code, code) << r.output;
    EXPECT_NE(r.output.find(says), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(tmp / "bad.mp4"));
  };
  fails({tmp / "missing.mcap", tmp / "bad.mp4"}, 1, tmp / "missing.mcap");
  std::vector<uint64_t> chunks = original.offsets;
  chunks.erase(std::unique(chunks.begin(), chunks.end()), chunks.end());
  ASSERT_GT(chunks.size(), 4u);
  {
    std::string bytes = ReadFile(recording);
    bytes[chunks[chunks.size() / 2] + 9 + 40 + 1000] ^= 0x10;
    WriteFile(tmp / "flipped.mcap", bytes);
  }
  fails({tmp / "flipped.mcap", tmp / "bad.mp4"}, 1, "corrupt chunk: CRC mismatch at offset " + std::to_string(chunks[chunks.size() / 2]));
  {
    recording::Header header;
    recording::Topic* t = header.add_topics();
    t->set_name(topics::kCameraState);
    t->set_type_name(runtime::FindTopic(topics::kCameraState)->descriptor->m_typename);
    auto w = recorder::RecordingWriter::Create(tmp / "no-image.mcap", header);
    ASSERT_TRUE(w.ok()) << w.status().ToString();
    ASSERT_TRUE(w->Close({}).ok());
  }
  fails({tmp / "no-image.mcap", tmp / "bad.mp4"}, 1, "no nrmc/camera/image channel");
  fails({recording, tmp / "no-such-dir/bad.mp4"}, 1, "directory " + std::string(tmp / "no-such-dir") + " does not exist");
  fails({recording, tmp / "bad.avi"}, 2, "must end in .mp4");
  fails({recording, recording + ".mp4", "--every", "0"}, 2, "--every 0");
  for (const auto& e : fs::directory_iterator(tmp.path())) EXPECT_EQ(e.path().string().find(".partial-"), std::string::npos) << e.path();

  // 5. A torn recording (a killed recorder): the video of its whole frames, with the warning.
  const size_t victim = chunks.size() * 3 / 4;
  const std::string cut = tmp / "cut.mcap";
  fs::copy_file(recording, cut);
  fs::resize_file(cut, chunks[victim] + (chunks[victim + 1] - chunks[victim]) / 2);
  std::set<uint64_t> frames_before;  // the frames whose image is whole before the cut
  for (size_t i = 0, image = 0; i < original.offsets.size(); ++i) {
    if (original.topic_of[i] != topics::kImage) continue;
    if (original.offsets[i] < chunks[victim]) frames_before.insert(FrameOf(topics::kImage, original.images[image]));
    ++image;
  }
  const size_t images_before = frames_before.size();
  const RunResult torn = RunCommand({RecordBinary(), "video", cut, tmp / "cut.mp4"}, 300);
  EXPECT_EQ(torn.exit_code, 0) << torn.output;
  EXPECT_NE(torn.output.find("warning: " + cut + ": truncated record at offset " + std::to_string(chunks[victim])),
            std::string::npos)
      << torn.output;
  EXPECT_NE(torn.output.find(std::to_string(images_before) + " frames (of " + std::to_string(images_before)), std::string::npos)
      << torn.output;
  EXPECT_EQ(ProbeField(probe(tmp / "cut.mp4"), "nb_read_frames"), std::to_string(images_before));
}

}  // namespace
}  // namespace nrmc::itest
