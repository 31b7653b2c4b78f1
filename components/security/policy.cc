// DDS Security documents (see policy.h).
#include "security/policy.h"

#include <ctime>
#include <filesystem>

#ifndef NRMC_DDS_SECURITY_DIR
#define NRMC_DDS_SECURITY_DIR "/usr/lib/x86_64-linux-gnu/libddsc0debian"
#endif

namespace nrmc::security {
namespace {

// The project's domain ids (runtime::kMaxDomainId).
constexpr const char* kDomains = "<domains><id_range><min>0</min><max>230</max></id_range></domains>";

std::string IsoTime(std::time_t t) {
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  return buf;
}

std::string Topics(const std::vector<std::string>& topics) {
  std::string out = "<topics>";
  for (const std::string& t : topics) out += "<topic>" + XmlEscape(t) + "</topic>";
  return out + "</topics>";
}

std::string Absolute(const std::string& path) {
  std::error_code ec;
  const std::filesystem::path p = std::filesystem::absolute(path, ec);
  return ec ? path : p.lexically_normal().string();
}

std::string Library(const char* name, const char* what) {
  return std::string("<Library path=\"") + NRMC_DDS_SECURITY_DIR + "/libdds_security_" + name +
         ".so\" initFunction=\"init_" + what + "\" finalizeFunction=\"finalize_" + what + "\"/>";
}

}  // namespace

std::string XmlEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '&') out += "&amp;";
    else if (c == '<') out += "&lt;";
    else if (c == '>') out += "&gt;";
    else if (c == '"') out += "&quot;";
    else if (c == '\'') out += "&apos;";
    else out += c;
  }
  return out;
}

std::string SubjectName(const std::string& identity) { return "/C=EU/O=nrmc/CN=" + identity; }

const std::vector<std::string>& ToolIdentities() {
  static const std::vector<std::string> tools = {"monitor", "recorder", "bridge"};
  return tools;
}

Validity ValidFor(double days) {
  const std::time_t now = std::time(nullptr);
  return {IsoTime(now - 86400), IsoTime(now + static_cast<std::time_t>(days * 86400))};
}

std::string GovernanceXml(const std::vector<std::string>& topics) {
  std::string x =
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      "<!-- nrmc governance, written by nrmc-security from the topic table (docs/design.md, \"Security\") -->\n"
      "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" "
      "xsi:noNamespaceSchemaLocation=\"http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd\">\n"
      "  <domain_access_rules>\n    <domain_rule>\n      " +
      std::string(kDomains) +
      "\n"
      "      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>\n"
      "      <enable_join_access_control>true</enable_join_access_control>\n"
      "      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>\n"
      "      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>\n"
      "      <rtps_protection_kind>ENCRYPT</rtps_protection_kind>\n"
      "      <topic_access_rules>\n";
  for (const std::string& t : topics) {
    x += "        <topic_rule>\n          <topic_expression>" + XmlEscape(t) +
         "</topic_expression>\n"
         "          <enable_discovery_protection>true</enable_discovery_protection>\n"
         "          <enable_liveliness_protection>true</enable_liveliness_protection>\n"
         "          <enable_read_access_control>true</enable_read_access_control>\n"
         "          <enable_write_access_control>true</enable_write_access_control>\n"
         "          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>\n"
         "          <data_protection_kind>ENCRYPT</data_protection_kind>\n"
         "        </topic_rule>\n";
  }
  return x + "      </topic_access_rules>\n    </domain_rule>\n  </domain_access_rules>\n</dds>\n";
}

std::string PermissionsXml(const Grant& g, const Validity& v) {
  std::string x =
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      "<!-- nrmc permissions of " +
      XmlEscape(g.identity) +
      ", written by nrmc-security from the topic table (docs/design.md, \"Security\") -->\n"
      "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" "
      "xsi:noNamespaceSchemaLocation=\"http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd\">\n"
      "  <permissions>\n    <grant name=\"" +
      XmlEscape(g.identity) + "\">\n      <subject_name>" + XmlEscape(SubjectName(g.identity)) +
      "</subject_name>\n      <validity><not_before>" + v.not_before + "</not_before><not_after>" + v.not_after +
      "</not_after></validity>\n      <allow_rule>\n        " + kDomains + "\n";
  if (!g.publish.empty()) x += "        <publish>" + Topics(g.publish) + "</publish>\n";
  if (!g.subscribe.empty()) x += "        <subscribe>" + Topics(g.subscribe) + "</subscribe>\n";
  return x + "      </allow_rule>\n      <default>DENY</default>\n    </grant>\n  </permissions>\n</dds>\n";
}

CredentialFiles FilesFor(const std::string& dir, const std::string& identity) {
  const std::filesystem::path d(dir);
  return {identity,
          (d / "identity_ca.pem").string(),
          (d / "permissions_ca.pem").string(),
          (d / "governance.p7s").string(),
          (d / (identity + ".cert.pem")).string(),
          (d / (identity + ".key.pem")).string(),
          (d / (identity + ".permissions.p7s")).string()};
}

std::string SecurityXml(const CredentialFiles& f) {
  auto file = [](const char* tag, const std::string& path) {
    return std::string("<") + tag + ">file:" + XmlEscape(Absolute(path)) + "</" + tag + ">";
  };
  return "<Security><Authentication>" + Library("auth", "authentication") + file("IdentityCA", f.identity_ca) +
         file("IdentityCertificate", f.certificate) + file("PrivateKey", f.private_key) +
         "</Authentication><AccessControl>" + Library("ac", "access_control") +
         file("PermissionsCA", f.permissions_ca) + file("Governance", f.governance) +
         file("Permissions", f.permissions) + "</AccessControl><Cryptographic>" + Library("crypto", "crypto") +
         "</Cryptographic></Security>";
}

std::string WithSecurity(const std::string& xml, const CredentialFiles& files) {
  const size_t at = xml.rfind("</Domain>");
  if (at == std::string::npos) return xml;
  return xml.substr(0, at) + SecurityXml(files) + xml.substr(at);
}

}  // namespace nrmc::security
