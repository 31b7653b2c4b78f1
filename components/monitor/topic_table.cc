#include "monitor/topic_table.h"

#include <cstdio>
#include <cstdlib>

namespace nrmc::monitor {


namespace {
constexpr TopicType kTypes[] = {TopicType::kImage,      TopicType::kCameraState,   TopicType::kGroundTruth,
                                TopicType::kObjectModel, TopicType::kFeatures,     TopicType::kModel,
                                TopicType::kUpdateRequest, TopicType::kUpdateReply, TopicType::kPrediction,
                                TopicType::kTwist,      TopicType::kStatus};

// The C type to dispatch on for a descriptor of the topic table.
TopicType TypeOf(const dds_topic_descriptor_t* descriptor) {
  for (TopicType type : kTypes)
    if (WithType(type, [](auto tag) { return runtime::TypeSupport<typename decltype(tag)::type>::descriptor(); }) ==
        descriptor)
      return type;
  std::fprintf(stderr, "nrmc-monitor: no C type for %s\n", descriptor->m_typename);
  std::abort();  // a type added to the table but not to TopicType: a build-time omission
}
}  // namespace

const std::vector<OurTopic>& OurTopics() {
  // Everything but the C type comes from the runtime's table.
  static const std::vector<OurTopic> table = [] {
    std::vector<OurTopic> t;
    for (const runtime::TopicInfo& info : runtime::KnownTopics())
      t.push_back({info.name, TypeOf(info.descriptor), info.periodic, runtime::IsTransientLocal(info.lockstep)});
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
