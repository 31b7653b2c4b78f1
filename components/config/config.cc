// Loading and validating configuration files (see config.h).
//
// Three layers, each error naming file, line and field:
//  1. the protobuf text parser (syntax, unknown fields, types), its errors
//     collected with line and column;
//  2. a reflective walk over every set field: the [(range)] option of
//     options.proto, finite doubles, no *_UNSPECIFIED enum value; lines from
//     the parser's ParseInfoTree;
//  3. cross-field rules per executable and, for a compose file, the whole
//     graph (components, sections, the in-process equivalent). A Locator maps
//     a dotted field path back to its line (or the line of the nearest
//     enclosing section that appears in the file).
#include "config/config.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <utility>

#include <Eigen/Core>
#include <google/protobuf/descriptor.h>
#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>

#include "options.pb.h"

namespace nrmc::config {
namespace {

namespace pb = google::protobuf;
using ParseInfoTree = pb::TextFormat::ParseInfoTree;

// Text that reads back as the same double ("-5", "0.25", "2.5e-05", "1000000", "nan").
std::string Num(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[64];
  // Whole numbers in full ("100000", not "1e+05"); others in the shortest form.
  const bool whole = std::abs(v) < 1e15 && v == std::trunc(v);
  const auto r = whole ? std::to_chars(buf, buf + sizeof(buf), v, std::chars_format::fixed)
                       : std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, r.ptr);
}

// "source:line" for a 0-based parser line, "source" when the line is unknown.
std::string At(const std::string& source, int line0) {
  return line0 >= 0 ? source + ":" + std::to_string(line0 + 1) : source;
}

// Keeps the parser's first error as "source:line:col: message" (1-based).
class FirstErrorCollector : public pb::io::ErrorCollector {
 public:
  explicit FirstErrorCollector(std::string source) : source_(std::move(source)) {}
  void AddError(int line, pb::io::ColumnNumber column, const std::string& message) override {
    if (!error_.empty()) return;
    error_ = source_ + ":" + std::to_string(line + 1) + ":" + std::to_string(column + 1) + ": " + message;
  }
  const std::string& error() const { return error_; }

 private:
  std::string source_;
  std::string error_;
};

// "[0, 10000]", "(0, 1)", "[3, +inf)".
std::string RangeText(const Range& r) {
  std::string s = r.has_min() ? (r.min_exclusive() ? "(" : "[") + Num(r.min()) : "(-inf";
  s += ", ";
  s += r.has_max() ? Num(r.max()) + (r.max_exclusive() ? ")" : "]") : "+inf)";
  return s;
}

bool InRange(long double v, const Range& r) {
  if (r.has_min() && (r.min_exclusive() ? v <= r.min() : v < r.min())) return false;
  if (r.has_max() && (r.max_exclusive() ? v >= r.max() : v > r.max())) return false;
  return true;
}

// One scalar value (element `index` of a repeated field, -1 otherwise).
Status CheckScalar(const pb::Message& m, const pb::FieldDescriptor* f, int index, const std::string& path,
                   const std::string& where) {
  const pb::Reflection* r = m.GetReflection();
  const bool rep = index >= 0;
  long double value = 0;
  std::string text;
  switch (f->cpp_type()) {
    case pb::FieldDescriptor::CPPTYPE_DOUBLE:
    case pb::FieldDescriptor::CPPTYPE_FLOAT: {
      const double v = f->cpp_type() == pb::FieldDescriptor::CPPTYPE_DOUBLE
                           ? (rep ? r->GetRepeatedDouble(m, f, index) : r->GetDouble(m, f))
                           : (rep ? r->GetRepeatedFloat(m, f, index) : r->GetFloat(m, f));
      if (!std::isfinite(v)) return Status::InvalidArgument(where + ": field " + path + " = " + Num(v) + " is not finite");
      value = v;
      text = Num(v);
      break;
    }
    case pb::FieldDescriptor::CPPTYPE_INT32:
      value = rep ? r->GetRepeatedInt32(m, f, index) : r->GetInt32(m, f);
      text = std::to_string(static_cast<int32_t>(value));
      break;
    case pb::FieldDescriptor::CPPTYPE_INT64: {
      const int64_t v = rep ? r->GetRepeatedInt64(m, f, index) : r->GetInt64(m, f);
      value = v;
      text = std::to_string(v);
      break;
    }
    case pb::FieldDescriptor::CPPTYPE_UINT32:
      value = rep ? r->GetRepeatedUInt32(m, f, index) : r->GetUInt32(m, f);
      text = std::to_string(static_cast<uint32_t>(value));
      break;
    case pb::FieldDescriptor::CPPTYPE_UINT64: {
      const uint64_t v = rep ? r->GetRepeatedUInt64(m, f, index) : r->GetUInt64(m, f);
      value = v;
      text = std::to_string(v);
      break;
    }
    case pb::FieldDescriptor::CPPTYPE_ENUM: {
      const pb::EnumValueDescriptor* e = rep ? r->GetRepeatedEnum(m, f, index) : r->GetEnum(m, f);
      const std::string& name = e->name();
      const std::string suffix = "_UNSPECIFIED";
      if (e->number() == 0 && name.size() >= suffix.size() &&
          name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0) {
        std::string choices;
        for (int i = 0; i < e->type()->value_count(); ++i) {
          if (e->type()->value(i)->number() == 0) continue;
          choices += (choices.empty() ? "" : "|") + e->type()->value(i)->name();
        }
        return Status::InvalidArgument(where + ": field " + path + " = " + name + ": choose one of " + choices);
      }
      return Status::Ok();
    }
    default:
      return Status::Ok();  // bool, string: nothing declared
  }
  if (!f->options().HasExtension(range)) return Status::Ok();
  const Range& bounds = f->options().GetExtension(range);
  if (InRange(value, bounds)) return Status::Ok();
  return Status::InvalidArgument(where + ": field " + path + " = " + text + " is out of range " + RangeText(bounds));
}

// Walks every set field of `m` (depth first, in field-number order).
// `tree` may be null (no locations); `line0` is the enclosing section's line.
Status WalkFields(const pb::Message& m, const ParseInfoTree* tree, const std::string& prefix,
                  const std::string& source, int line0) {
  const pb::Reflection* r = m.GetReflection();
  std::vector<const pb::FieldDescriptor*> fields;
  r->ListFields(m, &fields);
  for (const pb::FieldDescriptor* f : fields) {
    const int count = f->is_repeated() ? r->FieldSize(m, f) : 1;
    for (int i = 0; i < count; ++i) {
      const int index = f->is_repeated() ? i : -1;
      const std::string path = prefix + f->name() + (f->is_repeated() ? "[" + std::to_string(i) + "]" : "");
      int line = line0;
      if (tree != nullptr) {
        const int l = tree->GetLocation(f, index).line;
        if (l >= 0) line = l;
      }
      if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
        const pb::Message& sub = f->is_repeated() ? r->GetRepeatedMessage(m, f, i) : r->GetMessage(m, f);
        const ParseInfoTree* subtree = tree != nullptr ? tree->GetTreeForNested(f, index) : nullptr;
        NRMC_RETURN_IF_ERROR(WalkFields(sub, subtree, path + ".", source, line));
      } else {
        NRMC_RETURN_IF_ERROR(CheckScalar(m, f, index, path, At(source, line)));
      }
    }
  }
  return Status::Ok();
}

// Parses into `out` (a fresh message) recording locations into `tree`, then walks it.
Status ParseInto(const std::string& text, const std::string& source, pb::Message* out, ParseInfoTree* tree) {
  FirstErrorCollector errors(source);
  pb::TextFormat::Parser parser;
  parser.RecordErrorsTo(&errors);
  parser.WriteLocationsTo(tree);
  if (!parser.ParseFromString(text, out)) {
    return Status::InvalidArgument(errors.error().empty() ? source + ": cannot parse" : errors.error());
  }
  return WalkFields(*out, tree, "", source, -1);
}

// Configuration files are small text: a FIFO, a device or a huge file is an
// error naming the path, never a hang or an allocation of its size.
constexpr size_t kMaxConfigBytes = 1 << 20;

Result<std::string> ReadFile(const std::string& path) {
  // O_NONBLOCK: opening a FIFO with no writer must not block (it is refused below).
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return Status::Io("cannot read " + path + ": " + std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const int err = errno;
    ::close(fd);
    return Status::Io("cannot read " + path + ": " + std::strerror(err));
  }
  if (!S_ISREG(st.st_mode)) {
    ::close(fd);
    return Status::InvalidArgument(path + ": not a regular file (a FIFO, a device or a directory); " +
                                   "a configuration is a text file");
  }
  std::string text;
  char buf[65536];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof(buf));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int err = errno;
      ::close(fd);
      return Status::Io("cannot read " + path + ": " + std::strerror(err));
    }
    if (n == 0) break;
    text.append(buf, static_cast<size_t>(n));
    if (text.size() > kMaxConfigBytes) {
      ::close(fd);
      return Status::InvalidArgument(path + ": more than " + std::to_string(kMaxConfigBytes) +
                                     " bytes; a configuration is a small text file");
    }
  }
  ::close(fd);
  return text;
}

// Whether `text` holds anything but whitespace and # comments.
bool HasContent(const std::string& text) {
  bool comment = false;
  for (char c : text) {
    if (c == '\n') comment = false;
    else if (!comment && c == '#') comment = true;
    else if (!comment && !std::isspace(static_cast<unsigned char>(c))) return true;
  }
  return false;
}

// Maps a dotted field path ("camera_sim.motion.kind", "component[2].name")
// to "source:line": the line of the field, else of the deepest enclosing
// section present in the file, else just "source".
class Locator {
 public:
  Locator(std::string source, const pb::Descriptor* root, const ParseInfoTree* tree)
      : source_(std::move(source)), root_(root), tree_(tree) {}

  const std::string& source() const { return source_; }

  // The 0-based line of `path` (or its nearest located ancestor); -1: none.
  // `exact` is set when the field itself has a location.
  int Line(const std::string& path, bool* exact = nullptr) const {
    if (exact != nullptr) *exact = false;
    const pb::Descriptor* d = root_;
    const ParseInfoTree* t = tree_;
    int line = -1;
    size_t start = 0;
    while (t != nullptr && d != nullptr && start <= path.size()) {
      const size_t dot = path.find('.', start);
      std::string seg = path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
      int index = -1;
      if (const size_t b = seg.find('['); b != std::string::npos) {
        index = std::atoi(seg.c_str() + b + 1);
        seg.resize(b);
      }
      const pb::FieldDescriptor* f = d->FindFieldByName(seg);
      if (f == nullptr) break;
      if (f->is_repeated() && index < 0) index = 0;
      if (!f->is_repeated()) index = -1;
      const int l = t->GetLocation(f, index).line;
      if (l < 0) break;
      line = l;
      if (dot == std::string::npos) {
        if (exact != nullptr) *exact = true;
        break;
      }
      t = f->message_type() != nullptr ? t->GetTreeForNested(f, index) : nullptr;
      d = f->message_type();
      start = dot + 1;
    }
    return line;
  }
  bool Has(const std::string& path) const {
    bool exact = false;
    Line(path, &exact);
    return exact;
  }
  std::string Where(const std::string& path) const { return At(source_, Line(path)); }
  // "source:line: field <path>: <what>".
  Status Error(const std::string& path, const std::string& what) const {
    return Status::InvalidArgument(Where(path) + ": field " + path + ": " + what);
  }

 private:
  std::string source_;
  const pb::Descriptor* root_;
  const ParseInfoTree* tree_;
};

// The cross-field rules. `s` prefixes the section's fields ("" in a
// component's own file, "camera_sim." in a compose file); the run is always
// at "run." (top level of either file).

Status RunRules(const Run& run, const Locator& loc) {
  if (!(run.settle_seconds() < run.cancel_seconds())) {
    const std::string field = loc.Has("run.cancel_seconds") && !loc.Has("run.settle_seconds") ? "run.cancel_seconds"
                                                                                              : "run.settle_seconds";
    return loc.Error(field, "settle_seconds = " + Num(run.settle_seconds()) + " must be < cancel_seconds = " +
                                Num(run.cancel_seconds()));
  }
  return Status::Ok();
}

Status CameraSimRules(const CameraSimConfig& c, const Run& run, const Locator& loc, const std::string& s) {
  NRMC_RETURN_IF_ERROR(RunRules(run, loc));
  const auto& kinds = ::nrmc::MotionKinds();
  if (std::find(kinds.begin(), kinds.end(), c.motion().kind()) == kinds.end()) {
    std::string known;
    for (const auto& k : kinds) known += (known.empty() ? "" : "|") + k;
    return loc.Error(s + "motion.kind", "'" + c.motion().kind() + "' is not one of " + known);
  }
  if (c.motion().has_axis_w()) {
    const Eigen::Vector3d axis(c.motion().axis_w().x(), c.motion().axis_w().y(), c.motion().axis_w().z());
    if (!(axis.norm() >= 1e-9)) return loc.Error(s + "motion.axis_w", "must be a finite non-zero vector");
  }
  const ::nrmc::ObjectConfig object = ToCore(c.object());
  if (auto rest = ::nrmc::MakeRestShape(object); !rest.ok()) return loc.Error(s + "object", rest.status().message());
  if (auto motion = ::nrmc::MakeMotion(ToCore(c.motion()), object); !motion.ok())
    return loc.Error(s + "motion", motion.status().message());
  if (Status st = ToCore(c.camera()).Validate(); !st.ok()) return loc.Error(s + "camera", st.message());
  // The render size is the camera's by construction (RenderOptions from CameraModel).
  if (!(c.render().peak() > c.render().background()))
    return loc.Error(s + "render.peak", "peak = " + Num(c.render().peak()) + " must be above background = " +
                                            Num(c.render().background()) + " (blobs are detected above it)");
  for (const char* pose : {"reference_pose", "working_pose"}) {
    const PoseConfig& p = std::string(pose) == "reference_pose" ? c.reference_pose() : c.working_pose();
    if (Status st = ::nrmc::CheckFinite(ToCore(p).matrix(), pose); !st.ok()) return loc.Error(s + pose, st.message());
  }
  if (c.depth().source() == DepthConfig::SOURCE_UNSPECIFIED)
    return loc.Error(s + "depth.source", "choose MODEL or SENSOR");
  if (c.motion().has_change() && !c.motion().change().has_at_s())
    return loc.Error(s + "motion.change", "at_s (when the motion changes) is required");
  return Status::Ok();
}

Status FeatureTrackerRules(const FeatureTrackerConfig& c, const Run& run, const Locator& loc, const std::string& s) {
  NRMC_RETURN_IF_ERROR(RunRules(run, loc));
  if (c.detect().max_area_px() < c.detect().min_area_px()) {
    const std::string field = loc.Has(s + "detect.min_area_px") && !loc.Has(s + "detect.max_area_px")
                                  ? s + "detect.min_area_px"
                                  : s + "detect.max_area_px";
    return loc.Error(field, "max_area_px = " + std::to_string(c.detect().max_area_px()) +
                                " must be >= min_area_px = " + std::to_string(c.detect().min_area_px()));
  }
  if (c.detect().window_px() > 0 && c.detect().window_px() < 4)
    return loc.Error(s + "detect.window_px", "window_px = " + std::to_string(c.detect().window_px()) +
                                                 " must be 0 (whole image) or >= 4");
  if (c.tracking().max_gate_px() < c.tracking().min_gate_px())
    return loc.Error(s + "tracking.max_gate_px", "max_gate_px = " + Num(c.tracking().max_gate_px()) +
                                                     " must be >= min_gate_px = " + Num(c.tracking().min_gate_px()));
  return Status::Ok();
}

Status ManifoldLearnerRules(const ManifoldLearnerConfig& c, const Run& run, const Locator& loc, const std::string& s) {
  NRMC_RETURN_IF_ERROR(RunRules(run, loc));
  const double frames = std::round(run.learn_seconds() * run.rate_hz());
  const int knots = c.manifold().knots();
  if (frames < 2.0 * knots) {
    const std::string knots_field = s + "manifold.knots";
    const bool blame_knots = loc.Has(knots_field) && !loc.Has("run.learn_seconds") && !loc.Has("run.rate_hz");
    return loc.Error(blame_knots ? knots_field : "run.learn_seconds",
                     "learn_seconds = " + Num(run.learn_seconds()) + " at rate_hz = " + Num(run.rate_hz()) + " gives " +
                         Num(frames) + " frames, too few for " + knots_field + " = " + std::to_string(knots) +
                         " (need >= 2 frames per knot)");
  }
  if (!(c.manifold().min_period_s() < c.manifold().max_period_s())) {
    const std::string field = loc.Has(s + "manifold.max_period_s") && !loc.Has(s + "manifold.min_period_s")
                                  ? s + "manifold.max_period_s"
                                  : s + "manifold.min_period_s";
    return loc.Error(field, "min_period_s = " + Num(c.manifold().min_period_s()) + " must be < max_period_s = " +
                                Num(c.manifold().max_period_s()));
  }
  if (c.update().max_frames() < c.update().min_frames())
    return loc.Error(s + "update.max_frames", "max_frames = " + std::to_string(c.update().max_frames()) +
                                                  " must be >= min_frames = " + std::to_string(c.update().min_frames()));
  return Status::Ok();
}

Status PredictorRules(const PredictorConfig& c, const Run& run, const Locator& loc, const std::string& s) {
  NRMC_RETURN_IF_ERROR(RunRules(run, loc));
  if (!(c.update().rearm_px() < c.update().threshold_px())) {
    const std::string field = loc.Has(s + "update.threshold_px") && !loc.Has(s + "update.rearm_px")
                                  ? s + "update.threshold_px"
                                  : s + "update.rearm_px";
    return loc.Error(field, "rearm_px = " + Num(c.update().rearm_px()) + " must be < threshold_px = " +
                                Num(c.update().threshold_px()) + " (hysteresis)");
  }
  if (c.update().window_frames() > 0 && c.update().request_frames() < c.update().window_frames())
    return loc.Error(s + "update.request_frames", "request_frames = " + std::to_string(c.update().request_frames()) +
                                                      " must be >= window_frames = " +
                                                      std::to_string(c.update().window_frames()));
  return Status::Ok();
}

Status ServoControllerRules(const ServoControllerConfig& c, const Run& run, const Locator& loc, const std::string& s) {
  NRMC_RETURN_IF_ERROR(RunRules(run, loc));
  if (c.control().mode() == MODE_UNSPECIFIED)
    return loc.Error(s + "control.mode", "choose PASSIVE, FEEDBACK, PREDICTIVE or ORACLE");
  if (Status st = ::nrmc::ValidateControlOptions(ToCore(c.control())); !st.ok())
    return loc.Error(s + "control", st.message());
  return Status::Ok();
}

Status VideoSourceRules(const VideoSourceConfig& c, const Run& run, const Locator& loc, const std::string& s) {
  NRMC_RETURN_IF_ERROR(RunRules(run, loc));
  if (c.source().empty()) return loc.Error(s + "source", "empty: a video file, camera:N or /dev/videoN");
  if (c.intrinsics().empty())
    return loc.Error(s + "intrinsics", "empty: the camera's calibration file (OpenCV's YAML: camera_matrix, ...)");
  return Status::Ok();
}

// The compose-level rules: the component list, and no run inside a section.
Status ComponentRules(Compose* compose, const Locator& loc) {
  if (compose->component_size() == 0) {
    for (const auto& name : KnownComponents()) compose->add_component()->set_name(name);
    return Status::Ok();
  }
  // video-source may stand in for camera-sim (docs/design.md, "Real video in").
  std::vector<std::string> known = KnownComponents();
  known.push_back(kVideoSource);
  std::string known_text;
  for (const auto& k : known) known_text += (known_text.empty() ? "" : ", ") + k;
  std::vector<std::string> seen;
  for (int i = 0; i < compose->component_size(); ++i) {
    const Component& c = compose->component(i);
    const std::string field = "component[" + std::to_string(i) + "].name";
    if (!c.has_name()) return loc.Error(field, "missing (one of " + known_text + ")");
    if (std::find(known.begin(), known.end(), c.name()) == known.end())
      return loc.Error(field, "unknown component '" + c.name() + "' (known: " + known_text + ")");
    for (size_t j = 0; j < seen.size(); ++j) {
      if (seen[j] != c.name()) continue;
      const int first = loc.Line("component[" + std::to_string(j) + "].name");
      return loc.Error(field, "duplicate component '" + c.name() + "'" +
                                  (first >= 0 ? " (first on line " + std::to_string(first + 1) + ")" : ""));
    }
    seen.push_back(c.name());
  }
  const bool video = std::find(seen.begin(), seen.end(), kVideoSource) != seen.end();
  if (video && std::find(seen.begin(), seen.end(), "camera-sim") != seen.end())
    return loc.Error("component", "camera-sim and video-source exclude each other (one source drives the run)");
  const std::string source = video ? kVideoSource : "camera-sim";
  const int sim = static_cast<int>(std::find(seen.begin(), seen.end(), source) - seen.begin());
  if (sim == static_cast<int>(seen.size()))
    return loc.Error("component", "no camera-sim component (or video-source: it drives the run; the run ends when it exits)");
  if (!compose->component(sim).enabled())
    return loc.Error("component[" + std::to_string(sim) + "].enabled",
                     source + " cannot be disabled (the run ends when it exits)");
  if (video && compose->security())
    return loc.Error("security", "not with video-source yet (the permissions name camera-sim as the image's writer)");
  if (video && compose->shared_memory()) return loc.Error("shared_memory", "not with video-source yet");
  return Status::Ok();
}

Status NoRunInSections(const Compose& c, const Locator& loc) {
  const std::pair<const char*, bool> sections[] = {
      {"camera_sim", c.camera_sim().has_run()},           {"feature_tracker", c.feature_tracker().has_run()},
      {"manifold_learner", c.manifold_learner().has_run()}, {"predictor", c.predictor().has_run()},
      {"servo_controller", c.servo_controller().has_run()},   {"video_source", c.video_source().has_run()},
  };
  for (const auto& [name, has_run] : sections) {
    if (has_run) return loc.Error(std::string(name) + ".run", "set run in the compose file's top-level run section");
  }
  return Status::Ok();
}

Status ComposeRules(Compose* c, const Locator& loc) {
  NRMC_RETURN_IF_ERROR(ComponentRules(c, loc));
  NRMC_RETURN_IF_ERROR(NoRunInSections(*c, loc));
  const bool video = RunSource(*c) == kVideoSource;
  if (video) {
    NRMC_RETURN_IF_ERROR(VideoSourceRules(c->video_source(), c->run(), loc, "video_source."));
    const auto mode = c->feature_tracker().tracking().mode();
    if (c->video_source().has_features() && c->video_source().features() != mode)
      return loc.Error("video_source.features", TrackingConfig::Mode_Name(c->video_source().features()) +
                                                    ", but feature_tracker.tracking.mode is " +
                                                    TrackingConfig::Mode_Name(mode) + " (they must agree)");
  }
  NRMC_RETURN_IF_ERROR(CameraSimRules(c->camera_sim(), c->run(), loc, "camera_sim."));
  NRMC_RETURN_IF_ERROR(FeatureTrackerRules(c->feature_tracker(), c->run(), loc, "feature_tracker."));
  NRMC_RETURN_IF_ERROR(ManifoldLearnerRules(c->manifold_learner(), c->run(), loc, "manifold_learner."));
  NRMC_RETURN_IF_ERROR(PredictorRules(c->predictor(), c->run(), loc, "predictor."));
  NRMC_RETURN_IF_ERROR(ServoControllerRules(c->servo_controller(), c->run(), loc, "servo_controller."));
  // Whatever the rules above missed, the in-process driver's own check catches.
  auto sim = ToSimulationConfig(*c);
  if (!sim.ok()) return Status::InvalidArgument(loc.source() + ": " + sim.status().message());
  // Nothing renders in a video-source run: its features pair with the tracker's mode (above), not camera_sim.render.
  if (video)
    sim->render.mode = sim->tracking_mode == ::nrmc::TrackingMode::kLk ? ::nrmc::RenderOptions::Mode::kTextured
                                                                       : ::nrmc::RenderOptions::Mode::kBlobs;
  if (Status st = ::nrmc::ValidateSimulationConfig(*sim); !st.ok())
    return Status::InvalidArgument(loc.source() + ": the run's configuration: " + st.message());
  return Status::Ok();
}

// Validates one executable's own file (no locations: the message may come from anywhere).
template <typename Config, typename Rules>
Status ValidateStandalone(const Config& c, const std::string& source, Rules rules) {
  NRMC_RETURN_IF_ERROR(CheckFields(c, source));
  return rules(c, c.run(), Locator(source, c.GetDescriptor(), nullptr), "");
}

}  // namespace

Status ParseTextConfig(const std::string& text, const std::string& source, pb::Message* message) {
  std::unique_ptr<pb::Message> parsed(message->New());
  ParseInfoTree tree;
  NRMC_RETURN_IF_ERROR(ParseInto(text, source, parsed.get(), &tree));
  message->CopyFrom(*parsed);
  return Status::Ok();
}

Result<std::string> ReadConfigFile(const std::string& path) { return ReadFile(path); }

Status LoadTextConfig(const std::string& path, pb::Message* message) {
  NRMC_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
  return ParseTextConfig(text, path, message);
}

Status CheckFields(const pb::Message& message, const std::string& source) {
  return WalkFields(message, nullptr, "", source, -1);
}

const std::vector<std::string>& KnownComponents() {
  static const std::vector<std::string> names = {"camera-sim", "feature-tracker", "manifold-learner", "predictor",
                                                 "servo-controller"};
  return names;
}

Result<Compose> ParseCompose(const std::string& text, const std::string& source) {
  Compose compose;
  ParseInfoTree tree;
  NRMC_RETURN_IF_ERROR(ParseInto(text, source, &compose, &tree));
  NRMC_RETURN_IF_ERROR(ComposeRules(&compose, Locator(source, Compose::descriptor(), &tree)));
  return compose;
}

Result<Compose> LoadCompose(const std::string& path) {
  NRMC_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
  // An empty file is a mistake (a wrong path, a truncated copy), not "the default graph".
  if (!HasContent(text))
    return Status::InvalidArgument(path + ": empty compose file (no run, no component); compose/oscillatory.pbtxt "
                                   "is the default run");
  return ParseCompose(text, path);
}

Result<std::string> ComponentConfigText(const Compose& compose, const std::string& component) {
  std::string text;
  bool printed = false;
  auto print = [&](auto config) {
    config.mutable_run()->CopyFrom(compose.run());
    printed = pb::TextFormat::PrintToString(config, &text);
  };
  if (component == "camera-sim") {
    CameraSimConfig c = compose.camera_sim();
    if (compose.servo_controller().control().mode() == ORACLE) c.set_publish_oracle(true);
    // The envelope of the twists it accepts: the servo's own limits (docs/design.md, "Safety envelope").
    if (!c.has_twist_limits()) {
      c.mutable_twist_limits()->set_max_linear_mps(compose.servo_controller().control().max_linear_mps());
      c.mutable_twist_limits()->set_max_angular_radps(compose.servo_controller().control().max_angular_radps());
    }
    // Frame 0 waits for the components that start with it (a delayed one joins late by design).
    if (c.await_components_size() == 0) {
      for (const Component& comp : compose.component())
        if (comp.enabled() && comp.name() != "camera-sim" && comp.start_delay_s() == 0) c.add_await_components(comp.name());
      if (compose.component_size() == 0)
        for (const std::string& name : KnownComponents())
          if (name != "camera-sim") c.add_await_components(name);
    }
    print(std::move(c));
  } else if (component == kVideoSource) {
    VideoSourceConfig c = compose.video_source();
    if (!c.has_features()) c.set_features(compose.feature_tracker().tracking().mode());  // as the tracker will choose
    if (c.await_components_size() == 0)
      for (const Component& comp : compose.component())
        if (comp.enabled() && comp.name() != kVideoSource && comp.start_delay_s() == 0) c.add_await_components(comp.name());
    print(std::move(c));
  } else if (component == "feature-tracker") {
    print(compose.feature_tracker());
  } else if (component == "manifold-learner") {
    print(compose.manifold_learner());
  } else if (component == "predictor") {
    print(compose.predictor());
  } else if (component == "servo-controller") {
    print(compose.servo_controller());
  } else {
    return Status::NotFound("unknown component '" + component + "'");
  }
  if (!printed) return Status::Internal("cannot print the configuration of " + component);
  return text;
}

Status ValidateCameraSim(const CameraSimConfig& c, const std::string& source) {
  return ValidateStandalone(c, source, CameraSimRules);
}
Status ValidateVideoSource(const VideoSourceConfig& c, const std::string& source) {
  return ValidateStandalone(c, source, VideoSourceRules);
}
std::string RunSource(const Compose& compose) {
  for (const Component& c : compose.component())
    if (c.name() == kVideoSource) return kVideoSource;
  return "camera-sim";
}
Status ValidateFeatureTracker(const FeatureTrackerConfig& c, const std::string& source) {
  return ValidateStandalone(c, source, FeatureTrackerRules);
}
Status ValidateManifoldLearner(const ManifoldLearnerConfig& c, const std::string& source) {
  return ValidateStandalone(c, source, ManifoldLearnerRules);
}
Status ValidatePredictor(const PredictorConfig& c, const std::string& source) {
  return ValidateStandalone(c, source, PredictorRules);
}
Status ValidateServoController(const ServoControllerConfig& c, const std::string& source) {
  return ValidateStandalone(c, source, ServoControllerRules);
}

}  // namespace nrmc::config
