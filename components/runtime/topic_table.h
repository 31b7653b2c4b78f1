// The topic table: every topic of the graph with its IDL type, the QoS its
// writers (and the nodes' readers) use under each clock, who writes it and
// whether it is periodic. It is the one place these are stated: the nodes
// create their endpoints from it (PortFor, MakeWriter, MakeReader), every
// --help prints it, nrmc-monitor and nrmc-record read it, and docs/design.md
// ("Topics") shows it. Nothing here is typed twice (docs/design.md, "Topics").
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include <dds/dds.h>

#include "core/status.h"
#include "runtime/endpoint.h"
#include "runtime/qos.h"

namespace nrmc::runtime {

namespace topics {
inline constexpr const char* kImage = "nrmc/camera/image";
inline constexpr const char* kCameraState = "nrmc/camera/state";
inline constexpr const char* kGroundTruth = "nrmc/camera/ground_truth";
inline constexpr const char* kObjectModel = "nrmc/camera/object_model";
inline constexpr const char* kFeatures = "nrmc/vision/features";
inline constexpr const char* kDesiredFeatures = "nrmc/vision/desired_features";  // s_d: the first cancelling frame
inline constexpr const char* kModel = "nrmc/model/appearance";
inline constexpr const char* kUpdateRequest = "nrmc/model/update_request";  // predictor -> manifold-learner
inline constexpr const char* kUpdateReply = "nrmc/model/update_reply";      // manifold-learner -> predictor
inline constexpr const char* kPrediction = "nrmc/control/prediction";
inline constexpr const char* kTwist = "nrmc/control/twist";
inline constexpr const char* kStatus = "nrmc/system/status";
}  // namespace topics

// One topic of the graph.
struct TopicInfo {
  const char* name;                          // e.g. "nrmc/camera/image"
  const dds_topic_descriptor_t* descriptor;  // idlc's; descriptor->m_typename is the type name
  Port lockstep;                             // the port in a lockstep run
  Port realtime;                             // ... in a realtime run (differs for the image and the twist)
  const char* written_by;                    // the only writer the nodes' readers admit (runtime/writer_identity.h)
  // The components that read it, ", "-separated (each one's --help lists it
  // "in"); tools read every topic. The security permissions grant exactly
  // these (docs/design.md, "Security").
  const char* read_by;
  bool periodic;                             // one sample per frame (rates and deadlines make sense)
  // The IDL type name as discovery shows it ("nrmc::camera::Image").
  const char* type_name() const { return descriptor->m_typename; }
};

// Every topic of runtime::topics, in pipeline order (the recording's default).
const std::vector<TopicInfo>& KnownTopics();
// The entry for `name`, or nullptr.
const TopicInfo* FindTopic(std::string_view name);
// "nrmc/camera/image, nrmc/camera/state, ..." (for error messages).
std::string KnownTopicNames();
// Whether `component` ("camera-sim", ...) writes / reads `topic` by the table
// ("every component" writes the status).
bool WrittenBy(const TopicInfo& topic, std::string_view component);
bool ReadBy(const TopicInfo& topic, std::string_view component);

// The clock-dependent choices of a run (config Run: clock, stale_twist_s).
struct RunQos {
  bool realtime = false;
  double stale_twist_s = 0.05;  // realtime: the twist's deadline
  double rate_hz = 100;         // the frame rate (runtime/frame_order.h)
};
// The port of `topic` in such a run: the table's, with a realtime deadline
// set to the run's stale_twist_s. Unknown topics are a programming error
// (the names are runtime::topics'): reported as an error.
Result<Port> PortFor(std::string_view topic, const RunQos& run);
// "reliable, keep-last 4" or "lockstep: ...; realtime: ..." where they differ.
std::string DescribeTopicQos(const TopicInfo& topic);

// A profile by its QosProfileName ("stream", "latched", ...). Error: unknown name.
Result<QosProfile> QosProfileFromName(std::string_view name);
// Whether writers of `port` are reliable / transient-local (as MakeQos makes them).
bool IsReliable(const Port& port);
bool IsTransientLocal(const Port& port);

// Typed endpoints on a table topic; errors: unknown topic, or a C type that
// is not the table's type for it (naming both), or the dds_* call's.
template <typename T>
Status CheckTopicType(std::string_view topic) {
  const TopicInfo* t = FindTopic(topic);
  if (t == nullptr) return Status::InvalidArgument("unknown topic " + std::string(topic));
  if (t->descriptor != TypeSupport<T>::descriptor())
    return Status::InvalidArgument("topic " + std::string(topic) + " carries " + t->type_name() + ", not " +
                                   TypeSupport<T>::descriptor()->m_typename);
  return Status::Ok();
}
template <typename T>
Result<Writer<T>> MakeWriter(const Participant& p, std::string_view topic, const RunQos& run) {
  NRMC_RETURN_IF_ERROR(CheckTopicType<T>(topic));
  NRMC_ASSIGN_OR_RETURN(Port port, PortFor(topic, run));
  return Writer<T>::Create(p, port);
}
// Makes `reader` take samples only from its topic's table writer
// (runtime/writer_identity.h), when its topic is a table topic.
template <typename T>
void AdmitTableWriter(Reader<T>* reader) {
  if (const TopicInfo* t = FindTopic(reader->topic()))
    reader->AdmitOnly(std::make_shared<WriterAdmission>(t->name, t->written_by));
}
// The QoS of a node's reader of `port`: the port's, except that a reliable
// keep-last-1 topic (command, latched, status) keeps the last
// kNodeReaderDepth samples: the history is filled before the writer's
// identity is checked, so a burst of refused samples must not push the
// table writer's sample out before it is taken (docs/design.md, "Writer
// identity"). History is not a matching policy.
inline constexpr int kNodeReaderDepth = 16;
Qos NodeReaderQos(const Port& port);
// A node's reader: it admits only the topic's table writer (AdmitTableWriter).
template <typename T>
Result<Reader<T>> MakeReader(const Participant& p, std::string_view topic, const RunQos& run) {
  NRMC_RETURN_IF_ERROR(CheckTopicType<T>(topic));
  NRMC_ASSIGN_OR_RETURN(Port port, PortFor(topic, run));
  NRMC_ASSIGN_OR_RETURN(Reader<T> reader, Reader<T>::Create(p, port.topic, NodeReaderQos(port)));
  AdmitTableWriter(&reader);
  return reader;
}

}  // namespace nrmc::runtime
