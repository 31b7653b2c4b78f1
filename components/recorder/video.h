// `nrmc-record video RUN.mcap OUT.mp4`: a recording turned into a video
// (docs/design.md, "Recordings", Video of a run). Each recorded camera frame
// (nrmc/camera/image, once per frame however often lockstep resent it) with
// the tracked features (green dots; coasting: yellow), where the prediction
// puts them when the twist has acted (red rings) and the desired features
// s_d (blue squares), the geometry of foxglove/views.h's annotations; under
// it a strip chart of the judge's residual against the passive residual
// (px, nrmc/camera/ground_truth) over a moving window of the last
// `window_s`, axes labelled, with a legend (experiment/plot.h).
//
// The samples are the graph's own topics, decoded once (runtime::DecodeCdr),
// so a recording made with --no-views draws the same. Two passes over the
// file: the first collects the overlays, the residuals and the frame rate
// (from the images' frame numbers and times), the second draws the images.
//
// H.264 through OpenCV's FFmpeg back-end (fourcc avc1); where that encoder is
// missing, MPEG-4 Part 2 (mp4v), said on stderr and in the report. The video
// is written to a temporary file beside OUT and renamed over it when whole.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/status.h"

namespace nrmc::recorder {

struct VideoOptions {
  std::string recording, out;
  uint32_t every = 1;     // --every K: every K-th recorded frame
  double fps = 0;         // --fps: 0 = the run's frame rate / every (real time)
  double window_s = 5;    // --window: the strip chart's span, s
  std::string still;      // --still PNG: one composed frame as a PNG (lossless)
  int64_t still_frame = -1;  // --still-frame N: which frame (-1: the last one drawn)
  bool help = false;
};

struct VideoReport {
  uint64_t frames = 0;           // frames written (= ffprobe's nb_read_frames)
  uint64_t recorded_frames = 0;  // distinct frames recorded
  int width = 0, height = 0;     // the composed frame
  double rate_hz = 0;            // the run's frame rate (from the recording)
  double fps = 0;                // the video's
  std::string codec;             // "h264 (avc1)" or "mpeg4 (mp4v)"
  std::string warning;           // a killed recorder's torn tail ("" if none)
  int64_t still_frame = -1;      // the frame written as --still
};

const char* VideoUsage();
// The arguments after "video". Errors are usage errors (exit 2).
Result<VideoOptions> ParseVideoArgs(const std::vector<std::string>& args);
// Writes the video. Errors naming the file: unreadable or damaged recording,
// no image channel or no image in it, images of changing size or over the
// image type's maximum, no frame rate (one image and no --fps), an output
// that cannot be written (its directory, the encoder).
Result<VideoReport> WriteVideo(const VideoOptions& options);
// `nrmc-record video ...`: 0 done, 1 failed, 2 usage error.
int VideoMain(const std::vector<std::string>& args);

}  // namespace nrmc::recorder
