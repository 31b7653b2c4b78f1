// A manifold-learner's stage with version 1 learned, as the node has it when
// update requests come: the node's options (a default configuration through
// config::ToSimulationConfig and LearnerOptionsFor), the learning frames of
// the default motion seen from the reference pose. Shared by the update
// request harness and the seed generator.
#pragma once

#include <cstdint>
#include <cstdlib>
#include <memory>

#include "config/config.h"
#include "core/camera.h"
#include "core/motion.h"
#include "core/stages/learner_stage.h"
#include "core/stages/run_config.h"
#include "storage/model_store.h"

namespace nrmc::fuzz {

struct LearnedRun {
  SimulationConfig sim;
  std::unique_ptr<MotionModel> motion;
  std::unique_ptr<LearnerStage> stage;

  // Learning frame k's features (reference pose, default camera).
  FeatureFrame Frame(int64_t k) const {
    FeatureFrame f;
    f.camera.frame = static_cast<uint64_t>(k);
    f.camera.t = static_cast<double>(k) / sim.frame_rate_hz;
    f.camera.phase = RunPhase::kLearning;
    f.camera.intrinsics = sim.camera;
    const Eigen::Matrix3Xd pc = ToCamera(sim.reference_pose, motion->Points(f.camera.t));
    f.camera.depth = pc.row(2).transpose();
    f.px = NormalizedToPixels(f.camera.intrinsics, *ProjectNormalized(pc));
    f.measured.assign(f.px.cols(), true);
    return f;
  }
};

// A version as the learner's StoreAndPublish hands it to the model store
// (manifold_learner_node.cc).
inline StoredModel Stored(const ModelVersion& v, double dt) {
  return StoredModel{.version = v.version,
                     .created_unix_ns = 1700000000000000000,
                     .origin = v.origin,
                     .learned_frames = v.learned_frames,
                     .dt = dt,
                     .model = v.model,
                     .reference_pose = v.reference_pose,
                     .pca = v.pca.state(),
                     .pca_options = v.pca.options()};
}

inline LearnedRun Learn() {
  LearnedRun run;
  auto sim = config::ToSimulationConfig(config::ManifoldLearnerConfig{});
  if (!sim.ok()) std::abort();
  run.sim = *sim;
  auto motion = MakeMotion(run.sim.motion, run.sim.object);
  if (!motion.ok()) std::abort();
  run.motion = std::move(motion).value();
  run.stage = std::make_unique<LearnerStage>(LearnerOptionsFor(run.sim));
  for (int64_t k = 0; k < run.stage->learn_frames(); ++k)
    if (!run.stage->Add(run.Frame(k)).ok()) std::abort();
  if (!run.stage->Learn([](const ModelVersion&) { return Status::Ok(); }).ok()) std::abort();
  return run;
}

}  // namespace nrmc::fuzz
