// manifold-learner: see manifold_learner_node.h.
#include "config/config.h"
#include "manifold_learner/manifold_learner_node.h"

int main(int argc, char** argv) {
  using nrmc::config::ManifoldLearnerConfig;
  return nrmc::runtime::NodeMain<ManifoldLearnerConfig>(
      argc, argv, nrmc::manifold_learner::Info(), &nrmc::config::ValidateManifoldLearner,
      [](const ManifoldLearnerConfig& config, const nrmc::runtime::Participant& participant) -> nrmc::Status {
        NRMC_ASSIGN_OR_RETURN(auto node, nrmc::manifold_learner::ManifoldLearnerNode::Create(config, participant));
        return node->Run();
      });
}
