#include "runtime/qos.h"

#include <cstdio>

#include "runtime/participant.h"

namespace nrmc::runtime {

int HistoryDepth(QosProfile profile, const QosParams& params) {
  return profile == QosProfile::kStream || profile == QosProfile::kStreamLatest ? params.depth : 1;
}

Qos MakeQos(QosProfile profile, const QosParams& p) {
  Qos q(dds_create_qos());
  dds_qos_t* qos = q.get();
  const dds_duration_t max_block = DDS_SECS(1);
  switch (profile) {
    case QosProfile::kStream:
      dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, max_block);
      dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, p.depth);
      if (p.deadline_s > 0) dds_qset_deadline(qos, static_cast<dds_duration_t>(p.deadline_s * 1e9));
      break;
    case QosProfile::kStreamLatest:
      dds_qset_reliability(qos, DDS_RELIABILITY_BEST_EFFORT, 0);
      dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, p.depth);
      break;
    case QosProfile::kState:
      dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, max_block);
      dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 1);
      break;
    case QosProfile::kLatched:
      dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, max_block);
      dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 1);
      dds_qset_durability(qos, DDS_DURABILITY_TRANSIENT_LOCAL);
      break;
    case QosProfile::kCommand:
      dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, max_block);
      dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 1);
      if (p.deadline_s > 0) dds_qset_deadline(qos, static_cast<dds_duration_t>(p.deadline_s * 1e9));
      break;
    case QosProfile::kStatus:
      dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, max_block);
      dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 1);
      dds_qset_durability(qos, DDS_DURABILITY_TRANSIENT_LOCAL);
      dds_qset_liveliness(qos, DDS_LIVELINESS_AUTOMATIC, static_cast<dds_duration_t>(p.liveliness_lease_s * 1e9));
      break;
  }
  return q;
}

void KeepOffSharedMemory(dds_qos_t* qos) {
  // Cyclone 0.10.2 has no per-endpoint switch that survives dds_create_*
  // (the QoS's locator mask is dropped on merge); a deadline is a condition
  // it checks (dds_writer_support_shm, dds_reader_support_shm). Both ends
  // must be off: a remote endpoint that advertises no locator of its own is
  // given its participant's, iceoryx included, and an iceoryx reader then
  // drops what such a writer sends over the network. Writers (the QoS with
  // user_data: every writer carries its identity there, no reader does,
  // runtime/writer_identity.h) offer a year, readers request two: offered <=
  // requested, so the graph's endpoints match as before. A writer of a
  // process without shared memory (no deadline offered: infinite) does not
  // match such a reader. Without shared memory nothing changes.
  if (!SharedMemoryWanted()) return;
  void* user_data = nullptr;
  size_t size = 0;
  const bool writer = dds_qget_userdata(qos, &user_data, &size) && size > 0;
  dds_free(user_data);
  dds_duration_t deadline = DDS_INFINITY;
  if (!dds_qget_deadline(qos, &deadline) || deadline == DDS_INFINITY)
    dds_qset_deadline(qos, DDS_SECS((writer ? 1LL : 2LL) * 365 * 86400));
}

const char* QosProfileName(QosProfile profile) {
  switch (profile) {
    case QosProfile::kStream: return "stream";
    case QosProfile::kStreamLatest: return "stream-latest";
    case QosProfile::kState: return "state";
    case QosProfile::kLatched: return "latched";
    case QosProfile::kCommand: return "command";
    case QosProfile::kStatus: return "status";
  }
  return "?";
}

std::string DescribeQos(QosProfile profile, const QosParams& p) {
  char deadline[64] = "";
  if (p.deadline_s > 0) std::snprintf(deadline, sizeof(deadline), ", deadline %g s", p.deadline_s);
  switch (profile) {
    case QosProfile::kStream: return "reliable, keep-last " + std::to_string(p.depth) + deadline;
    case QosProfile::kStreamLatest: return "best-effort, keep-last " + std::to_string(p.depth);
    case QosProfile::kState: return "reliable, keep-last 1";
    case QosProfile::kLatched: return "reliable, transient-local, keep-last 1";
    case QosProfile::kCommand: return std::string("reliable, keep-last 1") + deadline;
    case QosProfile::kStatus: return "reliable, transient-local, keep-last 1, automatic liveliness";
  }
  return "?";
}

}  // namespace nrmc::runtime
