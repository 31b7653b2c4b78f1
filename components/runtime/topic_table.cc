#include "runtime/topic_table.h"

#include <algorithm>

#include "runtime/types.h"

namespace nrmc::runtime {
namespace {

template <typename T>
const dds_topic_descriptor_t* Desc() {
  return TypeSupport<T>::descriptor();
}

// Lockstep and realtime differ only where the clock decides: the image (in
// realtime best-effort, keep-last 2: a frame that comes while the tracker is
// still taking or working on the one before is kept, so one late tick or one
// late wake-up costs no frame; anything older is worthless) and the
// twist (realtime: a deadline, the stale-command watchdog; PortFor sets it
// to the run's stale_twist_s). Readers use the writers' ports.
std::vector<TopicInfo> MakeTopics() {
  const Port image_lockstep{topics::kImage, QosProfile::kStream, QosParams{16}};
  const Port image_realtime{topics::kImage, QosProfile::kStreamLatest, QosParams{2}};
  const Port state{topics::kCameraState, QosProfile::kState};
  const Port truth{topics::kGroundTruth, QosProfile::kStream, QosParams{64}};
  const Port object{topics::kObjectModel, QosProfile::kLatched};
  const Port features{topics::kFeatures, QosProfile::kStream, QosParams{256}};
  const Port desired{topics::kDesiredFeatures, QosProfile::kLatched};
  const Port model{topics::kModel, QosProfile::kLatched};
  // The update service: reliable, volatile, keep-last 8 each way.
  const Port request{topics::kUpdateRequest, QosProfile::kStream, QosParams{8}};
  const Port reply{topics::kUpdateReply, QosProfile::kStream, QosParams{8}};
  const Port prediction{topics::kPrediction, QosProfile::kStream, QosParams{64}};
  const Port twist_lockstep{topics::kTwist, QosProfile::kCommand};
  QosParams stale;
  stale.deadline_s = RunQos().stale_twist_s;  // its default; PortFor sets the run's
  const Port twist_realtime{topics::kTwist, QosProfile::kCommand, stale};
  const Port status{topics::kStatus, QosProfile::kStatus};
  return {
      {topics::kImage, Desc<nrmc_camera_Image>(), image_lockstep, image_realtime, "camera-sim", "feature-tracker", true},
      {topics::kCameraState, Desc<nrmc_common_CameraState>(), state, state, "camera-sim", "", true},
      {topics::kGroundTruth, Desc<nrmc_camera_GroundTruth>(), truth, truth, "camera-sim", "servo-controller", true},
      {topics::kObjectModel, Desc<nrmc_camera_ObjectModel>(), object, object, "camera-sim", "feature-tracker", false},
      {topics::kFeatures, Desc<nrmc_vision_Features>(), features, features, "feature-tracker",
       "manifold-learner, predictor, servo-controller", true},
      {topics::kDesiredFeatures, Desc<nrmc_vision_Features>(), desired, desired, "feature-tracker",
       "servo-controller, camera-sim", false},
      {topics::kModel, Desc<nrmc_model_AppearanceModel>(), model, model, "manifold-learner", "predictor, camera-sim", false},
      {topics::kUpdateRequest, Desc<nrmc_model_UpdateRequest>(), request, request, "predictor", "manifold-learner", false},
      {topics::kUpdateReply, Desc<nrmc_model_UpdateReply>(), reply, reply, "manifold-learner", "predictor", false},
      {topics::kPrediction, Desc<nrmc_control_Prediction>(), prediction, prediction, "predictor",
       "servo-controller, camera-sim", true},
      {topics::kTwist, Desc<nrmc_control_Twist>(), twist_lockstep, twist_realtime, "servo-controller", "camera-sim", true},
      {topics::kStatus, Desc<nrmc_system_ComponentStatus>(), status, status, "every component", "camera-sim", false},
  };
}

}  // namespace

ServicePorts UpdateServicePorts() {
  return {FindTopic(topics::kUpdateRequest)->lockstep, FindTopic(topics::kUpdateReply)->lockstep};
}

// The image is the one fixed-size type of the table, written through loans
// (docs/design.md, "Shared memory"); the image hop benchmark's topics
// (tests/bench/image_hop.cc, "nrmc/bench/...") carry the same type.
bool SharedMemoryTopic(std::string_view topic) {
  return topic == topics::kImage || topic.rfind("nrmc/bench/", 0) == 0;
}

const std::vector<TopicInfo>& KnownTopics() {
  static const std::vector<TopicInfo>* table = new std::vector<TopicInfo>(MakeTopics());
  return *table;
}

const TopicInfo* FindTopic(std::string_view name) {
  for (const TopicInfo& t : KnownTopics())
    if (name == t.name) return &t;
  return nullptr;
}

std::string KnownTopicNames() {
  std::string out;
  for (const TopicInfo& t : KnownTopics()) out += (out.empty() ? "" : ", ") + std::string(t.name);
  return out;
}

namespace {
bool InList(std::string_view list, std::string_view name) {
  for (size_t at = 0; at <= list.size();) {
    const size_t comma = std::min(list.find(", ", at), list.size());
    if (list.substr(at, comma - at) == name) return true;
    at = comma + 2;
  }
  return false;
}
}  // namespace

bool WrittenBy(const TopicInfo& t, std::string_view component) {
  return std::string_view(t.written_by) == "every component" || InList(t.written_by, component);
}
bool ReadBy(const TopicInfo& t, std::string_view component) { return InList(t.read_by, component); }

Result<Port> PortFor(std::string_view topic, const RunQos& run) {
  const TopicInfo* t = FindTopic(topic);
  if (t == nullptr) return Status::InvalidArgument("unknown topic " + std::string(topic));
  Port p = run.realtime ? t->realtime : t->lockstep;
  if (run.realtime && p.params.deadline_s > 0) p.params.deadline_s = run.stale_twist_s;
  return p;
}

std::string DescribeTopicQos(const TopicInfo& t) {
  const std::string lockstep = DescribeQos(t.lockstep.qos, t.lockstep.params);
  std::string realtime = DescribeQos(t.realtime.qos, t.realtime.params);
  if (t.realtime.params.deadline_s > 0) {
    QosParams p = t.realtime.params;
    p.deadline_s = 0;
    realtime = DescribeQos(t.realtime.qos, p) + ", deadline = run.stale_twist_s";
  }
  return lockstep == realtime ? lockstep : "lockstep: " + lockstep + "; realtime: " + realtime;
}

Result<QosProfile> QosProfileFromName(std::string_view name) {
  for (QosProfile p : {QosProfile::kStream, QosProfile::kStreamLatest, QosProfile::kState, QosProfile::kLatched,
                       QosProfile::kCommand, QosProfile::kStatus})
    if (name == QosProfileName(p)) return p;
  return Status::InvalidArgument("unknown QoS profile \"" + std::string(name) + "\"");
}

Qos NodeReaderQos(const Port& port) {
  Qos qos = MakeQos(port.qos, port.params);
  if (port.qos == QosProfile::kCommand || port.qos == QosProfile::kLatched || port.qos == QosProfile::kStatus ||
      port.qos == QosProfile::kState)
    dds_qset_history(qos.get(), DDS_HISTORY_KEEP_LAST, kNodeReaderDepth);
  return qos;
}

bool IsReliable(const Port& p) { return p.qos != QosProfile::kStreamLatest; }
bool IsTransientLocal(const Port& p) { return p.qos == QosProfile::kLatched || p.qos == QosProfile::kStatus; }

}  // namespace nrmc::runtime
