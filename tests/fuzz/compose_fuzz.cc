// Compose files (idl/compose.proto) as nrmc-launch loads them: the file read
// (config::ReadConfigFile), parse, ranges and cross-field rules
// (LoadCompose, ValidateSimulationConfig), then what the launcher does with
// an accepted one: the warnings, each component's configuration text parsed
// again as that process would (its loader and validator), the in-process
// driver's configuration.
#include <cstddef>
#include <cstdint>
#include <string>

#include "config/config.h"
#include "fuzz_component.h"
#include "fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static nrmc::fuzz::InputFile file;
  const std::string& path = file.Write({reinterpret_cast<const char*>(data), size});
  auto compose = nrmc::config::LoadCompose(path);
  if (!compose.ok()) return 0;
  (void)nrmc::config::ComposeWarnings(*compose);
  (void)nrmc::config::ToSimulationConfig(*compose);
  for (const std::string& name : nrmc::config::KnownComponents()) {
    auto text = nrmc::config::ComponentConfigText(*compose, name);
    if (!text.ok()) continue;
    // What the launcher hands a process must load there.
    if (!nrmc::fuzz::LoadComponentConfig(name, file.Write(*text)).ok()) __builtin_trap();
  }
  return 0;
}
