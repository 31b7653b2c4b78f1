// manifold-learner: see manifold_learner_node.h.
#include "manifold_learner/manifold_learner_node.h"

int main(int argc, char** argv) {
  return nrmc::runtime::ComponentMain<nrmc::manifold_learner::ManifoldLearnerNode>(argc, argv);
}
