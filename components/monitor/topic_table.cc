#include "monitor/topic_table.h"

namespace nrmc::monitor {

namespace topics = runtime::topics;

const std::vector<OurTopic>& OurTopics() {
  // periodic: camera-sim writes image, state and ground truth every frame;
  // the tracker, predictor and servo answer each with one sample.
  static const std::vector<OurTopic> table = [] {
    std::vector<OurTopic> t = {
        {topics::kImage, TopicType::kImage, true, false},
        {topics::kCameraState, TopicType::kCameraState, true, false},
        {topics::kGroundTruth, TopicType::kGroundTruth, true, false},
        {topics::kObjectModel, TopicType::kObjectModel, false, false},
        {topics::kFeatures, TopicType::kFeatures, true, false},
        {topics::kDesiredFeatures, TopicType::kFeatures, false, false},
        {topics::kModel, TopicType::kModel, false, false},
        {topics::kUpdateRequest, TopicType::kUpdateRequest, false, false},
        {topics::kUpdateReply, TopicType::kUpdateReply, false, false},
        {topics::kPrediction, TopicType::kPrediction, true, false},
        {topics::kTwist, TopicType::kTwist, true, false},
        {topics::kStatus, TopicType::kStatus, false, false},
    };
    for (OurTopic& o : t) {
      const runtime::TopicInfo* info = runtime::FindTopic(o.name);
      o.latched = info != nullptr && runtime::IsTransientLocal(info->lockstep);
    }
    return t;
  }();
  return table;
}

const OurTopic* FindOurTopic(std::string_view name) {
  for (const OurTopic& t : OurTopics())
    if (name == t.name) return &t;
  return nullptr;
}

std::string OurTopicNames() {
  std::string out;
  for (const OurTopic& t : OurTopics()) out += (out.empty() ? "" : ", ") + std::string(t.name);
  return out;
}

std::vector<const OurTopic*> PeriodicTopics() {
  std::vector<const OurTopic*> out;
  for (const OurTopic& t : OurTopics())
    if (t.periodic) out.push_back(&t);
  return out;
}

std::string TypeName(TopicType type) {
  return WithType(type, [](auto tag) -> std::string {
    using T = typename decltype(tag)::type;
    return runtime::TypeSupport<T>::descriptor()->m_typename;
  });
}

runtime::TapQos MonitorQos(const OurTopic& topic, bool latest) {
  runtime::TapQos q;
  if (latest && topic.latched) {
    q.reliable = true;
    q.transient_local = true;
    q.depth = 1;
  }
  return q;
}

}  // namespace nrmc::monitor
