// nrmc-security: the DDS Security documents of the graph from the one topic
// table (docs/design.md, "Security"), and the check the launcher makes.
//
//   nrmc-security identities          the identities, one a line (components, then tools)
//   nrmc-security xml --out DIR [--days N | --not-after YYYY-MM-DDThh:mm:ss]
//                                     DIR/governance.xml and DIR/<identity>.permissions.xml,
//                                     unsigned (deploy/security-pki.sh signs them)
//   nrmc-security check DIR [IDENTITY...]
//                                     the credentials of each identity (all by default)
//
// Exit status: 0 done, 1 a check failed (the file is named), 2 bad arguments.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "config/config.h"
#include "runtime/exit_codes.h"
#include "runtime/topic_table.h"
#include "security/credentials.h"
#include "security/policy.h"

namespace {

namespace fs = std::filesystem;
using namespace nrmc;

constexpr const char* kUsage =
    "usage: nrmc-security identities\n"
    "       nrmc-security xml --out DIR [--days N | --not-after YYYY-MM-DDThh:mm:ss]\n"
    "       nrmc-security check DIR [IDENTITY...]\n"
    "Writes the governance and the permissions of every identity from the topic table (each component\n"
    "publishes what it writes and subscribes to what it reads; the tools monitor, recorder and bridge\n"
    "subscribe to every topic and publish none), or checks a credentials directory as nrmc-launch does.\n"
    "deploy/security-pki.sh makes the CAs, the certificates and the signatures.\n";

std::vector<std::string> Identities() {
  std::vector<std::string> all = config::KnownComponents();
  for (const std::string& t : security::ToolIdentities()) all.push_back(t);
  return all;
}

std::vector<security::Grant> Grants() {
  std::vector<security::Grant> grants;
  for (const std::string& c : config::KnownComponents()) {
    security::Grant g{c, {}, {}};
    for (const runtime::TopicInfo& t : runtime::KnownTopics()) {
      if (runtime::WrittenBy(t, c)) g.publish.push_back(t.name);
      if (runtime::ReadBy(t, c)) g.subscribe.push_back(t.name);
    }
    grants.push_back(std::move(g));
  }
  for (const std::string& tool : security::ToolIdentities()) {
    security::Grant g{tool, {}, {}};
    for (const runtime::TopicInfo& t : runtime::KnownTopics()) g.subscribe.push_back(t.name);
    grants.push_back(std::move(g));
  }
  return grants;
}

bool Write(const fs::path& path, const std::string& text) {
  std::error_code ec;
  fs::create_directories(path.parent_path(), ec);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  out.close();
  if (!out) std::fprintf(stderr, "nrmc-security: cannot write %s\n", path.c_str());
  return static_cast<bool>(out);
}

int Xml(const std::vector<std::string>& args) {
  std::string out;
  security::Validity validity = security::ValidFor(365);
  for (size_t i = 0; i < args.size(); ++i) {
    if (i + 1 >= args.size()) {
      std::fprintf(stderr, "nrmc-security: %s needs a value\n%s", args[i].c_str(), kUsage);
      return runtime::kExitUsage;
    }
    const std::string& v = args[++i];
    if (args[i - 1] == "--out") {
      out = v;
    } else if (args[i - 1] == "--days") {
      char* end = nullptr;
      const double days = std::strtod(v.c_str(), &end);
      if (v.empty() || *end != '\0' || !(days > 0 && days <= 36500)) {
        std::fprintf(stderr, "nrmc-security: --days %s: not a number of days in (0, 36500]\n", v.c_str());
        return runtime::kExitUsage;
      }
      validity = security::ValidFor(days);
    } else if (args[i - 1] == "--not-after") {
      validity.not_after = v;  // for tests of expired permissions: taken as given
    } else {
      std::fprintf(stderr, "nrmc-security: unknown option '%s'\n%s", args[i - 1].c_str(), kUsage);
      return runtime::kExitUsage;
    }
  }
  if (out.empty()) {
    std::fprintf(stderr, "nrmc-security: xml needs --out DIR\n%s", kUsage);
    return runtime::kExitUsage;
  }
  std::vector<std::string> topics;
  for (const runtime::TopicInfo& t : runtime::KnownTopics()) topics.push_back(t.name);
  if (!Write(fs::path(out) / "governance.xml", security::GovernanceXml(topics))) return runtime::kExitFailed;
  for (const security::Grant& g : Grants()) {
    if (!Write(fs::path(out) / (g.identity + ".permissions.xml"), security::PermissionsXml(g, validity)))
      return runtime::kExitFailed;
  }
  return runtime::kExitDone;
}

int Check(const std::vector<std::string>& args) {
  if (args.empty()) {
    std::fprintf(stderr, "nrmc-security: check needs a directory\n%s", kUsage);
    return runtime::kExitUsage;
  }
  std::vector<std::string> ids(args.begin() + 1, args.end());
  if (ids.empty()) ids = Identities();
  int code = runtime::kExitDone;
  for (const std::string& id : ids) {
    const Status s = security::CheckCredentials(security::FilesFor(args[0], id));
    std::printf("%s: %s\n", id.c_str(), s.ok() ? "ok" : s.message().c_str());
    if (!s.ok()) code = runtime::kExitFailed;
  }
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  const std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::fputs(kUsage, args.empty() ? stderr : stdout);
    return args.empty() ? runtime::kExitUsage : runtime::kExitDone;
  }
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  if (args[0] == "identities") {
    for (const std::string& id : Identities()) std::printf("%s\n", id.c_str());
    return runtime::kExitDone;
  }
  if (args[0] == "xml") return Xml(rest);
  if (args[0] == "check") return Check(rest);
  std::fprintf(stderr, "nrmc-security: unknown command '%s'\n%s", args[0].c_str(), kUsage);
  return runtime::kExitUsage;
}
