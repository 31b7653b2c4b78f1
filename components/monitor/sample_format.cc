#include "monitor/sample_format.h"

#include <algorithm>
#include <cinttypes>
#include <cstdarg>
#include <cstdio>
#include <ctime>

#include "runtime/messages.h"

namespace nrmc::monitor {
namespace {

// How many leading values a sequence shows.
constexpr uint32_t kShown = 4;

std::string Printf(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
std::string Printf(const char* fmt, ...) {
  char buf[512];
  va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(buf, sizeof buf, fmt, ap);
  va_end(ap);
  return buf;
}

std::string Line(const std::string& field, const std::string& value) { return "  " + field + ": " + value + "\n"; }

// "12 values [0.1, 0.2, 0.3, 0.4, ...]".
std::string Doubles(const dds_sequence_double& s) {
  std::string out = std::to_string(s._length) + (s._length == 1 ? " value" : " values");
  if (s._length == 0) return out;
  out += " [";
  for (uint32_t i = 0; i < std::min(s._length, kShown); ++i) out += (i ? ", " : "") + Printf("%.6g", s._buffer[i]);
  return out + (s._length > kShown ? ", ...]" : "]");
}

std::string Str(const char* s) { return s == nullptr ? "" : std::string("\"") + s + "\""; }

std::string Bool(bool b) { return b ? "yes" : "no"; }

// Stamps as offsets from the capture (only the stages reached).
std::string FormatStamps(const nrmc_common_Stamps& s) {
  if (s.capture_ns == 0) return "none";
  std::string out = "capture " + FormatWallTime(s.capture_ns);
  const std::pair<const char*, int64_t> stages[] = {
      {"tracker_in", s.tracker_in_ns},     {"tracker_out", s.tracker_out_ns}, {"predictor_in", s.predictor_in_ns},
      {"predictor_out", s.predictor_out_ns}, {"servo_in", s.servo_in_ns},     {"servo_out", s.servo_out_ns}};
  for (const auto& [name, t] : stages)
    if (t != 0) out += Printf("  %s +%.3f ms", name, static_cast<double>(t - s.capture_ns) * 1e-6);
  return out;
}

// Both camera states (the common one and the image's bounded one) print alike.
template <typename State>
std::string FormatState(const State& s, const char* indent, const std::string& depth) {
  std::string out;
  out += Printf("%sframe: %" PRIu64 "  t: %.4f s  phase: %s  cancel_start: %" PRId64 "  pose_jump: %s\n", indent,
                s.frame, s.t, PhaseName(s.phase), s.cancel_start, Bool(s.pose_jump).c_str());
  const double* t = s.pose.translation;
  out += Printf("%spose: translation [%.4f, %.4f, %.4f]  rotation [%.4f %.4f %.4f; %.4f %.4f %.4f; %.4f %.4f %.4f]\n",
                indent, t[0], t[1], t[2], s.pose.rotation[0], s.pose.rotation[1], s.pose.rotation[2],
                s.pose.rotation[3], s.pose.rotation[4], s.pose.rotation[5], s.pose.rotation[6], s.pose.rotation[7],
                s.pose.rotation[8]);
  const nrmc_common_Intrinsics& k = s.intrinsics;
  out += Printf("%sintrinsics: fx %.2f  fy %.2f  cx %.2f  cy %.2f  %d x %d\n", indent, k.fx, k.fy, k.cx, k.cy, k.width,
                k.height);
  out += std::string(indent) + "depth: " + depth + "\n";
  return out;
}

std::string FormatState(const nrmc_common_CameraState& s, const char* indent) {
  return FormatState(s, indent, Doubles(s.depth));
}

std::string FormatState(const nrmc_camera_ImageState& s, const char* indent) {
  dds_sequence_double depth{};
  depth._length = depth._maximum = std::min<uint32_t>(s.depth_count, nrmc_camera_IMAGE_MAX_POINTS);
  depth._buffer = const_cast<double*>(s.depth);
  return FormatState(s, indent, Doubles(depth) + (s.depth_count > nrmc_camera_IMAGE_MAX_POINTS ? " (depth_count " +
                                                  std::to_string(s.depth_count) + " over the maximum)" : ""));
}

}  // namespace

const char* PhaseName(nrmc_common_RunPhase phase) {
  switch (phase) {
    case nrmc_common_PHASE_LEARNING: return "learning";
    case nrmc_common_PHASE_WAITING: return "waiting";
    case nrmc_common_PHASE_CANCELLING: return "cancelling";
    case nrmc_common_PHASE_DONE: return "done";
  }
  return "?";
}

std::string FormatWallTime(int64_t ns) {
  const time_t secs = static_cast<time_t>(ns / 1000000000);
  struct tm tm {};
  gmtime_r(&secs, &tm);
  char buf[64];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S", &tm);
  return Printf("%s.%06d", buf, static_cast<int>((ns % 1000000000) / 1000));
}

std::string FormatEchoHeader(const std::string& topic, const SampleMeta& meta) {
  return Printf("--- %s #%d  source %s  latency %.3f ms\n", topic.c_str(), meta.index,
                FormatWallTime(meta.source_ns).c_str(), static_cast<double>(meta.received_wall_ns - meta.source_ns) * 1e-6);
}

std::string FormatBody(const nrmc_camera_Image& m) {
  return Line("camera_id", std::to_string(m.camera_id)) + Line("stamps", FormatStamps(m.stamps)) +
         FormatState(m.state, "  ") +
         Line("image", Printf("%u x %u mono8, %" PRIu64 " pixel bytes%s", m.width, m.height,
                              static_cast<uint64_t>(m.width) * m.height,
                              static_cast<uint64_t>(m.width) * m.height <= nrmc_camera_IMAGE_MAX_PIXELS
                                  ? ""
                                  : " (more than the type carries)"));
}

std::string FormatBody(const nrmc_common_CameraState& m) { return FormatState(m, "  "); }

std::string FormatBody(const nrmc_camera_GroundTruth& m) {
  return Line("camera_id", std::to_string(m.camera_id)) +
         Printf("  frame: %" PRIu64 "  t: %.4f s  phase: %s\n", m.frame, m.t, PhaseName(m.phase)) +
         Printf("  residual_px: %.4f  passive_px: %.4f\n", m.residual_px, m.passive_px) +
         Line("reference_px", Doubles(m.reference_px)) + Line("oracle_feedforward", Doubles(m.oracle_feedforward)) +
         Line("oracle_lead", Doubles(m.oracle_lead));
}

std::string FormatBody(const nrmc_camera_ObjectModel& m) {
  return Line("camera_id", std::to_string(m.camera_id)) +
         Line("points_w", Printf("%u points (", m.points_w._length / 3) + Doubles(m.points_w) + ")");
}

std::string FormatBody(const nrmc_vision_Features& m) {
  std::string out = Line("camera_id", std::to_string(m.camera_id)) + Line("stamps", FormatStamps(m.stamps)) +
                    FormatState(m.state, "  ");
  uint32_t measured = 0, valid = 0;
  for (uint32_t i = 0; i < m.points._length; ++i) {
    measured += m.points._buffer[i].measured;
    valid += m.points._buffer[i].valid;
  }
  out += Printf("  points: %u (%u measured, %u valid)\n", m.points._length, measured, valid);
  for (uint32_t i = 0; i < std::min(m.points._length, kShown); ++i) {
    const nrmc_vision_Feature& f = m.points._buffer[i];
    out += Printf("    id %d  u %.3f  v %.3f  %s%s\n", f.id, f.u, f.v, f.measured ? "measured" : "coasting",
                  f.valid ? "" : " (invalid)");
  }
  if (m.points._length > kShown) out += Printf("    ... %u more\n", m.points._length - kShown);
  return out;
}

std::string FormatBody(const nrmc_model_AppearanceModel& m) {
  return Printf("  model_id: %u  version: %u  created: %s\n", m.model_id, m.version, FormatWallTime(m.created_ns).c_str()) +
         Printf("  learned_frames: %" PRIu64 "  dt: %.6g s  dim: %d  k: %d  theta: %.4g\n", m.learned_frames, m.dt,
                m.dim, m.k, m.theta) +
         Printf("  period_s: %.6g  fit_rms: %.6g  knots: %d\n", m.period_s, m.fit_rms, m.knots) +
         Line("mean", Doubles(m.mean)) + Line("basis", Doubles(m.basis)) + Line("eigenvalues", Doubles(m.eigenvalues)) +
         Line("control_points", Doubles(m.control_points));
}

std::string FormatBody(const nrmc_model_UpdateRequest& m) {
  return Line("client", Str(m.client)) + Printf("  seq: %" PRIu64 "  base_version: %u  dim: %d  error_px: %.4f\n", m.seq,
                                                m.base_version, m.dim, m.error_px) +
         Line("appearances", Doubles(m.appearances)) + Line("times", Doubles(m.times)) + Line("reason", Str(m.reason));
}

std::string FormatBody(const nrmc_model_UpdateReply& m) {
  return Line("client", Str(m.client)) +
         Printf("  seq: %" PRIu64 "  ok: %s  version: %u  k: %d  period_s: %.6g  elapsed_ms: %.3f\n", m.seq,
                Bool(m.ok).c_str(), m.version, m.k, m.period_s, m.elapsed_ms) +
         Line("error", Str(m.error));
}

std::string FormatBody(const nrmc_control_Prediction& m) {
  return Line("camera_id", std::to_string(m.camera_id)) + Line("stamps", FormatStamps(m.stamps)) +
         Printf("  frame: %" PRIu64 "  t: %.4f s  model_version: %u\n", m.frame, m.t, m.model_version) +
         Printf("  observed: %s  usable: %s  phase: %.4f  rate_hz: %.4f\n", Bool(m.observed).c_str(),
                Bool(m.usable).c_str(), m.phase, m.rate_hz) +
         Line("feedforward", Doubles(m.feedforward)) + Line("object_lead", Doubles(m.object_lead)) +
         Line("predicted_reference", Doubles(m.predicted_reference)) +
         Printf("  rejected_observations: %u  reacquisitions: %u\n", m.rejected_observations, m.reacquisitions) +
         Line("predicted_ahead", Doubles(m.predicted_ahead));
}

std::string FormatBody(const nrmc_control_Twist& m) {
  const double* v = m.velocity;
  return Line("camera_id", std::to_string(m.camera_id)) + Line("stamps", FormatStamps(m.stamps)) +
         Printf("  frame: %" PRIu64 "  t: %.4f s  phase: %s  mode: %s\n", m.frame, m.t, PhaseName(m.phase),
                runtime::TwistModeName(m.mode)) +
         Printf("  velocity: vx %.6f  vy %.6f  vz %.6f  (m/s)  wx %.6f  wy %.6f  wz %.6f  (rad/s)\n", v[0], v[1], v[2],
                v[3], v[4], v[5]) +
         Printf("  limited: %s  feedforward_used: %s  error_norm: %.6g\n", Bool(m.limited).c_str(),
                Bool(m.feedforward_used).c_str(), m.error_norm) +
         Printf("  feedforward_skipped: %u  limited_frames: %u  lost_feature_frames: %u\n", m.feedforward_skipped,
                m.limited_frames, m.lost_feature_frames);
}

std::string FormatBody(const nrmc_system_ComponentStatus& m) {
  std::string refused;
  for (const auto& [key, count] : runtime::DropsOf(m).refused)
    refused += (refused.empty() ? "" : ", ") + key + " " + std::to_string(count);
  return Line("component", Str(m.component)) + Printf("  pid: %d  host: %s\n", m.pid, Str(m.host).c_str()) +
         Printf("  state: %s  progress: %.3g\n", StateName(m.state), m.progress) + Line("detail", Str(m.detail)) +
         Printf("  frames: %" PRIu64 "  dropped: %" PRIu64 "\n", m.frames, m.dropped) +
         (refused.empty() ? "" : Line("refused", refused)) +
         Line("last_warning", Str(m.last_warning)) + Line("stamp", FormatWallTime(m.stamp_ns));
}

}  // namespace nrmc::monitor
