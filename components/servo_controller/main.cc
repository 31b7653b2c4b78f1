// servo-controller: see servo_controller_node.h.
#include "servo_controller/servo_controller_node.h"

int main(int argc, char** argv) {
  return nrmc::runtime::ComponentMain<nrmc::servo_controller::ServoControllerNode>(argc, argv);
}
