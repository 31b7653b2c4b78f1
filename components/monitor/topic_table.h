// The topics of the graph (runtime/types.h's runtime::topics) as nrmc-monitor
// knows them: the IDL type of each, whether it is periodic (one sample per
// frame: rate and deadline make sense), latched (transient-local: a tool
// reads the last sample, not only new ones) and whether its samples carry
// the Stamps record (capture-to-now latency). WithType() calls a function
// with the C type of a topic, so a subcommand is written once for all types.
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "runtime/builtin.h"
#include "runtime/raw_topic.h"
#include "runtime/types.h"

namespace nrmc::monitor {

enum class TopicType {
  kImage,
  kCameraState,
  kGroundTruth,
  kObjectModel,
  kFeatures,
  kModel,
  kUpdateRequest,
  kUpdateReply,
  kPrediction,
  kTwist,
  kStatus,
};

// What the monitor adds to runtime::KnownTopics() (runtime/topic_table.h, the
// one table of names, IDL types, QoS and periodicity): the C type to dispatch
// on, found by the table's descriptor. `periodic` and `latched` are the
// table's (latched: transient-local writers).
struct OurTopic {
  const char* name;
  TopicType type;
  bool periodic;  // one sample per frame
  bool latched;   // the writers are transient-local (runtime::IsTransientLocal of the lockstep port)
};

// Every topic of runtime::topics, in pipeline order.
const std::vector<OurTopic>& OurTopics();
// The entry for `name`, or nullptr.
const OurTopic* FindOurTopic(std::string_view name);
// "nrmc/camera/image, nrmc/camera/state, ..." (for error messages).
std::string OurTopicNames();
// The periodic topics (the default of `latency`).
std::vector<const OurTopic*> PeriodicTopics();
// The IDL type name as discovery shows it ("nrmc::camera::Image").
std::string TypeName(TopicType type);

// The reader QoS nrmc-monitor uses on `topic`: best-effort, volatile,
// keep-last 64 (served by every writer, whatever its profile: a reader
// asking for more than the writer offers gets nothing). With `latest`, a
// latched topic is read reliable transient-local, so its last sample is
// shown at once (echo).
runtime::TapQos MonitorQos(const OurTopic& topic, bool latest);

template <typename T>
struct TypeTag {
  using type = T;
};

// Calls f(TypeTag<T>{}) with the C type of `type`; returns what f returns.
template <typename F>
decltype(auto) WithType(TopicType type, F&& f) {
  switch (type) {
    case TopicType::kImage: return f(TypeTag<nrmc_camera_Image>{});
    case TopicType::kCameraState: return f(TypeTag<nrmc_common_CameraState>{});
    case TopicType::kGroundTruth: return f(TypeTag<nrmc_camera_GroundTruth>{});
    case TopicType::kObjectModel: return f(TypeTag<nrmc_camera_ObjectModel>{});
    case TopicType::kFeatures: return f(TypeTag<nrmc_vision_Features>{});
    case TopicType::kModel: return f(TypeTag<nrmc_model_AppearanceModel>{});
    case TopicType::kUpdateRequest: return f(TypeTag<nrmc_model_UpdateRequest>{});
    case TopicType::kUpdateReply: return f(TypeTag<nrmc_model_UpdateReply>{});
    case TopicType::kPrediction: return f(TypeTag<nrmc_control_Prediction>{});
    case TopicType::kTwist: return f(TypeTag<nrmc_control_Twist>{});
    case TopicType::kStatus: break;
  }
  return f(TypeTag<nrmc_system_ComponentStatus>{});
}

}  // namespace nrmc::monitor
