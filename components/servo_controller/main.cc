// servo-controller: see servo_controller_node.h.
#include "config/config.h"
#include "servo_controller/servo_controller_node.h"

int main(int argc, char** argv) {
  using nrmc::config::ServoControllerConfig;
  return nrmc::runtime::NodeMain<ServoControllerConfig>(
      argc, argv, nrmc::servo_controller::Info(), &nrmc::config::ValidateServoController,
      [](const ServoControllerConfig& config, const nrmc::runtime::Participant& participant) -> nrmc::Status {
        NRMC_ASSIGN_OR_RETURN(auto node, nrmc::servo_controller::ServoControllerNode::Create(config, participant));
        return node->Run();
      });
}
