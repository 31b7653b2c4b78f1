// DDS Security documents of the graph (docs/design.md, "Security"): the
// governance (one for the domain) and one permissions document per identity,
// plus the <Security> section of a process's Cyclone configuration. Pure
// text, no DDS, no OpenSSL: deploy/security-pki.sh signs what `nrmc-security
// xml` writes from these, and the grants come from the one topic table
// (runtime/topic_table.h) through the nrmc-security tool.
#pragma once

#include <string>
#include <vector>

namespace nrmc::security {

// `s` escaped for XML text and attribute values (& < > " ').
std::string XmlEscape(const std::string& s);

// The subject of an identity's certificate, in the form Cyclone parses in a
// permissions document's <subject_name> (every attribute, no spaces):
// "/C=EU/O=nrmc/CN=<identity>". deploy/security-pki.sh issues the same.
std::string SubjectName(const std::string& identity);

// The tools' identities (read-only: subscribe to every topic, publish none).
const std::vector<std::string>& ToolIdentities();

// What one identity may do, by topic name.
struct Grant {
  std::string identity;
  std::vector<std::string> publish;
  std::vector<std::string> subscribe;
};

// Validity of the permissions, "YYYY-MM-DDThh:mm:ss" UTC (Cyclone needs the time).
struct Validity {
  std::string not_before, not_after;
};
// [now - 1 day, now + days] in that form.
Validity ValidFor(double days);

// The governance: unauthenticated participants refused, join access control,
// discovery, liveliness and RTPS protection ENCRYPT, and for every topic
// read and write access control with data and metadata ENCRYPT, one rule
// per topic of `topics` (the table's names).
std::string GovernanceXml(const std::vector<std::string>& topics);
// The permissions of one grant, default DENY, domains 0..230 (the project's
// range), the default partition only (no <partitions>).
std::string PermissionsXml(const Grant& grant, const Validity& validity);

// The files of one identity in a credentials directory DIR (what
// deploy/security-pki.sh writes): DIR/identity_ca.pem,
// DIR/permissions_ca.pem, DIR/governance.p7s and DIR/<identity>.cert.pem,
// <identity>.key.pem, <identity>.permissions.p7s (one flat directory: a
// host's files keep their names when copied to it).
struct CredentialFiles {
  std::string identity;
  std::string identity_ca, permissions_ca, governance;
  std::string certificate, private_key, permissions;
};
CredentialFiles FilesFor(const std::string& dir, const std::string& identity);

// The <Security> element of a Cyclone configuration for these files
// (authentication, access control and cryptography plugins of the Debian
// package; file paths made absolute).
std::string SecurityXml(const CredentialFiles& files);
// `xml` (a whole <CycloneDDS> configuration with one <Domain>) with the
// <Security> element of `files` inserted before its </Domain>.
std::string WithSecurity(const std::string& xml, const CredentialFiles& files);

}  // namespace nrmc::security
