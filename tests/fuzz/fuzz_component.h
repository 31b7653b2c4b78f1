// A component's configuration file as its process loads it (runtime/node_main.h:
// config::LoadTextConfig, then the node's validator), then what the node's
// Create does with it: the run in core types (config::ToSimulationConfig) and
// its stage's options (core/stages/run_config.h).
#pragma once

#include <string>

#include "config/config.h"
#include "core/stages/run_config.h"
#include "core/status.h"

namespace nrmc::fuzz {

template <typename Config>
Status LoadComponentConfigAs(const std::string& path, Status (*validate)(const Config&, const std::string&)) {
  Config c;
  NRMC_RETURN_IF_ERROR(config::LoadTextConfig(path, &c));
  NRMC_RETURN_IF_ERROR(validate(c, path));
  NRMC_ASSIGN_OR_RETURN(SimulationConfig sim, config::ToSimulationConfig(c));
  (void)ValidateSimulationConfig(sim);  // the in-process driver's check (not a node's)
  (void)WorldOptionsFor(sim);
  (void)TrackerOptionsFor(sim);
  (void)LearnerOptionsFor(sim);
  (void)PredictorOptionsFor(sim);
  (void)ServoOptionsFor(sim);
  return Status::Ok();
}

// `name` is one of config::KnownComponents().
inline Status LoadComponentConfig(const std::string& name, const std::string& path) {
  if (name == "camera-sim") return LoadComponentConfigAs<config::CameraSimConfig>(path, config::ValidateCameraSim);
  if (name == "feature-tracker")
    return LoadComponentConfigAs<config::FeatureTrackerConfig>(path, config::ValidateFeatureTracker);
  if (name == "manifold-learner")
    return LoadComponentConfigAs<config::ManifoldLearnerConfig>(path, config::ValidateManifoldLearner);
  if (name == "predictor") return LoadComponentConfigAs<config::PredictorConfig>(path, config::ValidatePredictor);
  if (name == "servo-controller")
    return LoadComponentConfigAs<config::ServoControllerConfig>(path, config::ValidateServoController);
  return Status::InvalidArgument("unknown component " + name);
}

}  // namespace nrmc::fuzz
