#include "runtime/writer_identity.h"

#include <unistd.h>

#include <cstdio>
#include <string>

#include "runtime/builtin.h"
#include "runtime/topic_table.h"

namespace nrmc::runtime {
namespace {

constexpr std::string_view kPrefix = "nrmc:component=";
// Bounds what a flood of new writers can make a reader remember.
constexpr size_t kMaxWriters = 4096;

std::string Hex(const dds_guid_t& g) {
  char buf[33];
  for (int i = 0; i < 16; ++i) std::snprintf(buf + 2 * i, 3, "%02x", g.v[i]);
  return std::string(buf, 32);
}

// Printable, bounded: user_data is anyone's bytes.
std::string Printable(std::string_view s) {
  std::string out;
  for (char c : s.substr(0, 120)) out += (c >= 0x20 && c < 0x7f) ? c : '?';
  return s.size() > 120 ? out + "..." : out;
}

// The host a participant advertises (nrmc.host, else Cyclone's __Hostname), or "".
std::string ParticipantHostOf(dds_entity_t reader, dds_instance_handle_t participant) {
  const dds_entity_t pp = dds_get_participant(reader);
  if (pp < 0) return "";
  const dds_entity_t r = dds_create_reader(pp, DDS_BUILTIN_TOPIC_DCPSPARTICIPANT, nullptr, nullptr);
  if (r < 0) return "";
  std::string host;
  void* samples[1] = {nullptr};
  dds_sample_info_t info;
  if (dds_read_instance(r, samples, &info, 1, 1, participant) > 0) {
    const auto* p = static_cast<const dds_builtintopic_participant_t*>(samples[0]);
    char* value = nullptr;
    if (p->qos != nullptr && (dds_qget_prop(p->qos, kPropertyHost, &value) ||
                              dds_qget_prop(p->qos, kPropertyCycloneHostname, &value))) {
      host = value != nullptr ? Printable(value) : "";
      dds_free(value);
    }
    dds_return_loan(r, samples, 1);
  }
  dds_delete(r);
  return host;
}

}  // namespace

std::string WriterIdentity(const std::string& component) {
  return std::string(kPrefix) + component + ";pid=" + std::to_string(getpid()) + ";host=" + LocalHostName();
}

void SetWriterIdentity(dds_qos_t* qos, const std::string& component) {
  const std::string id = WriterIdentity(component);
  dds_qset_userdata(qos, id.data(), id.size());
}

std::string IdentityComponent(std::string_view user_data) {
  if (user_data.substr(0, kPrefix.size()) != kPrefix) return "";
  user_data.remove_prefix(kPrefix.size());
  return std::string(user_data.substr(0, user_data.find(';')));
}

bool WriterAllowed(std::string_view allowed, std::string_view component) {
  if (component.empty() || component == kEveryComponent) return false;
  if (allowed != kEveryComponent) return component == allowed;
  for (const TopicInfo& t : KnownTopics())
    if (component == t.written_by) return true;
  return false;
}

WriterAdmission::WriterAdmission(std::string topic, std::string allowed)
    : topic_(std::move(topic)), allowed_(std::move(allowed)) {}

WriterAdmission::Verdict WriterAdmission::Identify(dds_entity_t reader, dds_instance_handle_t writer) const {
  Verdict v;
  dds_builtintopic_endpoint_t* ep = dds_get_matched_publication_data(reader, writer);
  if (ep == nullptr) {
    v.description = "a writer that is no longer matched (identity unknown)";
    return v;
  }
  std::string user_data;
  void* data = nullptr;
  size_t size = 0;
  if (ep->qos != nullptr && dds_qget_userdata(ep->qos, &data, &size) && data != nullptr)
    user_data.assign(static_cast<const char*>(data), size);
  dds_free(data);
  const std::string component = IdentityComponent(user_data);
  v.admitted = WriterAllowed(allowed_, component);
  if (!v.admitted) {
    const std::string host = ParticipantHostOf(reader, ep->participant_instance_handle);
    v.description = "writer " + Hex(ep->key) + " of participant " + Hex(ep->participant_key) +
                    (host.empty() ? "" : " on host " + host) + ", " +
                    (user_data.empty() ? "no identity" : "identity \"" + Printable(user_data) + "\"");
  }
  dds_builtintopic_free_endpoint(ep);
  return v;
}

bool WriterAdmission::Admit(dds_entity_t reader, const dds_sample_info_t& info) {
  auto it = writers_.find(info.publication_handle);
  if (it == writers_.end()) {
    if (writers_.size() >= kMaxWriters) writers_.clear();  // forget (refused writers are named again)
    it = writers_.emplace(info.publication_handle, Identify(reader, info.publication_handle)).first;
  }
  Verdict& w = it->second;
  if (w.admitted) return true;
  ++refused_;
  const bool new_writer = w.refused++ == 0;
  const std::string warning = topic_ + ": refused a sample from " + w.description + ": the topic's writer is " +
                              allowed_ + " (docs/design.md, \"Writer identity\")";
  if (sink_) {
    sink_(warning, new_writer);
  } else if (new_writer) {
    std::fprintf(stderr, "warning: %s\n", warning.c_str());
  }
  return false;
}

}  // namespace nrmc::runtime
