#include "runtime/participant.h"

#include <errno.h>  // program_invocation_short_name
#include <unistd.h>

#include <cstdlib>
#include <mutex>
#include <set>

// ddsi_xqos_add_property_if_unset: the one call that sets a property's
// "propagate" flag. dds_qset_prop leaves it false, and Cyclone sends only
// propagated properties in discovery: other processes would not see them.
#include <dds/ddsi/ddsi_xqos.h>

#include "runtime/builtin.h"
#include "runtime/dds_error.h"
#include "runtime/qos.h"
#include "security/credentials.h"

namespace nrmc::runtime {

const std::string& LoopbackConfigXml() {
  static const std::string xml =
      "<CycloneDDS><Domain id=\"any\">"
      "<General><Interfaces><NetworkInterface address=\"127.0.0.1\"/></Interfaces>"
      "<AllowMulticast>false</AllowMulticast></General>"
      "<Discovery><ParticipantIndex>auto</ParticipantIndex>"
      "<MaxAutoParticipantIndex>60</MaxAutoParticipantIndex>"
      "<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery>"
      "</Domain></CycloneDDS>";
  return xml;
}

namespace {

// The <Security> section set by UseSecurity (empty: none).
std::string& SecuritySection() {
  static std::string* xml = new std::string;
  return *xml;
}

// Creates the domain with the loopback configuration once per process and
// domain id (the domain entity lives until the process exits).
Status EnsureDomain(uint32_t domain_id) {
  const char* uri = std::getenv("CYCLONEDDS_URI");
  const bool user = uri != nullptr && *uri != '\0';
  if (user && SecuritySection().empty()) return Status::Ok();  // the user's configuration
  static std::mutex mu;
  static std::set<uint32_t> created;
  std::lock_guard<std::mutex> lock(mu);
  if (created.count(domain_id)) return Status::Ok();
  // With security, the user's configuration and then a fragment with the
  // <Security> section (Cyclone merges a comma-separated list in order).
  const std::string secured = "<CycloneDDS><Domain id=\"any\">" + SecuritySection() + "</Domain></CycloneDDS>";
  const std::string config = SecuritySection().empty() ? LoopbackConfigXml()
                             : user                    ? std::string(uri) + "," + secured
                                                       : LoopbackConfigXml() + "," + secured;
  const dds_entity_t d = dds_create_domain(domain_id, config.c_str());
  if (d < 0 && d != DDS_RETCODE_PRECONDITION_NOT_MET) return DdsCheck(d, "dds_create_domain");
  created.insert(domain_id);
  return Status::Ok();
}

// Properties every participant advertises in discovery, for tools (nrmc-monitor):
// nrmc.component and nrmc.host (runtime/builtin.h). Cyclone adds __Hostname,
// __Pid and __ProcessName itself only when the application sets no property,
// so they are set here as well, with the same values.
void AddDiscoveryProperties(dds_qos_t* qos, const std::string& component) {
  char host[256] = "";
  if (gethostname(host, sizeof(host) - 1) != 0) host[0] = '\0';
  ddsi_xqos_add_property_if_unset(qos, true, kPropertyComponent, component.c_str());
  ddsi_xqos_add_property_if_unset(qos, true, kPropertyHost, ChooseHostName(std::getenv("NRMC_HOST"), host).c_str());
  ddsi_xqos_add_property_if_unset(qos, true, kPropertyCycloneProcessName, program_invocation_short_name);
  ddsi_xqos_add_property_if_unset(qos, true, kPropertyCyclonePid, std::to_string(getpid()).c_str());
  if (host[0] != '\0') ddsi_xqos_add_property_if_unset(qos, true, kPropertyCycloneHostname, host);
}

}  // namespace

Status UseSecurity(const std::string& dir, const std::string& identity) {
  const security::CredentialFiles files = security::FilesFor(dir, identity);
  NRMC_RETURN_IF_ERROR(security::CheckCredentials(files));
  SecuritySection() = security::SecurityXml(files);
  return Status::Ok();
}

Result<Participant> Participant::Create(uint32_t domain_id, const std::string& name) {
  if (domain_id > kMaxDomainId)
    return Status::InvalidArgument("domain id " + std::to_string(domain_id) + " is out of range [0, " +
                                   std::to_string(kMaxDomainId) + "]");
  NRMC_RETURN_IF_ERROR(EnsureDomain(domain_id));
  Qos qos(dds_create_qos());
  dds_qset_entity_name(qos.get(), name.c_str());
  AddDiscoveryProperties(qos.get(), name);
  const dds_entity_t p = dds_create_participant(domain_id, qos.get(), nullptr);
  if (p < 0) return DdsCheck(p, "dds_create_participant");
  // Cyclone's threads must be gone before exit() runs OpenSSL's cleanup
  // (registered when the credentials were checked or the security plugins
  // loaded, so earlier than this, and atexit runs last-in first-out): a domain
  // created above outlives every participant, and its threads (gc, handshakes)
  // used the freed crypto locks at exit (SIGSEGV in nrmc-monitor, found by
  // tests/security). Deleting everything at exit stops them first.
  static const bool registered = std::atexit([] { (void)dds_delete(DDS_CYCLONEDDS_HANDLE); }) == 0;
  (void)registered;
  return Participant(Entity(p), domain_id, name);
}

}  // namespace nrmc::runtime
