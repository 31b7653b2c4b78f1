// predictor: see predictor_node.h.
#include "predictor/predictor_node.h"

int main(int argc, char** argv) {
  return nrmc::runtime::ComponentMain<nrmc::predictor::PredictorNode>(argc, argv);
}
