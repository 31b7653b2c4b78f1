// Named QoS profiles: every topic of the graph uses one of these, so a
// topic's QoS is stated once (in the node's port list) and matched by name.
#pragma once

#include <memory>
#include <string>

#include <dds/dds.h>

namespace nrmc::runtime {

enum class QosProfile {
  kStream,          // reliable, keep-last `depth`: lockstep frames, features, predictions
  kStreamLatest,    // best-effort, keep-last `depth`: realtime images (the table's: 2; an older frame is worthless)
  kState,           // reliable, keep-last 1: latest state (camera state, ground truth)
  kLatched,         // reliable, transient-local, keep-last 1: the model (late joiners get it)
  kCommand,         // reliable, keep-last 1, deadline: the twist (a stale command stops the camera)
  kStatus,          // reliable, transient-local, keep-last 1, automatic liveliness: component status
};

struct QosParams {
  int depth = 16;                 // kStream history depth
  double deadline_s = 0;          // kCommand / kStream: > 0 sets a deadline
  double liveliness_lease_s = 3;  // kStatus
};

struct QosDeleter {
  void operator()(dds_qos_t* q) const { dds_delete_qos(q); }
};
using Qos = std::unique_ptr<dds_qos_t, QosDeleter>;

Qos MakeQos(QosProfile profile, const QosParams& params = {});
// The history depth MakeQos sets (`depth` for the streams, 1 for the others).
int HistoryDepth(QosProfile profile, const QosParams& params);
// Keeps an endpoint off shared memory (iceoryx) when the domain has it on:
// Cyclone 0.10.2 would otherwise put every endpoint of a keep-last QoS
// without a deadline on it, serialising variable-size types into chunks the
// memory pool is not sized for (docs/design.md, "Shared memory").
void KeepOffSharedMemory(dds_qos_t* qos);
const char* QosProfileName(QosProfile profile);
// A one-line description for docs and tools ("reliable, keep-last 1, transient-local").
std::string DescribeQos(QosProfile profile, const QosParams& params = {});

}  // namespace nrmc::runtime
