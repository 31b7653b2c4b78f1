// predictor: see predictor_node.h.
#include "config/config.h"
#include "predictor/predictor_node.h"

int main(int argc, char** argv) {
  using nrmc::config::PredictorConfig;
  return nrmc::runtime::NodeMain<PredictorConfig>(
      argc, argv, nrmc::predictor::Info(), &nrmc::config::ValidatePredictor,
      [](const PredictorConfig& config, const nrmc::runtime::Participant& participant) -> nrmc::Status {
        NRMC_ASSIGN_OR_RETURN(auto node, nrmc::predictor::PredictorNode::Create(config, participant));
        return node->Run();
      });
}
