// camera-sim: see camera_sim_node.h.
#include "camera_sim/camera_sim_node.h"
#include "config/config.h"

int main(int argc, char** argv) {
  using nrmc::config::CameraSimConfig;
  return nrmc::runtime::NodeMain<CameraSimConfig>(
      argc, argv, nrmc::camera_sim::Info(), &nrmc::config::ValidateCameraSim,
      [](const CameraSimConfig& config, const nrmc::runtime::Participant& participant) -> nrmc::Status {
        NRMC_ASSIGN_OR_RETURN(auto node, nrmc::camera_sim::CameraSimNode::Create(config, participant));
        return node->Run();
      });
}
