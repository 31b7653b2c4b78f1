// Inventory loading, validation and placement (see inventory.h).
//
// The text is parsed twice: once by config::ParseTextConfig (syntax, unknown
// fields, types, declared ranges, each error with file:line), then once more
// with a ParseInfoTree to locate the fields the rules below reject (the
// second parse cannot fail once the first succeeded).
#include "launcher/inventory.h"

#include <arpa/inet.h>
#include <google/protobuf/text_format.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <vector>

#include "config/config.h"

namespace nrmc::launcher {
namespace {

namespace pb = google::protobuf;
using ParseInfoTree = pb::TextFormat::ParseInfoTree;
using deploy::Host;
using deploy::Inventory;

// The 0-based line of `field` (element `index` of a repeated field, else -1)
// inside `tree`, or -1.
int LineOf(const ParseInfoTree* tree, const pb::Descriptor* d, const std::string& field, int index) {
  if (tree == nullptr) return -1;
  const pb::FieldDescriptor* f = d->FindFieldByName(field);
  if (f == nullptr) return -1;
  // A repeated field is located by an element (its first when none is named).
  return tree->GetLocation(f, f->is_repeated() ? std::max(index, 0) : -1).line;
}

// The location of a message element of a repeated field (host[i], component[i]).
const ParseInfoTree* Nested(const ParseInfoTree* tree, const pb::Descriptor* d, const std::string& field, int index) {
  if (tree == nullptr) return nullptr;
  const pb::FieldDescriptor* f = d->FindFieldByName(field);
  return f == nullptr ? nullptr : tree->GetTreeForNested(f, index);
}

// Builds "source:line: field <path>: <what>" errors for one file.
class Errors {
 public:
  Errors(std::string source, const ParseInfoTree* tree) : source_(std::move(source)), tree_(tree) {}

  // An error on a top-level field of the inventory.
  Status Top(const std::string& field, const std::string& what) const {
    return Make(LineOf(tree_, Inventory::descriptor(), field, -1), field, what);
  }
  // An error on field `field` of host[i] (element `index` if repeated); the
  // host's own line when the field is not in the file.
  Status OnHost(int i, const std::string& field, const std::string& what, int index = -1) const {
    return Make(HostLine(i, field, index),
                "host[" + std::to_string(i) + "]" + (field.empty() ? "" : "." + field) +
                    (index >= 0 ? "[" + std::to_string(index) + "]" : ""),
                what);
  }
  // The 1-based line of host[i].field for "(first on line N)" notes, or 0.
  int HostLine1(int i, const std::string& field, int index = -1) const { return HostLine(i, field, index) + 1; }

 private:
  int HostLine(int i, const std::string& field, int index) const {
    const int host_line = LineOf(tree_, Inventory::descriptor(), "host", i);
    if (field.empty()) return host_line;
    const int l = LineOf(Nested(tree_, Inventory::descriptor(), "host", i), Host::descriptor(), field, index);
    return l >= 0 ? l : host_line;
  }
  Status Make(int line0, const std::string& path, const std::string& what) const {
    const std::string where = line0 >= 0 ? source_ + ":" + std::to_string(line0 + 1) : source_;
    return Status::InvalidArgument(where + ": field " + path + ": " + what);
  }

  std::string source_;
  const ParseInfoTree* tree_;
};

std::string FirstLineNote(int line1) { return line1 > 0 ? " (first on line " + std::to_string(line1) + ")" : ""; }

// [A-Za-z0-9][A-Za-z0-9_.-]*: safe in file names, log prefixes and shells.
bool IsName(const std::string& s, size_t max_size) {
  if (s.empty() || s.size() > max_size || !std::isalnum(static_cast<unsigned char>(s[0]))) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.' || c == '-';
  });
}

// An absolute path without characters a remote shell or scp would interpret.
bool IsSafeAbsolutePath(const std::string& s) {
  if (s.empty() || s[0] != '/') return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.' || c == '-' || c == '/' || c == '+';
  });
}

// "[user@]host": no spaces, no leading '-' (an ssh option), one '@' at most.
bool IsSshTarget(const std::string& s) {
  const size_t at = s.find('@');
  if (at != std::string::npos && s.find('@', at + 1) != std::string::npos) return false;
  const std::string user = at == std::string::npos ? "" : s.substr(0, at);
  const std::string host = at == std::string::npos ? s : s.substr(at + 1);
  if (at != std::string::npos && !IsName(user, 64)) return false;
  return IsName(host, 253);
}

uint32_t AddressValue(const std::string& text) {
  in_addr a{};
  inet_pton(AF_INET, text.c_str(), &a);
  return ntohl(a.s_addr);
}

bool IsLoopback(const std::string& address) { return (AddressValue(address) >> 24) == 127; }

// Why `address` cannot be a host's unicast address, or "".
std::string AddressProblem(const std::string& address) {
  if (!IsIpv4Address(address)) return "'" + address + "' is not an IPv4 address (dotted quad, e.g. 10.213.0.11)";
  const uint32_t v = AddressValue(address);
  if ((v >> 24) == 0) return address + " is not a host address (0.0.0.0/8)";
  if ((v >> 28) == 0xE) return address + " is a multicast address (the deployment is unicast only)";
  if ((v >> 28) == 0xF) return address + " is a reserved or broadcast address";
  return "";
}

Status CheckHost(const Inventory& inv, int i, const Errors& err) {
  const Host& h = inv.host(i);
  if (!h.has_name()) return err.OnHost(i, "", "missing name");
  if (!IsName(h.name(), 64))
    return err.OnHost(i, "name", "'" + h.name() + "' is not a host name ([A-Za-z0-9][A-Za-z0-9_.-]*, at most 64)");
  if (!h.has_address()) return err.OnHost(i, "", "host '" + h.name() + "' has no address");
  if (const std::string why = AddressProblem(h.address()); !why.empty()) return err.OnHost(i, "address", why);
  if (!h.has_interface()) return err.OnHost(i, "", "host '" + h.name() + "' has no interface (e.g. eth0)");
  if (!IsName(h.interface(), 15))
    return err.OnHost(i, "interface", "'" + h.interface() + "' is not an interface name (at most 15 characters)");
  if (h.has_ssh() && h.has_netns())
    return err.OnHost(i, "netns", "host '" + h.name() + "' sets both ssh and netns (choose one)");
  if (h.has_ssh() && !IsSshTarget(h.ssh()))
    return err.OnHost(i, "ssh", "'" + h.ssh() + "' is not an ssh target ([user@]host)");
  if (h.has_netns() && !IsName(h.netns(), 64))
    return err.OnHost(i, "netns", "'" + h.netns() + "' is not a namespace name ([A-Za-z0-9][A-Za-z0-9_.-]*)");
  if (h.has_ssh()) {
    if (!h.has_bin_dir())
      return err.OnHost(i, "", "ssh host '" + h.name() + "' needs bin_dir (the directory of the executables there)");
    if (!IsSafeAbsolutePath(h.bin_dir()))
      return err.OnHost(i, "bin_dir", "'" + h.bin_dir() + "' is not an absolute path of [A-Za-z0-9_.+/-]");
    if (h.has_work_dir() && !IsSafeAbsolutePath(h.work_dir()))
      return err.OnHost(i, "work_dir", "'" + h.work_dir() + "' is not an absolute path of [A-Za-z0-9_.+/-]");
  } else {
    if (h.has_bin_dir() && (h.bin_dir().empty() || h.bin_dir()[0] != '/'))
      return err.OnHost(i, "bin_dir", "'" + h.bin_dir() + "' is not an absolute path");
    if (h.has_work_dir())
      return err.OnHost(i, "work_dir", "work_dir is for ssh hosts (local and netns hosts use the output directory)");
  }
  return Status::Ok();
}

// "2.5 s".
std::string Seconds(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g s", s);
  return buf;
}

Status CheckInventory(const Inventory& inv, const Errors& err) {
  if (inv.host_size() == 0) return err.Top("host", "no host (an inventory needs host { name address interface })");
  if (!(inv.spdp_interval_s() < inv.lease_duration_s())) {
    return err.Top("spdp_interval_s", "must be shorter than lease_duration_s (" + Seconds(inv.lease_duration_s()) +
                                          "): a participant must announce itself within its lease");
  }
  for (int i = 0; i < inv.host_size(); ++i) {
    NRMC_RETURN_IF_ERROR(CheckHost(inv, i, err));
    for (int j = 0; j < i; ++j) {
      if (inv.host(j).name() == inv.host(i).name())
        return err.OnHost(i, "name",
                          "duplicate host '" + inv.host(i).name() + "'" + FirstLineNote(err.HostLine1(j, "name")));
      if (inv.host(j).address() == inv.host(i).address())
        return err.OnHost(i, "address",
                          "duplicate address " + inv.host(i).address() + " (also host '" + inv.host(j).name() + "')" +
                              FirstLineNote(err.HostLine1(j, "address")));
      if (!inv.host(i).netns().empty() && inv.host(j).netns() == inv.host(i).netns())
        return err.OnHost(i, "netns",
                          "namespace '" + inv.host(i).netns() + "' is also host '" + inv.host(j).name() + "'");
    }
    if (IsLoopback(inv.host(i).address()) != IsLoopback(inv.host(0).address()))
      return err.OnHost(i, "address",
                        "mixes loopback and other addresses (" + inv.host(0).address() + ", " + inv.host(i).address() +
                            "): a loopback peer is not reachable from another host");
  }
  // Components listed on hosts: known, and on one host only.
  const auto& known = config::KnownComponents();
  std::map<std::string, std::pair<int, int>> listed;  // component → (host, index)
  for (int i = 0; i < inv.host_size(); ++i) {
    for (int k = 0; k < inv.host(i).component_size(); ++k) {
      const std::string& c = inv.host(i).component(k);
      if (std::find(known.begin(), known.end(), c) == known.end()) {
        std::string names;
        for (const auto& n : known) names += (names.empty() ? "" : ", ") + n;
        return err.OnHost(i, "component", "unknown component '" + c + "' (known: " + names + ")", k);
      }
      const auto [it, inserted] = listed.emplace(c, std::make_pair(i, k));
      if (!inserted)
        return err.OnHost(i, "component",
                          "component '" + c + "' is already placed on host '" + inv.host(it->second.first).name() +
                              "'" + FirstLineNote(err.HostLine1(it->second.first, "component", it->second.second)),
                          k);
    }
  }
  if (inv.has_default_host()) {
    const bool found = std::any_of(inv.host().begin(), inv.host().end(),
                                   [&](const Host& h) { return h.name() == inv.default_host(); });
    if (!found) return err.Top("default_host", "names no host: '" + inv.default_host() + "'");
  }
  return Status::Ok();
}

Result<std::string> ReadText(const std::string& path) { return config::ReadConfigFile(path); }

}  // namespace

bool IsIpv4Address(const std::string& text) {
  // inet_pton(AF_INET) accepts exactly the dotted quad with parts 0..255
  // (no shorthand like "10.1", no octal, no leading zeros in glibc).
  if (text.empty() || text.size() > 15) return false;
  if (std::count(text.begin(), text.end(), '.') != 3) return false;
  in_addr a{};
  return inet_pton(AF_INET, text.c_str(), &a) == 1;
}

Result<deploy::Inventory> ParseInventory(const std::string& text, const std::string& source) {
  Inventory inv;
  NRMC_RETURN_IF_ERROR(config::ParseTextConfig(text, source, &inv));
  Inventory located;
  ParseInfoTree tree;
  pb::TextFormat::Parser parser;
  parser.WriteLocationsTo(&tree);
  const bool parsed = parser.ParseFromString(text, &located);  // cannot fail: the first parse succeeded
  NRMC_RETURN_IF_ERROR(CheckInventory(inv, Errors(source, parsed ? &tree : nullptr)));
  return inv;
}

Result<deploy::Inventory> LoadInventory(const std::string& path) {
  NRMC_ASSIGN_OR_RETURN(const std::string text, ReadText(path));
  return ParseInventory(text, path);
}

int DefaultHostIndex(const deploy::Inventory& inventory) {
  for (int i = 0; i < inventory.host_size(); ++i) {
    if (inventory.host(i).name() == inventory.default_host()) return i;
  }
  return 0;
}

Result<std::map<std::string, int>> PlaceComponents(const deploy::Inventory& inventory, const config::Compose& compose,
                                                   const std::string& compose_text, const std::string& compose_source) {
  config::Compose located;
  ParseInfoTree tree;
  const ParseInfoTree* located_tree = nullptr;
  if (!compose_text.empty()) {
    pb::TextFormat::Parser parser;
    parser.WriteLocationsTo(&tree);
    if (parser.ParseFromString(compose_text, &located)) located_tree = &tree;
  }
  auto find = [&](const std::string& name) {
    for (int i = 0; i < inventory.host_size(); ++i) {
      if (inventory.host(i).name() == name) return i;
    }
    return -1;
  };
  std::map<std::string, int> listed;
  for (int i = 0; i < inventory.host_size(); ++i) {
    for (const std::string& c : inventory.host(i).component()) listed[c] = i;
  }
  std::map<std::string, int> placement;
  for (int k = 0; k < compose.component_size(); ++k) {
    const config::Component& c = compose.component(k);
    int host = -1;
    if (c.has_host() && !(c.host() == "local" && find("local") < 0)) {
      host = find(c.host());
      if (host < 0) {
        std::string names;
        for (const Host& h : inventory.host()) names += (names.empty() ? "" : ", ") + h.name();
        const pb::Descriptor* d = config::Compose::descriptor();
        int line = LineOf(Nested(located_tree, d, "component", k), config::Component::descriptor(), "host", -1);
        if (line < 0) line = LineOf(located_tree, d, "component", k);
        const std::string where = line >= 0 ? compose_source + ":" + std::to_string(line + 1) : compose_source;
        return Status::InvalidArgument(where + ": field component[" + std::to_string(k) + "].host: unknown host '" +
                                       c.host() + "' for " + c.name() + " (inventory hosts: " + names + ")");
      }
    } else if (const auto it = listed.find(c.name()); it != listed.end()) {
      host = it->second;
    } else {
      host = DefaultHostIndex(inventory);
    }
    placement[c.name()] = host;
  }
  return placement;
}

}  // namespace nrmc::launcher
