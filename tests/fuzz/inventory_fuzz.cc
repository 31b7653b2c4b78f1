// Inventories (idl/inventory.proto) as nrmc-launch --inventory loads them
// (launcher::LoadInventory: the file read, parse, ranges, the inventory's
// rules), then what the launcher does with an accepted one: the placement of
// a compose file's components on its hosts and each host's Cyclone
// configuration.
#include <cstddef>
#include <cstdint>
#include <string>

#include "config/config.h"
#include "fuzz_input.h"
#include "launcher/cyclone_config.h"
#include "launcher/inventory.h"

namespace {

// Every component, some placed by name (the inventory may not have them).
const nrmc::config::Compose& TestCompose() {
  static const nrmc::config::Compose compose = [] {
    nrmc::config::Compose c;
    const char* hosts[] = {"", "local", "h1", "h2", ""};
    int i = 0;
    for (const std::string& name : nrmc::config::KnownComponents()) {
      nrmc::config::Component* component = c.add_component();
      component->set_name(name);
      if (*hosts[i] != '\0') component->set_host(hosts[i]);
      ++i;
    }
    return c;
  }();
  return compose;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static nrmc::fuzz::InputFile file;
  auto inventory = nrmc::launcher::LoadInventory(file.Write({reinterpret_cast<const char*>(data), size}));
  if (!inventory.ok()) return 0;
  (void)nrmc::launcher::PlaceComponents(*inventory, TestCompose(), "", "compose.pbtxt");
  (void)nrmc::launcher::DefaultHostIndex(*inventory);
  for (int i = 0; i < inventory->host_size(); ++i) {
    (void)nrmc::launcher::CycloneConfigXml(*inventory, i, 7);
    (void)nrmc::launcher::CycloneConfigFileName(inventory->host(i));
  }
  return 0;
}
