// feature-tracker: see feature_tracker_node.h.
#include "feature_tracker/feature_tracker_node.h"

int main(int argc, char** argv) {
  return nrmc::runtime::ComponentMain<nrmc::feature_tracker::FeatureTrackerNode>(argc, argv);
}
