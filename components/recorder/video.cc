#include "recorder/video.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <map>
#include <optional>
#include <system_error>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "experiment/plot.h"
#include "foxglove/views.h"
#include "recorder/cli.h"
#include "recorder/recording.h"
#include "runtime/raw_topic.h"
#include "runtime/topic_table.h"

namespace nrmc::recorder {
namespace {

namespace fs = std::filesystem;
namespace topics = runtime::topics;
using foxglove::OverlayPoint;

constexpr char kUsage[] = R"(usage: nrmc-record video [--every K] [--fps F] [--window S] [--still PNG [--still-frame N]] RUN.mcap OUT.mp4

Turns a recording into an MP4 video: every recorded camera frame with the
tracked features (green; coasting: yellow), where the prediction puts them
when the twist has acted (red rings) and the desired features (blue squares),
above a strip chart of the residual against the passive residual (px) over
the last seconds. H.264 (avc1) through OpenCV's FFmpeg back-end, else MPEG-4
Part 2 (mp4v), said. The recording needs nrmc/camera/image; the overlays and
the chart come from nrmc/vision/features, nrmc/vision/desired_features,
nrmc/control/prediction and nrmc/camera/ground_truth where they were recorded.

  --every K        every K-th frame only (default 1)
  --fps F          the video's frame rate (default: the run's rate / K, real time)
  --window S       the strip chart's span in seconds (default 5)
  --still PNG      also write one composed frame as a PNG (lossless)
  --still-frame N  the frame number of the still (default: the last one drawn)

Exit codes: 0 done, 1 failed (the recording, the output), 2 usage error.
)";

// What the first pass collects per frame.
struct FrameInfo {
  double t = 0;
  bool have_image = false;
  std::vector<OverlayPoint> tracked;
  std::optional<std::vector<OverlayPoint>> predicted;
  bool have_truth = false, cancelling = false, charted = false;
  double residual_px = 0, passive_px = 0;
};

struct TruthPoint {
  double t, residual_px, passive_px;
  bool operator<(const TruthPoint& o) const { return t < o.t; }
};

struct Collected {
  std::map<uint64_t, FrameInfo> frames;                       // by frame number
  uint64_t image_frames = 0;                                  // frames with an image
  std::vector<TruthPoint> truth;                              // the cancelling frames', by time
  std::map<uint64_t, std::vector<OverlayPoint>> desired;      // by the frame it was latched at
  uint32_t width = 0, height = 0;
  double rate_hz = 0;
  bool have_truth = false;
  double max_px = 0;  // the chart's scale: the largest residual or passive residual
  std::string warning;
};

const dds_topic_descriptor_t* Descriptor(const char* topic) { return runtime::FindTopic(topic)->descriptor; }

// Pass 1. Errors name the file (and, for a sample, its topic and sequence).
Result<Collected> Collect(const std::string& path) {
  NRMC_ASSIGN_OR_RETURN(RecordingReader reader, RecordingReader::Open(path));
  std::vector<std::string> names;
  bool image_channel = false;
  for (const recording::Topic& t : reader.header().topics()) {
    names.push_back(t.name());
    image_channel = image_channel || t.name() == topics::kImage;
  }
  if (!image_channel)
    return Status::FailedPrecondition(path + ": no " + std::string(topics::kImage) +
                                      " channel (recorded with --topic lists that leave the image out?): nothing to draw");
  Collected c;
  foxglove::ViewConverter converter;
  recording::Sample s;
  std::vector<uint64_t> count(names.size(), 0);  // samples read per topic, for messages
  std::optional<std::pair<uint64_t, double>> first;  // the first image's (frame, t)
  for (;;) {
    NRMC_ASSIGN_OR_RETURN(const bool more, reader.Next(&s));
    if (!more) break;
    const std::string& topic = names[s.topic()];
    const uint64_t number = count[s.topic()]++;
    const bool image = topic == topics::kImage, features = topic == topics::kFeatures,
               desired = topic == topics::kDesiredFeatures, prediction = topic == topics::kPrediction,
               truth = topic == topics::kGroundTruth;
    if (!image && !features && !desired && !prediction && !truth) continue;
    auto d = runtime::DecodeCdr(Descriptor(topic.c_str()), s.cdr());
    if (!d.ok())
      return Status::InvalidArgument(path + ": " + topic + " sample #" + std::to_string(number) +
                                     " does not decode: " + d.status().message());
    if (image) {
      const nrmc_camera_Image& im = *d->as<nrmc_camera_Image>();
      const uint64_t pixels = uint64_t{im.width} * im.height;
      if (pixels == 0 || pixels > nrmc_camera_IMAGE_MAX_PIXELS)
        return Status::InvalidArgument(path + ": image of frame " + std::to_string(im.state.frame) + " is " +
                                       std::to_string(im.width) + " x " + std::to_string(im.height) +
                                       " (1 to " + std::to_string(nrmc_camera_IMAGE_MAX_PIXELS) + " pixels)");
      if (c.width == 0) {
        c.width = im.width;
        c.height = im.height;
      } else if (im.width != c.width || im.height != c.height) {
        return Status::InvalidArgument(path + ": image of frame " + std::to_string(im.state.frame) + " is " +
                                       std::to_string(im.width) + " x " + std::to_string(im.height) +
                                       ", the first was " + std::to_string(c.width) + " x " + std::to_string(c.height));
      }
      FrameInfo& info = c.frames[im.state.frame];
      c.image_frames += !info.have_image;
      info.have_image = true;
      info.t = im.state.t;
      if (!first) {
        first = {im.state.frame, im.state.t};
      } else if (c.rate_hz == 0 && im.state.frame != first->first && im.state.t != first->second) {
        c.rate_hz = (static_cast<double>(im.state.frame) - static_cast<double>(first->first)) / (im.state.t - first->second);
      }
    } else if (features) {
      const nrmc_vision_Features& f = *d->as<nrmc_vision_Features>();
      converter.OnFeatures(f, nullptr);
      c.frames[f.state.frame].tracked = foxglove::ViewConverter::Tracked(f);
    } else if (desired) {
      const nrmc_vision_Features& f = *d->as<nrmc_vision_Features>();
      converter.OnDesired(f);
      c.desired[f.state.frame] = converter.Desired();
    } else if (prediction) {
      const nrmc_control_Prediction& p = *d->as<nrmc_control_Prediction>();
      if (auto points = converter.Predicted(p)) c.frames[p.frame].predicted = std::move(points);
    } else {
      const nrmc_camera_GroundTruth& g = *d->as<nrmc_camera_GroundTruth>();
      FrameInfo& info = c.frames[g.frame];
      info.have_truth = true;
      info.cancelling = g.phase == nrmc_common_PHASE_CANCELLING;
      info.residual_px = g.residual_px;
      info.passive_px = g.passive_px;
      if (info.cancelling && std::isfinite(g.residual_px) && std::isfinite(g.passive_px) && !info.charted) {
        info.charted = true;  // once per frame, however often it was judged
        c.truth.push_back({g.t, g.residual_px, g.passive_px});
        c.have_truth = true;
        c.max_px = std::max({c.max_px, g.residual_px, g.passive_px});
      }
    }
  }
  c.warning = reader.warning();
  if (c.width == 0) return Status::FailedPrecondition(path + ": no image on " + std::string(topics::kImage) + ": nothing to draw");
  std::stable_sort(c.truth.begin(), c.truth.end());
  // 1e-6 Hz: 1 / 0.01 s is 100 Hz, not 99.99999999999999.
  c.rate_hz = std::round(c.rate_hz * 1e6) / 1e6;
  return c;
}

int Even(int v) { return v + (v & 1); }

// The composed frame's layout: the image (centred when narrower than the chart) above the chart.
struct Layout {
  int width, height, image_x, chart_h;
};
Layout LayoutFor(uint32_t w, uint32_t h) {
  Layout l;
  l.width = Even(std::max<int>(static_cast<int>(w), 320));
  l.chart_h = Even(std::max<int>(200, static_cast<int>(h) / 2));
  l.height = Even(static_cast<int>(h)) + l.chart_h;
  l.image_x = (l.width - static_cast<int>(w)) / 2;
  return l;
}

// BGR colours: the views' (foxglove/views.cc) as near as 8 bits go.
const cv::Scalar kGreen(51, 230, 26), kYellow(26, 217, 255), kBlue(255, 128, 51), kRed(51, 51, 255), kWhite(255, 255, 255);

class Composer {
 public:
  Composer(const Collected& c, double window_s) : c_(c), window_s_(window_s), layout_(LayoutFor(c.width, c.height)) {
    scale_ = std::max(1.0, c.width / 320.0);
  }
  const Layout& layout() const { return layout_; }

  // Frame `frame` of image `im` composed into *out (BGR, layout size).
  Status Compose(const nrmc_camera_Image& im, cv::Mat* out) const {
    out->create(layout_.height, layout_.width, CV_8UC3);
    out->setTo(cv::Scalar(0, 0, 0));
    const cv::Mat gray(static_cast<int>(im.height), static_cast<int>(im.width), CV_8UC1,
                       const_cast<uint8_t*>(im.pixels));
    cv::Mat view = (*out)(cv::Rect(layout_.image_x, 0, static_cast<int>(im.width), static_cast<int>(im.height)));
    cv::cvtColor(gray, view, cv::COLOR_GRAY2BGR);
    const uint64_t frame = im.state.frame;
    const auto it = c_.frames.find(frame);
    const FrameInfo* info = it == c_.frames.end() ? nullptr : &it->second;
    const int r = static_cast<int>(std::lround(2 * scale_));
    // Desired (as latched at or before this frame), then predicted, then tracked on top.
    if (auto d = c_.desired.upper_bound(frame); d != c_.desired.begin())
      for (const OverlayPoint& p : std::prev(d)->second)
        cv::rectangle(view, Px(p.u - 3 * r, p.v - 3 * r), Px(p.u + 3 * r, p.v + 3 * r), kBlue, 1, cv::LINE_AA);
    if (info != nullptr && info->predicted)
      for (const OverlayPoint& p : *info->predicted) cv::circle(view, Px(p.u, p.v), 2 * r, kRed, 1, cv::LINE_AA);
    if (info != nullptr)
      for (const OverlayPoint& p : info->tracked) cv::circle(view, Px(p.u, p.v), r, p.measured ? kGreen : kYellow, -1, cv::LINE_AA);
    Label(view, frame, im.state);
    if (layout_.chart_h > 0) {
      NRMC_ASSIGN_OR_RETURN(cv::Mat chart, Chart(im.state.t));
      chart.copyTo((*out)(cv::Rect(0, layout_.height - layout_.chart_h, layout_.width, layout_.chart_h)));
    }
    return Status::Ok();
  }

 private:
  // Our pixel centres are at integers (docs/design.md, Conventions): OpenCV's too.
  static cv::Point Px(double u, double v) { return cv::Point(static_cast<int>(std::lround(u)), static_cast<int>(std::lround(v))); }

  void Label(cv::Mat& view, uint64_t frame, const nrmc_camera_ImageState& st) const {
    const char* phase = st.phase == nrmc_common_PHASE_LEARNING     ? "learning"
                        : st.phase == nrmc_common_PHASE_WAITING    ? "waiting"
                        : st.phase == nrmc_common_PHASE_CANCELLING ? "cancelling"
                                                                   : "done";
    char text[128];
    std::snprintf(text, sizeof(text), "frame %llu  t %.2f s  %s", static_cast<unsigned long long>(frame), st.t, phase);
    const double fs = std::max(0.4, 0.3 * scale_);
    const int th = 1, pad = static_cast<int>(4 * scale_);
    int base = 0;
    const cv::Size sz = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, fs, th, &base);
    cv::rectangle(view, cv::Rect(0, 0, sz.width + 2 * pad, sz.height + base + 2 * pad), cv::Scalar(0, 0, 0), cv::FILLED);
    cv::putText(view, text, cv::Point(pad, pad + sz.height), cv::FONT_HERSHEY_SIMPLEX, fs, kWhite, th, cv::LINE_AA);
    // The legend of the markers, bottom left.
    struct Entry {
      const char* text;
      cv::Scalar colour;
      int shape;  // 0 dot, 1 ring, 2 square
    };
    const Entry entries[] = {{"tracked", kGreen, 0}, {"predicted", kRed, 1}, {"desired", kBlue, 2}};
    const int r = static_cast<int>(std::lround(2 * scale_)), row = sz.height + base + pad;
    int x = pad;
    const int y = view.rows - pad - row / 2;
    int width = pad;
    for (const Entry& e : entries)
      width += 6 * r + pad + cv::getTextSize(e.text, cv::FONT_HERSHEY_SIMPLEX, fs, th, &base).width + 2 * pad;
    cv::rectangle(view, cv::Rect(0, view.rows - row - 2 * pad, width, row + 2 * pad), cv::Scalar(0, 0, 0), cv::FILLED);
    for (const Entry& e : entries) {
      const cv::Point centre(x + 3 * r, y);
      if (e.shape == 0) cv::circle(view, centre, r, e.colour, -1, cv::LINE_AA);
      if (e.shape == 1) cv::circle(view, centre, 2 * r, e.colour, 1, cv::LINE_AA);
      if (e.shape == 2) cv::rectangle(view, centre - cv::Point(3 * r, 3 * r), centre + cv::Point(3 * r, 3 * r), e.colour, 1, cv::LINE_AA);
      x += 6 * r + pad;
      cv::putText(view, e.text, cv::Point(x, y + sz.height / 2), cv::FONT_HERSHEY_SIMPLEX, fs, kWhite, th, cv::LINE_AA);
      x += cv::getTextSize(e.text, cv::FONT_HERSHEY_SIMPLEX, fs, th, &base).width + 2 * pad;
    }
  }

  // The strip chart at time t: the cancelling frames' residuals in [t - window, t].
  Result<cv::Mat> Chart(double t) const {
    PlotOptions o;
    o.width = layout_.width;
    o.height = layout_.chart_h;
    o.x_label = "t (s)";
    o.y_label = "px";
    o.title = c_.have_truth ? "residual against passive residual (px)" : "no ground truth recorded";
    o.legend_best_corner = false;
    Series residual{"residual", {}, {}, {}, false, true, 0}, passive{"passive", {}, {}, {}, false, true, 1};
    for (auto it = std::lower_bound(c_.truth.begin(), c_.truth.end(), TruthPoint{t - window_s_ - 1e-9, 0, 0});
         it != c_.truth.end() && it->t <= t + 1e-9; ++it) {
      residual.x.push_back(it->t);
      residual.y.push_back(it->residual_px);
      passive.x.push_back(it->t);
      passive.y.push_back(it->passive_px);
    }
    Plot plot(o);
    plot.SetRanges({std::pair{t - window_s_, t}, std::pair{0.0, c_.max_px > 0 ? 1.6 * c_.max_px : 1.0}});
    // The window's ends, drawn as nothing: the figure has points before cancelling begins.
    NRMC_RETURN_IF_ERROR(plot.Add(Series{"", {t - window_s_, t}, {0, 0}, {}, false, false, 7}));
    NRMC_RETURN_IF_ERROR(plot.Add(std::move(passive)));
    NRMC_RETURN_IF_ERROR(plot.Add(std::move(residual)));
    return plot.Render();
  }

  const Collected& c_;
  double window_s_;
  Layout layout_;
  double scale_ = 1;
};

// The temporary file beside `out` (same directory, so the rename is atomic); .mp4 for FFmpeg's muxer.
std::string PartialPath(const std::string& out) {
  const fs::path p(out);
  return (p.parent_path() / ("." + p.filename().string() + ".partial-" + std::to_string(getpid()) + ".mp4")).string();
}

struct Codec {
  char fourcc[5];
  const char* name;
};
constexpr Codec kCodecs[] = {{"avc1", "h264"}, {"mp4v", "mpeg4"}};

Result<double> PositiveNumber(const std::string& flag, const std::string& v) { return cli::Seconds(flag, v); }

}  // namespace

const char* VideoUsage() { return kUsage; }

Result<VideoOptions> ParseVideoArgs(const std::vector<std::string>& args) {
  VideoOptions o;
  std::vector<std::string> files;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--help" || a == "-h") {
      o.help = true;
    } else if (a == "--every") {
      NRMC_ASSIGN_OR_RETURN(const std::string v, cli::Value(args, &i));
      char* end = nullptr;
      const long k = std::strtol(v.c_str(), &end, 10);
      if (v.empty() || *end != '\0' || k < 1 || k > 1000000)
        return Status::InvalidArgument("--every " + v + ": not an integer in [1, 1000000]");
      o.every = static_cast<uint32_t>(k);
    } else if (a == "--fps") {
      NRMC_ASSIGN_OR_RETURN(const std::string v, cli::Value(args, &i));
      auto f = PositiveNumber("--fps", v);
      if (!f.ok() || *f > 1000) return Status::InvalidArgument("--fps " + v + ": not a number in (0, 1000]");
      o.fps = *f;
    } else if (a == "--window") {
      NRMC_ASSIGN_OR_RETURN(const std::string v, cli::Value(args, &i));
      NRMC_ASSIGN_OR_RETURN(o.window_s, cli::Seconds("--window", v));
    } else if (a == "--still") {
      NRMC_ASSIGN_OR_RETURN(o.still, cli::Value(args, &i));
    } else if (a == "--still-frame") {
      NRMC_ASSIGN_OR_RETURN(const std::string v, cli::Value(args, &i));
      char* end = nullptr;
      const long long n = std::strtoll(v.c_str(), &end, 10);
      if (v.empty() || *end != '\0' || n < 0) return Status::InvalidArgument("--still-frame " + v + ": not a frame number >= 0");
      o.still_frame = n;
    } else if (!a.empty() && a[0] == '-') {
      return Status::InvalidArgument("unknown argument '" + a + "'");
    } else {
      files.push_back(a);
    }
  }
  if (o.help) return o;
  if (files.size() != 2) return Status::InvalidArgument("video takes RUN.mcap and OUT.mp4");
  o.recording = files[0];
  o.out = files[1];
  if (fs::path(o.out).extension() != ".mp4") return Status::InvalidArgument(o.out + ": the video must end in .mp4");
  if (!o.still.empty() && fs::path(o.still).extension() != ".png")
    return Status::InvalidArgument("--still " + o.still + ": must end in .png");
  if (o.still.empty() && o.still_frame >= 0) return Status::InvalidArgument("--still-frame needs --still PNG");
  return o;
}

Result<VideoReport> WriteVideo(const VideoOptions& o) {
  std::error_code ec;
  if (fs::equivalent(o.recording, o.out, ec)) return Status::InvalidArgument(o.out + " is the recording itself");
  // The output's directory first: a clear message before reading a large recording.
  for (const std::string& target : {o.out, o.still}) {
    if (target.empty()) continue;
    const fs::path dir = fs::path(target).parent_path().empty() ? fs::path(".") : fs::path(target).parent_path();
    if (!fs::is_directory(dir, ec)) return Status::Io("cannot write " + target + ": directory " + dir.string() + " does not exist");
    if (access(dir.c_str(), W_OK) != 0) return Status::Io("cannot write " + target + ": directory " + dir.string() + " is not writable");
  }
  NRMC_ASSIGN_OR_RETURN(const Collected c, Collect(o.recording));
  VideoReport report;
  report.recorded_frames = c.image_frames;
  report.warning = c.warning;
  report.rate_hz = c.rate_hz;
  if (c.rate_hz <= 0 && o.fps <= 0)
    return Status::FailedPrecondition(o.recording + ": cannot tell the run's frame rate (one image?): give --fps");
  report.fps = o.fps > 0 ? o.fps : c.rate_hz / o.every;
  const Composer composer(c, o.window_s);
  report.width = composer.layout().width;
  report.height = composer.layout().height;

  const std::string partial = PartialPath(o.out);
  cv::VideoWriter writer;
  for (const Codec& k : kCodecs) {
    try {
      writer.open(partial, cv::CAP_FFMPEG, cv::VideoWriter::fourcc(k.fourcc[0], k.fourcc[1], k.fourcc[2], k.fourcc[3]),
                  report.fps, cv::Size(report.width, report.height));
    } catch (const std::exception& e) {
      std::fprintf(stderr, "nrmc-record video: OpenCV: %s\n", e.what());
    }
    if (writer.isOpened()) {
      report.codec = std::string(k.name) + " (" + k.fourcc + ")";
      break;
    }
    if (&k == &kCodecs[0])
      std::fprintf(stderr, "nrmc-record video: no H.264 encoder (avc1) in OpenCV's FFmpeg back-end; trying MPEG-4 (mp4v)\n");
  }
  if (!writer.isOpened()) {
    fs::remove(partial, ec);
    return Status::Io("cannot write " + o.out + ": OpenCV's FFmpeg back-end opens neither avc1 nor mp4v for it");
  }
  const auto fail = [&](Status s) {
    writer.release();
    fs::remove(partial, ec);
    return s;
  };

  // Pass 2: the images, each frame once, every K-th.
  auto reader = RecordingReader::Open(o.recording);
  if (!reader.ok()) return fail(reader.status());
  int image_topic = -1;
  for (int i = 0; i < reader->header().topics_size(); ++i)
    if (reader->header().topics(i).name() == topics::kImage) image_topic = i;
  recording::Sample s;
  uint64_t ordinal = 0;
  std::optional<uint64_t> last_frame;
  cv::Mat composed, still;
  for (;;) {
    auto more = reader->Next(&s);
    if (!more.ok()) return fail(more.status());
    if (!*more) break;
    if (static_cast<int>(s.topic()) != image_topic) continue;
    auto d = runtime::DecodeCdr(Descriptor(topics::kImage), s.cdr());
    if (!d.ok()) return fail(d.status());
    const nrmc_camera_Image& im = *d->as<nrmc_camera_Image>();
    if (last_frame && im.state.frame <= *last_frame) continue;  // a lockstep resend (or an older frame)
    last_frame = im.state.frame;
    if (ordinal++ % o.every != 0) continue;
    try {
      if (Status st = composer.Compose(im, &composed); !st.ok()) return fail(st.WithContext("frame " + std::to_string(im.state.frame)));
      writer.write(composed);
    } catch (const std::exception& e) {
      return fail(Status::Internal("frame " + std::to_string(im.state.frame) + ": OpenCV: " + e.what()));
    }
    ++report.frames;
    if (!o.still.empty() && (o.still_frame < 0 || static_cast<int64_t>(im.state.frame) == o.still_frame)) {
      composed.copyTo(still);
      report.still_frame = static_cast<int64_t>(im.state.frame);
    }
  }
  writer.release();
  if (!o.still.empty()) {
    if (still.empty()) return fail(Status::InvalidArgument("--still-frame " + std::to_string(o.still_frame) + ": no such frame drawn"));
    bool ok = false;
    try {
      ok = cv::imwrite(o.still, still, {cv::IMWRITE_PNG_COMPRESSION, 9});
    } catch (const std::exception&) {
    }
    if (!ok) return fail(Status::Io("cannot write the still " + o.still));
  }
  fs::rename(partial, o.out, ec);
  if (ec) {
    fs::remove(partial, ec);
    return Status::Io("cannot rename the video to " + o.out + ": " + ec.message());
  }
  return report;
}

int VideoMain(const std::vector<std::string>& args) {
  auto options = ParseVideoArgs(args);
  if (!options.ok()) {
    std::fprintf(stderr, "nrmc-record video: %s\n%s", options.status().message().c_str(), kUsage);
    return 2;
  }
  if (options->help) {
    std::fputs(kUsage, stdout);
    return 0;
  }
  const auto t0 = std::chrono::steady_clock::now();
  auto report = WriteVideo(*options);
  if (!report.ok()) {
    std::fprintf(stderr, "nrmc-record video: %s\n", report.status().message().c_str());
    return 1;
  }
  if (!report->warning.empty()) std::fprintf(stderr, "nrmc-record video: warning: %s\n", report->warning.c_str());
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("nrmc-record video: %s: %llu frames (of %llu recorded, every %u) %dx%d at %g fps (run %g Hz), %s, in %.1f s\n",
              options->out.c_str(), static_cast<unsigned long long>(report->frames),
              static_cast<unsigned long long>(report->recorded_frames), options->every, report->width, report->height,
              report->fps, report->rate_hz, report->codec.c_str(), seconds);
  if (!options->still.empty())
    std::printf("nrmc-record video: still of frame %lld: %s\n", static_cast<long long>(report->still_frame), options->still.c_str());
  return 0;
}

}  // namespace nrmc::recorder
