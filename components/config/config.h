// Loading and validating configuration files (protobuf text format).
//
// Every rejection names the file, the line and the field: a syntax error, an
// unknown field or a value of the wrong type comes from the text parser
// ("file:line:column: ..."); a value outside the [(range)] declared in the
// schema (idl/options.proto) and cross-field rules ("file:line: field
// run.settle_seconds: ...") from the validator. Nothing is clamped silently.
// Thread-compatible (no shared state).
#pragma once

#include <string>
#include <vector>

#include <google/protobuf/message.h>

#include "compose.pb.h"
#include "config.pb.h"
#include "core/closed_loop.h"
#include "core/model_update.h"
#include "core/update_trigger.h"
#include "core/status.h"

namespace nrmc::config {

// Parses `text` (named `source` in messages) into `message` and checks the
// declared ranges. `message` is only modified on success.
Status ParseTextConfig(const std::string& text, const std::string& source, google::protobuf::Message* message);
// Reads a configuration file's text. Errors, naming the path: unreadable,
// not a regular file (a FIFO, a device: never a hang), over 1 MiB.
Result<std::string> ReadConfigFile(const std::string& path);
// Reads and parses a file. Errors: as ReadConfigFile, and as ParseTextConfig.
Status LoadTextConfig(const std::string& path, google::protobuf::Message* message);
// The load-time field checks for a message built or edited in code: declared
// ranges, finite doubles, no *_UNSPECIFIED enum value (messages name `source`, no line).
Status CheckFields(const google::protobuf::Message& message, const std::string& source);

// Loads a compose file and checks it as a whole: known and unique component
// names, camera-sim present, no `run` inside a component section, a valid
// motion kind, and the cross-field rules of the run (via
// ValidateSimulationConfig), each error with file:line.
Result<Compose> LoadCompose(const std::string& path);
Result<Compose> ParseCompose(const std::string& text, const std::string& source);

// What a valid compose file may get wrong without being invalid, one line
// each (the launcher prints them as "launcher: warning: ..." and runs it
// anyway): the motion carries a point out of the true camera's image (or
// behind it) at the reference pose while learning, so the tracker will lose
// it and the run fail ("camera_sim.motion: point 1 leaves the image at t =
// 0.42 s (u = 702.3 px, width 640) seen from the reference pose; ...").
// Expects a compose that ParseCompose accepted.
std::vector<std::string> ComposeWarnings(const Compose& compose);

// The component names a compose file may use.
const std::vector<std::string>& KnownComponents();

// The text configuration of one component of a compose file: its section
// with the compose's `run` copied in, ready for `<component> --config`.
// Errors: unknown component.
Result<std::string> ComponentConfigText(const Compose& compose, const std::string& component);

// Each executable's config with the cross-field rules that concern it checked
// (source names the file in messages).
Status ValidateCameraSim(const CameraSimConfig& c, const std::string& source);
Status ValidateVideoSource(const VideoSourceConfig& c, const std::string& source);
// video-source: a video file or camera in place of camera-sim, accepted in a
// compose file's component list besides KnownComponents() (docs/design.md, "Real video in").
inline constexpr char kVideoSource[] = "video-source";
// The component that drives the run and ends it when it exits: camera-sim, or video-source.
std::string RunSource(const Compose& compose);
Status ValidateFeatureTracker(const FeatureTrackerConfig& c, const std::string& source);
Status ValidateManifoldLearner(const ManifoldLearnerConfig& c, const std::string& source);
Status ValidatePredictor(const PredictorConfig& c, const std::string& source);
Status ValidateServoController(const ServoControllerConfig& c, const std::string& source);

// Conversions to the core library's structs (defaults as in the schema).
// Core types are spelled ::nrmc::X where a schema message has the same name.
::nrmc::ObjectConfig ToCore(const ObjectConfig& c);
::nrmc::MotionConfig ToCore(const MotionConfig& c);
::nrmc::Intrinsics ToCore(const CameraModel& c);
::nrmc::Pose ToCore(const PoseConfig& c);  // T_cw = [exp(rotation_rad) | translation_m]
::nrmc::RenderOptions ToCore(const RenderConfig& c, const CameraModel& camera);
::nrmc::DetectOptions ToCore(const DetectConfig& c);
::nrmc::TrackerOptions ToCore(const TrackingConfig& c);
::nrmc::LkOptions ToCore(const LkConfig& c, int max_lost_frames);
::nrmc::LearnOptions ToCore(const PcaConfig& pca, const ManifoldConfig& manifold);
::nrmc::PhaseTrackerOptions ToCore(const PhaseTrackerConfig& c);
::nrmc::ControlOptions ToCore(const ControlConfig& c);
::nrmc::DepthConfig ToCore(const DepthConfig& c);
::nrmc::ControlMode ToCore(ControlMode mode);
::nrmc::UpdateTriggerOptions ToCore(const UpdateTriggerConfig& c);
// The update's options: forgetting, prior, min_periods from `c`; the rank rule
// and the manifold options from the learner's pca and manifold sections.
::nrmc::ModelUpdateOptions ToCore(const ModelUpdateConfig& c, const PcaConfig& pca, const ManifoldConfig& manifold);

// The in-process driver's configuration for the same run as a compose file:
// the reference the distributed graph must reproduce. Errors: a *_UNSPECIFIED
// control mode or depth source (no core equivalent).
Result<::nrmc::SimulationConfig> ToSimulationConfig(const Compose& compose);
// A node's run in core types: its own section and `run` as a compose file
// with every other section at its defaults, through the same mapping, so the
// node builds its stage with the in-process driver's options
// (core/stages/run_config.h: TrackerOptionsFor, ...).
Result<::nrmc::SimulationConfig> ToSimulationConfig(const CameraSimConfig& c);
Result<::nrmc::SimulationConfig> ToSimulationConfig(const FeatureTrackerConfig& c);
Result<::nrmc::SimulationConfig> ToSimulationConfig(const ManifoldLearnerConfig& c);
Result<::nrmc::SimulationConfig> ToSimulationConfig(const PredictorConfig& c);
Result<::nrmc::SimulationConfig> ToSimulationConfig(const ServoControllerConfig& c);

}  // namespace nrmc::config
