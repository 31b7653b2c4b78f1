// How `nrmc-monitor echo` prints a sample of each of our types: one block
// per sample, a header line (topic, index, source and reception time), then
// "field: value" lines. Large arrays are summarised (the image: its size,
// not its pixels; features: the first few points; sequences: length and the
// first values). Pure, no DDS.
#pragma once

#include <cstdint>
#include <string>

#include "runtime/status_reporter.h"
#include "runtime/types.h"

namespace nrmc::monitor {

// Where and when one sample was seen.
struct SampleMeta {
  int index = 0;                // 1, 2, ... in this echo
  int64_t source_ns = 0;        // the writer's timestamp (CLOCK_REALTIME of its host)
  int64_t received_wall_ns = 0;  // when the monitor took it (CLOCK_REALTIME)
};

// "--- nrmc/control/twist #3  source 2024-05-01 12:00:00.123456  latency 0.412 ms"
std::string FormatEchoHeader(const std::string& topic, const SampleMeta& meta);

// The body lines ("  field: value\n" each) of one sample.
std::string FormatBody(const nrmc_camera_Image& m);
std::string FormatBody(const nrmc_common_CameraState& m);
std::string FormatBody(const nrmc_camera_GroundTruth& m);
std::string FormatBody(const nrmc_camera_ObjectModel& m);
std::string FormatBody(const nrmc_vision_Features& m);
std::string FormatBody(const nrmc_model_AppearanceModel& m);
std::string FormatBody(const nrmc_model_UpdateRequest& m);
std::string FormatBody(const nrmc_model_UpdateReply& m);
std::string FormatBody(const nrmc_control_Prediction& m);
std::string FormatBody(const nrmc_control_Twist& m);
std::string FormatBody(const nrmc_system_ComponentStatus& m);

// "learning", "waiting", "cancelling", "done".
const char* PhaseName(nrmc_common_RunPhase phase);
// "STARTING", "READY", "RUNNING", "DEGRADED", "STOPPING", "FAILED".
using runtime::StateName;  // runtime/status_reporter.h
// "2024-05-01 12:00:00.123456" (UTC) for a CLOCK_REALTIME time in ns.
std::string FormatWallTime(int64_t ns);

// The Stamps record if the type has one (image, features, prediction, twist), else nullptr.
inline const nrmc_common_Stamps* StampsOf(const nrmc_camera_Image& m) { return &m.stamps; }
inline const nrmc_common_Stamps* StampsOf(const nrmc_vision_Features& m) { return &m.stamps; }
inline const nrmc_common_Stamps* StampsOf(const nrmc_control_Prediction& m) { return &m.stamps; }
inline const nrmc_common_Stamps* StampsOf(const nrmc_control_Twist& m) { return &m.stamps; }
template <typename T>
const nrmc_common_Stamps* StampsOf(const T&) {
  return nullptr;
}

// The frame and simulation time a periodic sample carries (nullptr/false when the type has none).
struct FrameTime {
  bool known = false;
  uint64_t frame = 0;
  double t = 0;
};
inline FrameTime FrameTimeOf(const nrmc_camera_Image& m) { return {true, m.state.frame, m.state.t}; }
inline FrameTime FrameTimeOf(const nrmc_common_CameraState& m) { return {true, m.frame, m.t}; }
inline FrameTime FrameTimeOf(const nrmc_camera_GroundTruth& m) { return {true, m.frame, m.t}; }
inline FrameTime FrameTimeOf(const nrmc_vision_Features& m) { return {true, m.state.frame, m.state.t}; }
inline FrameTime FrameTimeOf(const nrmc_control_Prediction& m) { return {true, m.frame, m.t}; }
inline FrameTime FrameTimeOf(const nrmc_control_Twist& m) { return {true, m.frame, m.t}; }
template <typename T>
FrameTime FrameTimeOf(const T&) {
  return {};
}

}  // namespace nrmc::monitor
