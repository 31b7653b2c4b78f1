#include "foxglove/views.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace nrmc::foxglove {
namespace {

// ---------------------------------------------------------------- schemas
// Foxglove's OMG IDL definitions (github.com/foxglove/schemas,
// schemas/omgidl/foxglove/*.idl: field names, types and order), each
// schema made self-contained: the definitions it uses first, in one module.
constexpr char kTime[] = R"(struct Time {
  uint32 sec;
  uint32 nsec;
};
)";
constexpr char kPoint2[] = R"(struct Point2 {
  double x;
  double y;
};
)";
constexpr char kColor[] = R"(struct Color {
  double r;
  double g;
  double b;
  double a;
};
)";
constexpr char kVector3[] = R"(struct Vector3 {
  double x;
  double y;
  double z;
};
)";
constexpr char kQuaternion[] = R"(struct Quaternion {
  double x;
  double y;
  double z;
  @default(1.0)
  double w;
};
)";
constexpr char kRawImage[] = R"(// A raw image
struct RawImage {
  Time timestamp;
  string frame_id;
  uint32 width;
  uint32 height;
  string encoding;
  uint32 step;
  sequence<uint8> data;
};
)";
constexpr char kFrameTransform[] = R"(// A transform between two reference frames in 3D space
struct FrameTransform {
  Time timestamp;
  string parent_frame_id;
  string child_frame_id;
  Vector3 translation;
  Quaternion rotation;
};
)";
constexpr char kAnnotations[] = R"(enum PointsAnnotationType {
  UNKNOWN,
  POINTS,
  LINE_LOOP,
  LINE_STRIP,
  LINE_LIST
};
struct CircleAnnotation {
  Time timestamp;
  Point2 position;
  double diameter;
  double thickness;
  Color fill_color;
  Color outline_color;
};
struct PointsAnnotation {
  Time timestamp;
  PointsAnnotationType type;
  sequence<Point2> points;
  Color outline_color;
  sequence<Color> outline_colors;
  Color fill_color;
  double thickness;
};
struct TextAnnotation {
  Time timestamp;
  Point2 position;
  string text;
  @default(12.0)
  double font_size;
  Color text_color;
  Color background_color;
};
// Array of annotations for a 2D image
struct ImageAnnotations {
  sequence<CircleAnnotation> circles;
  sequence<PointsAnnotation> points;
  sequence<TextAnnotation> texts;
};
)";
constexpr char kResidual[] = R"(// nrmc's plot-friendly residual of one frame (docs/design.md, "Metric"):
// camera-sim's judge, in pixels; both are 0 outside cancelling.
module nrmc {
module foxglove {
struct Residual {
  uint64 frame;
  double t;            // simulation time, s
  boolean cancelling;
  double residual_px;  // RMS |s_true - s_d|
  double passive_px;   // the same with the camera left where cancelling began
};
};
};
)";

std::string FoxgloveModule(std::initializer_list<const char*> parts) {
  std::string s = "// Foxglove's schema (github.com/foxglove/schemas, omgidl), self-contained.\nmodule foxglove {\n\n";
  for (const char* p : parts) s += std::string(p) + "\n";
  return s + "};\n";
}

// ---------------------------------------------------------------- XCDR1 little-endian
class Cdr {
 public:
  Cdr() : b_("\x00\x01\x00\x00", 4) {}  // CDR_LE: XCDR1, little-endian, no options
  void U8(uint8_t v) { b_.push_back(static_cast<char>(v)); }
  void Bool(bool v) { U8(v ? 1 : 0); }
  void U32(uint32_t v) { Raw(&v, 4); }
  void U64(uint64_t v) { Raw(&v, 8); }
  void F64(double v) { Raw(&v, 8); }
  void String(const std::string& s) {
    U32(static_cast<uint32_t>(s.size() + 1));
    b_.append(s);
    b_.push_back('\0');
  }
  void Octets(const uint8_t* p, size_t n) {
    U32(static_cast<uint32_t>(n));
    b_.append(reinterpret_cast<const char*>(p), n);
  }
  void Time(int64_t ns) {
    const int64_t s = ns / 1000000000, r = ns % 1000000000;
    U32(static_cast<uint32_t>(ns >= 0 ? s : 0));
    U32(static_cast<uint32_t>(ns >= 0 ? r : 0));
  }
  std::string Take() { return std::move(b_); }

 private:
  // Little-endian host (x86-64, as the project's CMake assumes for the wire too): values copy as they are.
  void Raw(const void* v, size_t n) {
    while ((b_.size() - 4) % n != 0) b_.push_back('\0');  // aligned from the payload's start
    b_.append(static_cast<const char*>(v), n);
  }
  std::string b_;
};

struct Rgba {
  double r, g, b, a;
};
void ColorOut(Cdr* c, const Rgba& k) {
  c->F64(k.r);
  c->F64(k.g);
  c->F64(k.b);
  c->F64(k.a);
}

struct PointSet {
  std::vector<std::pair<double, double>> points;  // pixels, Foxglove's origin
  std::vector<Rgba> colors;                       // per point (or empty)
  Rgba color;
};

// ImageAnnotations with one POINTS annotation per set (no circles, no texts).
std::string Annotations(int64_t stamp, const std::vector<PointSet>& sets) {
  Cdr c;
  c.U32(0);  // circles
  c.U32(static_cast<uint32_t>(sets.size()));
  for (const PointSet& s : sets) {
    c.Time(stamp);
    c.U32(1);  // POINTS
    c.U32(static_cast<uint32_t>(s.points.size()));
    for (const auto& [x, y] : s.points) {
      c.F64(x);
      c.F64(y);
    }
    ColorOut(&c, s.color);
    c.U32(static_cast<uint32_t>(s.colors.size()));
    for (const Rgba& k : s.colors) ColorOut(&c, k);
    ColorOut(&c, s.color);
    c.F64(4.0);  // thickness: the point size, px
  }
  c.U32(0);  // texts
  return c.Take();
}

constexpr Rgba kMeasured{0.1, 0.9, 0.2, 1.0}, kCoasting{1.0, 0.85, 0.1, 1.0}, kDesired{0.2, 0.5, 1.0, 1.0},
    kPredicted{1.0, 0.2, 0.2, 1.0};
constexpr double kPixelOrigin = 0.5;  // our pixel centres are at integers; Foxglove's origin is the pixel's corner

}  // namespace

const std::vector<ViewInfo>& Views() {
  static const std::string image = FoxgloveModule({kTime, kRawImage});
  static const std::string pose = FoxgloveModule({kTime, kVector3, kQuaternion, kFrameTransform});
  static const std::string annotations = FoxgloveModule({kTime, kPoint2, kColor, kAnnotations});
  static const std::vector<ViewInfo> views = {
      {ViewId::kImage, "foxglove/camera/image", "foxglove::RawImage", image.c_str()},
      {ViewId::kPose, "foxglove/camera/pose", "foxglove::FrameTransform", pose.c_str()},
      {ViewId::kFeatures, "foxglove/features", "foxglove::ImageAnnotations", annotations.c_str()},
      {ViewId::kPrediction, "foxglove/prediction", "foxglove::ImageAnnotations", annotations.c_str()},
      {ViewId::kResidual, "foxglove/residual", "nrmc::foxglove::Residual", kResidual},
  };
  return views;
}

// The graph's topic names (runtime/topic_table.h, runtime::topics; this
// library has no DDS; tests/bridge/channels_test.cc checks they are the table's).
constexpr char kImageTopic[] = "nrmc/camera/image", kFeaturesTopic[] = "nrmc/vision/features",
               kDesiredTopic[] = "nrmc/vision/desired_features", kPredictionTopic[] = "nrmc/control/prediction",
               kTruthTopic[] = "nrmc/camera/ground_truth";

const std::vector<std::string>& ViewSources(ViewId id) {
  static const std::vector<std::vector<std::string>> sources = {
      {kImageTopic},                     // kImage
      {kImageTopic},                     // kPose: the image's camera state
      {kFeaturesTopic, kDesiredTopic},   // kFeatures
      {kPredictionTopic, kFeaturesTopic},  // kPrediction: on its frame's features
      {kTruthTopic},                     // kResidual
  };
  return sources[static_cast<size_t>(id)];
}

bool FeedsViews(std::string_view topic) {
  return topic == kImageTopic || topic == kFeaturesTopic || topic == kDesiredTopic || topic == kPredictionTopic ||
         topic == kTruthTopic;
}

void ViewConverter::OnSample(std::string_view topic, const void* sample, std::vector<ViewMessage>* out) {
  if (topic == kImageTopic) OnImage(*static_cast<const nrmc_camera_Image*>(sample), out);
  if (topic == kFeaturesTopic) OnFeatures(*static_cast<const nrmc_vision_Features*>(sample), out);
  if (topic == kDesiredTopic) OnDesired(*static_cast<const nrmc_vision_Features*>(sample));
  if (topic == kPredictionTopic) OnPrediction(*static_cast<const nrmc_control_Prediction*>(sample), out);
  if (topic == kTruthTopic) OnGroundTruth(*static_cast<const nrmc_camera_GroundTruth*>(sample), out);
}

void ViewConverter::OnImage(const nrmc_camera_Image& image, std::vector<ViewMessage>* out) {
  const int64_t stamp = image.stamps.capture_ns;
  {
    Cdr c;
    c.Time(stamp);
    c.String("camera");
    const uint64_t pixels = std::min<uint64_t>(uint64_t{image.width} * image.height, nrmc_camera_IMAGE_MAX_PIXELS);
    c.U32(pixels == uint64_t{image.width} * image.height ? image.width : 0);
    c.U32(pixels == uint64_t{image.width} * image.height ? image.height : 0);
    c.String("mono8");
    c.U32(pixels == uint64_t{image.width} * image.height ? image.width : 0);
    c.Octets(image.pixels, pixels == uint64_t{image.width} * image.height ? pixels : 0);
    out->push_back({ViewId::kImage, stamp, c.Take()});
  }
  {
    // T_cw = [R | t] maps world to camera; the camera's pose in the world is T_wc = [R^T | -R^T t].
    const double* R = image.state.pose.rotation;
    const double* t = image.state.pose.translation;
    double Rwc[9];
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) Rwc[3 * i + j] = R[3 * j + i];
    double twc[3];
    for (int i = 0; i < 3; ++i) twc[i] = -(Rwc[3 * i] * t[0] + Rwc[3 * i + 1] * t[1] + Rwc[3 * i + 2] * t[2]);
    // Rotation matrix -> unit quaternion (Shepperd's method: the largest of w, x, y, z first).
    double q[4];  // x, y, z, w
    const double tr = Rwc[0] + Rwc[4] + Rwc[8];
    if (tr > 0) {
      const double s = 2 * std::sqrt(1 + tr);
      q[3] = s / 4;
      q[0] = (Rwc[7] - Rwc[5]) / s;
      q[1] = (Rwc[2] - Rwc[6]) / s;
      q[2] = (Rwc[3] - Rwc[1]) / s;
    } else if (Rwc[0] > Rwc[4] && Rwc[0] > Rwc[8]) {
      const double s = 2 * std::sqrt(1 + Rwc[0] - Rwc[4] - Rwc[8]);
      q[3] = (Rwc[7] - Rwc[5]) / s;
      q[0] = s / 4;
      q[1] = (Rwc[1] + Rwc[3]) / s;
      q[2] = (Rwc[2] + Rwc[6]) / s;
    } else if (Rwc[4] > Rwc[8]) {
      const double s = 2 * std::sqrt(1 + Rwc[4] - Rwc[0] - Rwc[8]);
      q[3] = (Rwc[2] - Rwc[6]) / s;
      q[0] = (Rwc[1] + Rwc[3]) / s;
      q[1] = s / 4;
      q[2] = (Rwc[5] + Rwc[7]) / s;
    } else {
      const double s = 2 * std::sqrt(1 + Rwc[8] - Rwc[0] - Rwc[4]);
      q[3] = (Rwc[3] - Rwc[1]) / s;
      q[0] = (Rwc[2] + Rwc[6]) / s;
      q[1] = (Rwc[5] + Rwc[7]) / s;
      q[2] = s / 4;
    }
    Cdr c;
    c.Time(stamp);
    c.String("world");
    c.String("camera");
    for (double v : twc) c.F64(v);
    for (double v : q) c.F64(v);
    out->push_back({ViewId::kPose, stamp, c.Take()});
  }
}

std::vector<OverlayPoint> ViewConverter::Tracked(const nrmc_vision_Features& f) {
  std::vector<OverlayPoint> points;
  for (uint32_t i = 0; i < f.points._length; ++i) {
    const nrmc_vision_Feature& p = f.points._buffer[i];
    if (p.valid) points.push_back({p.u, p.v, p.measured});
  }
  return points;
}

std::vector<OverlayPoint> ViewConverter::Desired() const {
  std::vector<OverlayPoint> points;
  for (const Point& p : desired_) points.push_back({p.u, p.v, p.measured});
  return points;
}

std::optional<std::vector<OverlayPoint>> ViewConverter::Predicted(const nrmc_control_Prediction& p) const {
  const auto it = frames_.find(p.frame);
  if (!p.usable || it == frames_.end()) return std::nullopt;  // nothing predicted, or the frame's features are unknown
  const Frame& f = it->second;
  const size_t n = f.points.size();
  if (p.feedforward._length != 2 * n || (p.object_lead._length != 0 && p.object_lead._length != 2 * n))
    return std::nullopt;
  std::vector<OverlayPoint> points;
  for (size_t i = 0; i < n; ++i) {
    if (!f.points[i].valid) continue;
    // Normalised displacement until the twist has acted: lead + s_obj' dt (docs/design.md, "Prediction").
    double dx = p.feedforward._buffer[2 * i] * f.dt, dy = p.feedforward._buffer[2 * i + 1] * f.dt;
    if (p.object_lead._length != 0) {
      dx += p.object_lead._buffer[2 * i];
      dy += p.object_lead._buffer[2 * i + 1];
    }
    points.push_back({f.points[i].u + f.fx * dx, f.points[i].v + f.fy * dy, true});
  }
  return points;
}

namespace {
PointSet Annotated(const std::vector<OverlayPoint>& points, const Rgba& color, bool coasting_colours) {
  PointSet set;
  set.color = color;
  for (const OverlayPoint& p : points) {
    set.points.emplace_back(p.u + kPixelOrigin, p.v + kPixelOrigin);
    if (coasting_colours) set.colors.push_back(p.measured ? kMeasured : kCoasting);
  }
  return set;
}
}  // namespace

void ViewConverter::OnFeatures(const nrmc_vision_Features& f, std::vector<ViewMessage>* out) {
  Frame frame;
  frame.fx = f.state.intrinsics.fx;
  frame.fy = f.state.intrinsics.fy;
  frame.dt = f.state.frame > 0 ? f.state.t / static_cast<double>(f.state.frame) : 0;
  for (uint32_t i = 0; i < f.points._length; ++i) {
    const nrmc_vision_Feature& p = f.points._buffer[i];
    frame.points.push_back({p.u, p.v, p.measured, p.valid});
  }
  frames_[f.state.frame] = std::move(frame);
  while (frames_.size() > kKeptFrames) frames_.erase(frames_.begin());
  if (out == nullptr) return;
  std::vector<PointSet> sets = {Annotated(Tracked(f), kMeasured, true)};
  if (!desired_.empty()) sets.push_back(Annotated(Desired(), kDesired, false));
  out->push_back({ViewId::kFeatures, f.stamps.capture_ns, Annotations(f.stamps.capture_ns, sets)});
}

void ViewConverter::OnDesired(const nrmc_vision_Features& d) {
  desired_.clear();
  for (uint32_t i = 0; i < d.points._length; ++i) {
    const nrmc_vision_Feature& p = d.points._buffer[i];
    desired_.push_back({p.u, p.v, p.measured, p.valid});
  }
}

void ViewConverter::OnPrediction(const nrmc_control_Prediction& p, std::vector<ViewMessage>* out) {
  const std::optional<std::vector<OverlayPoint>> predicted = Predicted(p);
  if (!predicted) return;
  out->push_back({ViewId::kPrediction, p.stamps.capture_ns,
                  Annotations(p.stamps.capture_ns, {Annotated(*predicted, kPredicted, false)})});
}

void ViewConverter::OnGroundTruth(const nrmc_camera_GroundTruth& g, std::vector<ViewMessage>* out) {
  Cdr c;
  c.U64(g.frame);
  c.F64(g.t);
  c.Bool(g.phase == nrmc_common_PHASE_CANCELLING);
  c.F64(g.residual_px);
  c.F64(g.passive_px);
  out->push_back({ViewId::kResidual, 0, c.Take()});
}

}  // namespace nrmc::foxglove
