// Writer identity (docs/design.md, "Writer identity"): every writer of the
// project carries the component it speaks for in its user_data QoS
// ("nrmc:component=servo-controller;pid=1234;host=h"), and every reader a
// component opens from the topic table (MakeReader, Component::In) takes a
// sample only when its writer (sample info publication_handle ->
// dds_get_matched_publication_data -> user_data) names the topic's table
// writer (TopicInfo.written_by; the status topic: any component of the
// table). A refused sample is counted, and each new refused writer is named
// once (GUID, host, what it claimed).
//
// Without DDS Security this is a safety check against stray or second
// publishers (a test tool left running, a second graph on the domain, a
// replay into a live run), not authentication: anyone can put any user_data
// on a writer.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <unordered_map>

#include <dds/dds.h>

namespace nrmc::runtime {

// TopicInfo.written_by of a topic every component writes (the status topic).
inline constexpr const char* kEveryComponent = "every component";

// The user_data of a writer speaking for `component`:
// "nrmc:component=<component>;pid=<pid>;host=<NRMC_HOST or hostname>".
std::string WriterIdentity(const std::string& component);
// Sets WriterIdentity(component) as the user_data of a writer's QoS.
void SetWriterIdentity(dds_qos_t* qos, const std::string& component);
// The component a writer's user_data names, or "" when it is not an nrmc identity.
std::string IdentityComponent(std::string_view user_data);
// Whether a writer naming `component` may write a topic whose table writer is
// `allowed` (a component, or kEveryComponent: any writer of the topic table).
bool WriterAllowed(std::string_view allowed, std::string_view component);

// The admission check of one reader. Not thread-safe (one per reader, on its loop).
class WriterAdmission {
 public:
  // `topic` for messages; `allowed` is the topic's TopicInfo.written_by.
  WriterAdmission(std::string topic, std::string allowed);
  // What happens to a refused sample: `warning` names the writer; `new_writer`
  // is true for the first sample refused from it. Without a sink, a new
  // writer's warning goes to stderr.
  using Sink = std::function<void(const std::string& warning, bool new_writer)>;
  void set_sink(Sink sink) { sink_ = std::move(sink); }
  // Whether the sample `info` (taken from `reader`) comes from an admitted
  // writer. The first sample of each writer looks it up (then cached).
  bool Admit(dds_entity_t reader, const dds_sample_info_t& info);
  uint64_t refused() const { return refused_; }
  const std::string& topic() const { return topic_; }

 private:
  struct Verdict {
    bool admitted = false;
    uint64_t refused = 0;
    std::string description;  // who the writer is, for the warning
  };
  Verdict Identify(dds_entity_t reader, dds_instance_handle_t writer) const;
  std::string topic_, allowed_;
  Sink sink_;
  std::unordered_map<dds_instance_handle_t, Verdict> writers_;
  uint64_t refused_ = 0;
};

}  // namespace nrmc::runtime
