// DDS Security of a launched run (see security_setup.h).
#include "launcher/security_setup.h"

#include <unistd.h>

#include <filesystem>

#include "security/credentials.h"

#ifndef NRMC_SOURCE_DIR
#define NRMC_SOURCE_DIR ""
#endif

namespace nrmc::launcher {
namespace fs = std::filesystem;

bool SecurityWanted(bool flag, const std::string& flag_dir, const config::Compose& compose,
                    const deploy::Inventory* inventory) {
  return flag || !flag_dir.empty() || compose.security() || !compose.security_dir().empty() ||
         (inventory != nullptr && inventory->security());
}

const deploy::Inventory& LoopbackInventory() {
  static const deploy::Inventory* inventory = [] {
    auto* inv = new deploy::Inventory;
    inv->set_name("loopback");
    deploy::Host* h = inv->add_host();
    h->set_name("local");
    h->set_address("127.0.0.1");
    h->set_interface("lo");
    return inv;
  }();
  return *inventory;
}

namespace {
// The first executable of `candidates`; error names them all.
Result<std::string> FirstExecutable(const std::vector<fs::path>& candidates, const std::string& what) {
  std::string tried;
  for (const fs::path& c : candidates) {
    const fs::path p = c.lexically_normal();
    std::error_code ec;
    if (!c.empty() && fs::is_regular_file(p, ec) && access(p.c_str(), X_OK) == 0) return fs::absolute(p, ec).string();
    tried += (tried.empty() ? "" : ", ") + p.string();
  }
  return Status::NotFound("security: no " + what + " (tried " + tried + ")");
}
}  // namespace

Result<std::vector<std::string>> GenerateCredentialsArgv(const std::string& bin_dir, const std::string& dir) {
  const fs::path bin(bin_dir);
  const std::string source = NRMC_SOURCE_DIR;
  NRMC_ASSIGN_OR_RETURN(
      const std::string script,
      FirstExecutable({bin / "security-pki.sh", source.empty() ? fs::path() : fs::path(source) / "deploy/security-pki.sh"},
                      "deploy/security-pki.sh"));
  NRMC_ASSIGN_OR_RETURN(const std::string tool,
                        FirstExecutable({bin / "nrmc-security", bin / ".." / "security" / "nrmc-security"},
                                        "nrmc-security"));
  return std::vector<std::string>{"/bin/bash", script, dir, "--tool", tool};
}

Status CheckRunCredentials(const std::string& dir, const std::vector<std::string>& identities) {
  for (const std::string& id : identities) {
    if (Status s = security::CheckCredentials(security::FilesFor(dir, id)); !s.ok())
      return Status::FailedPrecondition("credentials of " + id + ": " + s.message());
  }
  return Status::Ok();
}

std::string SecuredConfigFileName(const std::string& host, const std::string& identity) {
  return "cyclonedds-" + host + "-" + identity + ".xml";
}

std::vector<std::string> CredentialFileList(const security::CredentialFiles& f) {
  return {f.identity_ca, f.permissions_ca, f.governance, f.certificate, f.private_key, f.permissions};
}

}  // namespace nrmc::launcher
