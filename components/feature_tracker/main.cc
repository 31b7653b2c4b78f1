// feature-tracker: see feature_tracker_node.h.
#include "config/config.h"
#include "feature_tracker/feature_tracker_node.h"

int main(int argc, char** argv) {
  using nrmc::config::FeatureTrackerConfig;
  return nrmc::runtime::NodeMain<FeatureTrackerConfig>(
      argc, argv, nrmc::feature_tracker::Info(), &nrmc::config::ValidateFeatureTracker,
      [](const FeatureTrackerConfig& config, const nrmc::runtime::Participant& participant) -> nrmc::Status {
        NRMC_ASSIGN_OR_RETURN(auto node, nrmc::feature_tracker::FeatureTrackerNode::Create(config, participant));
        return node->Run();
      });
}
