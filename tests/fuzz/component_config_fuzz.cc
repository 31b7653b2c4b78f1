// Each component's configuration file (`<component> --config FILE`), as its
// process loads and checks it (fuzz_component.h). The first byte picks the
// component (config::KnownComponents(), modulo their number); the rest is
// the file.
#include <cstddef>
#include <cstdint>
#include <string>

#include "config/config.h"
#include "fuzz_component.h"
#include "fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  static nrmc::fuzz::InputFile file;
  const auto& names = nrmc::config::KnownComponents();
  const std::string& name = names[data[0] % names.size()];
  (void)nrmc::fuzz::LoadComponentConfig(name, file.Write({reinterpret_cast<const char*>(data) + 1, size - 1}));
  return 0;
}
