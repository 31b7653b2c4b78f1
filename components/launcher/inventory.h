// Inventory: the hosts a process graph is deployed on (idl/inventory.proto),
// loaded and validated once, and the placement of a compose file's
// components on them.
//
// Every rejection names the file, the line and the field, as the
// configuration loader does (config/config.h): the text parser's syntax,
// unknown-field and type errors and the declared ranges come from
// config::ParseTextConfig; the inventory's own rules ("inv.pbtxt:7: field
// host[1].address: duplicate address 10.0.0.2 (first on line 3)") from here.
// A placement error names the compose file's line ("oscillatory.pbtxt:24:
// field component[3].host: unknown host 'h9' (inventory hosts: h1, h2)").
//
// Placement of a component: the compose file's Component.host when set; else
// the inventory host whose `component` list names it; else default_host; else
// the first host. `host: "local"` (the compose schema's default, spelled out)
// means the default host unless the inventory has a host named "local".
//
// Thread-compatible (no shared state).
#pragma once

#include <map>
#include <string>

#include "compose.pb.h"
#include "core/status.h"
#include "inventory.pb.h"

namespace nrmc::launcher {

// Parses and validates an inventory text (`source` names it in messages).
Result<deploy::Inventory> ParseInventory(const std::string& text, const std::string& source);
// Reads and parses a file. Errors: unreadable file, and as ParseInventory.
Result<deploy::Inventory> LoadInventory(const std::string& path);

// The host of every component of `compose` (enabled or not): component name →
// index into inventory.host(). `compose_text` is the compose file's text
// (named `compose_source`), used only to locate errors; it may be empty.
// Errors: a Component.host that names no inventory host.
Result<std::map<std::string, int>> PlaceComponents(const deploy::Inventory& inventory, const config::Compose& compose,
                                                   const std::string& compose_text, const std::string& compose_source);

// The index of the host components go to when nothing else places them.
int DefaultHostIndex(const deploy::Inventory& inventory);

// A host started directly on this machine (neither ssh nor netns).
inline bool IsLocalHost(const deploy::Host& host) { return host.ssh().empty() && host.netns().empty(); }

// True for a strict dotted-quad IPv4 address ("10.0.0.2"; no leading zeros).
bool IsIpv4Address(const std::string& text);

}  // namespace nrmc::launcher
