#include "runtime/participant.h"

#include <errno.h>  // program_invocation_short_name
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <optional>
#include <set>
#include <thread>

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

bool& SharedMemoryOn() {
  static bool on = false;
  return on;
}

// Ends the process if the domain's creation has not returned within the
// limit: Cyclone waits for ever for a RouDi that does not answer
// (docs/design.md, "Shared memory").
class CreationWatchdog {
 public:
  CreationWatchdog() : thread_([this] {
      std::unique_lock<std::mutex> lock(mu_);
      if (cv_.wait_for(lock, std::chrono::duration<double>(kSharedMemoryStartLimitS), [this] { return done_; })) return;
      std::fprintf(stderr, "%s: failed: shared memory: the DDS domain was not created within %g s: the iceoryx RouDi "
                   "on %s does not answer (stopped? started by another user?)\n",
                   program_invocation_short_name, kSharedMemoryStartLimitS, kRouDiSocket);
      std::fflush(stderr);
      _exit(1);  // runtime::kExitFailed: the run cannot work
    }) {}
  ~CreationWatchdog() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      done_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  bool done_ = false;
  std::thread thread_;
};

// Creates the domain with the loopback configuration once per process and
// domain id (the domain entity lives until the process exits).
Status EnsureDomain(uint32_t domain_id) {
  const char* uri = std::getenv("CYCLONEDDS_URI");
  const bool user = uri != nullptr && *uri != '\0';
  const std::string extra = SecuritySection() + (SharedMemoryOn() ? SharedMemoryXml() : std::string());
  if (user && extra.empty()) return Status::Ok();  // the user's configuration
  static std::mutex mu;
  static std::set<uint32_t> created;
  std::lock_guard<std::mutex> lock(mu);
  if (created.count(domain_id)) return Status::Ok();
  if (SharedMemoryOn()) NRMC_RETURN_IF_ERROR(ProbeRouDi());
  std::optional<CreationWatchdog> watchdog;
  if (SharedMemoryOn()) watchdog.emplace();
  // With security or shared memory, the user's configuration and then a
  // fragment with the <Security> and <SharedMemory> sections (Cyclone merges a
  // comma-separated list in order).
  const std::string fragment = "<CycloneDDS><Domain id=\"any\">" + extra + "</Domain></CycloneDDS>";
  const std::string config = extra.empty() ? LoopbackConfigXml()
                             : user        ? std::string(uri) + "," + fragment
                                           : LoopbackConfigXml() + "," + fragment;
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

const std::string& SharedMemoryXml() {
  // LogLevel warn: iceoryx's own messages (a full pool, a lost RouDi) reach stderr.
  static const std::string xml =
      "<SharedMemory><Enable>true</Enable><LogLevel>warn</LogLevel></SharedMemory>";
  return xml;
}

void UseSharedMemory() { SharedMemoryOn() = true; }
bool SharedMemoryWanted() { return SharedMemoryOn(); }

Status ProbeRouDi() {
  const int fd = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return Status::Io(std::string("shared memory: socket: ") + std::strerror(errno));
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, kRouDiSocket, sizeof(addr.sun_path) - 1);
  const int rc = connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr));
  const int e = errno;
  close(fd);
  if (rc == 0) return Status::Ok();
  return Status::FailedPrecondition(std::string("shared memory: no iceoryx RouDi answers on ") + kRouDiSocket + " (" +
                                    std::strerror(e) +
                                    "): start iox-roudi first (nrmc-launch does, per host with shared_memory), or run "
                                    "without shared memory");
}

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
