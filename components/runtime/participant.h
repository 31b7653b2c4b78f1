// The DDS domain and participant of a process.
//
// Unless CYCLONEDDS_URI is set, the domain is created with the project's
// loopback configuration (docs/design.md, "DDS configuration"): 127.0.0.1 only, multicast off,
// unicast discovery to 127.0.0.1, participant indices up to 60. The same
// XML is deploy/cyclonedds-loopback.xml (a test checks they agree), so
// ddsperf and tshark see the same configuration. A multi-host deploy
// generates per-host files and sets CYCLONEDDS_URI.
#pragma once

#include <cstdint>
#include <string>

#include "core/status.h"
#include "runtime/entity.h"

namespace nrmc::runtime {

// The embedded loopback configuration (Cyclone XML).
const std::string& LoopbackConfigXml();

// DDS Security for every participant this process creates from now on (the
// tools' --security DIR; docs/design.md, "Security"): the credentials of
// `identity` in directory `dir` are checked first (the bad file named) and
// their <Security> section joins the configuration, the embedded loopback
// one or CYCLONEDDS_URI's. Call before the first Participant::Create.
Status UseSecurity(const std::string& dir, const std::string& identity);

// Shared memory (iceoryx) for every participant this process creates from
// now on (nrmc-launch's --shared-memory hands it to the nodes, the tools take
// --shared-memory; docs/design.md, "Shared memory"): a <SharedMemory> section
// joins the configuration (the embedded loopback one or CYCLONEDDS_URI's).
// Only the image uses it (runtime::SharedMemoryTopic). Cyclone 0.10.2 blocks
// for ever in domain creation when no iceoryx RouDi runs on the machine, so
// Participant::Create first checks that one answers on its socket
// (kRouDiSocket) and fails with a message naming it, and a watchdog ends the
// process (exit 1, the message on stderr) if the creation still takes more
// than kSharedMemoryStartLimitS. Call before the first Participant::Create.
void UseSharedMemory();
bool SharedMemoryWanted();
// RouDi's socket in iceoryx 2.0 (IOX_UDS_SOCKET_PATH_PREFIX + "roudi").
inline constexpr const char* kRouDiSocket = "/tmp/roudi";
inline constexpr double kSharedMemoryStartLimitS = 10;
// OK when an iceoryx RouDi answers on kRouDiSocket; the error says what to do.
Status ProbeRouDi();
// The <SharedMemory> section UseSharedMemory adds.
const std::string& SharedMemoryXml();

// Largest domain id whose ports fit (7400 + 250 d + 10 + 2 * 60 <= 65535).
constexpr uint32_t kMaxDomainId = 230;

class Participant {
 public:
  // Creates the participant on `domain_id`, named `name` (entity name, seen by tools).
  // It advertises the discovery properties nrmc.component = `name` and
  // nrmc.host = NRMC_HOST, else gethostname() (runtime/builtin.h; nrmc-monitor).
  // Errors: domain id out of range, any failing dds_* call (named).
  static Result<Participant> Create(uint32_t domain_id, const std::string& name);

  dds_entity_t get() const { return participant_.get(); }
  uint32_t domain_id() const { return domain_id_; }
  const std::string& name() const { return name_; }

 private:
  Participant(Entity p, uint32_t domain, std::string name)
      : participant_(std::move(p)), domain_id_(domain), name_(std::move(name)) {}
  Entity participant_;
  uint32_t domain_id_ = 0;
  std::string name_;
};

}  // namespace nrmc::runtime
