// camera-sim: see camera_sim_node.h.
#include "camera_sim/camera_sim_node.h"

int main(int argc, char** argv) {
  return nrmc::runtime::ComponentMain<nrmc::camera_sim::CameraSimNode>(argc, argv);
}
