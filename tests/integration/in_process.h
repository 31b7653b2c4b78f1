// The in-process driver's summary for a compose file, and the "key": value
// lines of a summary, for the integration tests that compare the graph with
// it (graph_test, fault_test).
#pragma once

#include <sstream>
#include <string>
#include <vector>

#include "config/config.h"
#include "core/closed_loop.h"

namespace nrmc::itest {

// The in-process summary for a compose file.
inline Result<SimulationResult> InProcess(const std::string& compose_path) {
  NRMC_ASSIGN_OR_RETURN(const config::Compose compose, config::LoadCompose(compose_path));
  NRMC_ASSIGN_OR_RETURN(const SimulationConfig sim, config::ToSimulationConfig(compose));
  return RunSimulation(sim);
}

// The "key": value lines of a summary (trailing commas removed).
inline std::vector<std::string> KeyLines(const std::string& json) {
  std::vector<std::string> out;
  std::istringstream in(json);
  for (std::string line; std::getline(in, line);) {
    while (!line.empty() && (line.back() == ',' || line.back() == ' ')) line.pop_back();
    if (line.find("\":") != std::string::npos) out.push_back(line);
  }
  return out;
}

}  // namespace nrmc::itest
