// manifold-learner: features of the learning phase -> the appearance model.
//
// Collects the reference-view appearances (normalised with the calibrated
// camera matrix carried by each frame) of the LEARNING frames, learns the
// PCA subspace and the periodic manifold (core/appearance_model) when the
// learning phase ends, and publishes the model transient-local, so a
// predictor that starts (or restarts) later still gets it. Frames lost in
// transport (realtime) are filled by linear interpolation and counted.
// Progress is printed as "learning: n/N frames progress=p". Single-threaded.
#pragma once

#include <map>
#include <memory>
#include <optional>

#include "config.pb.h"
#include "core/appearance_model.h"
#include "runtime/loop.h"
#include "runtime/messages.h"
#include "runtime/node_main.h"
#include "runtime/status_reporter.h"
#include "runtime/types.h"

namespace nrmc::manifold_learner {

struct Ports {
  explicit Ports(const config::ManifoldLearnerConfig& c);
  runtime::Port features, model;
};
runtime::NodeInfo Info();

class ManifoldLearnerNode {
 public:
  static Result<std::unique_ptr<ManifoldLearnerNode>> Create(const config::ManifoldLearnerConfig& config,
                                                             const runtime::Participant& participant);
  Status Run();

 private:
  ManifoldLearnerNode(const config::ManifoldLearnerConfig& config, const runtime::Participant& participant);
  Status Init();
  Status OnFeatures();
  Status Learn();

  config::ManifoldLearnerConfig config_;
  const runtime::Participant& participant_;
  Ports ports_;
  runtime::Loop loop_;
  std::optional<runtime::StatusReporter> status_;
  runtime::Reader<nrmc_vision_Features> features_r_;
  runtime::Writer<nrmc_model_AppearanceModel> model_w_;
  int64_t learn_frames_ = 0;
  int points_ = -1;  // set by the first valid frame
  std::map<int64_t, Eigen::VectorXd> appearances_;  // by frame
  std::optional<Pose> reference_pose_;
  bool learned_ = false;
  int next_progress_decile_ = 1;
  std::optional<AppearanceModel> model_;
};

}  // namespace nrmc::manifold_learner
