#include "bridge/channels.h"

#include <bit>
#include <cstring>

#include "core/json.h"
#include "idl_text.h"

namespace nrmc::bridge {
namespace {

std::vector<Channel> MakeChannels() {
  std::vector<Channel> out;
  for (const runtime::TopicInfo& t : runtime::KnownTopics()) {
    Channel c;
    c.id = static_cast<uint32_t>(out.size() + 1);
    c.topic = t.name;
    c.schema_name = t.type_name();
    c.schema = std::string(idl::TypeIdl(t.type_name()));
    c.sources = {&t};
    out.push_back(std::move(c));
  }
  for (const foxglove::ViewInfo& v : foxglove::Views()) {
    Channel c;
    c.id = static_cast<uint32_t>(out.size() + 1);
    c.topic = v.topic;
    c.schema_name = v.schema_name;
    c.schema = v.schema_text;
    for (const std::string& s : foxglove::ViewSources(v.id)) c.sources.push_back(runtime::FindTopic(s));
    c.is_view = true;
    c.view = v.id;
    out.push_back(std::move(c));
  }
  return out;
}

std::string Quoted(const std::string& s) { return "\"" + JsonEscape(s) + "\""; }

}  // namespace

const std::vector<Channel>& Channels() {
  static const std::vector<Channel>* channels = new std::vector<Channel>(MakeChannels());
  return *channels;
}

const Channel* FindChannel(uint64_t id) {
  const std::vector<Channel>& all = Channels();
  return id >= 1 && id <= all.size() ? &all[id - 1] : nullptr;
}

const Channel* TopicChannel(std::string_view topic) {
  for (const Channel& c : Channels())
    if (!c.is_view && c.topic == topic) return &c;
  return nullptr;
}

const Channel& ViewChannel(foxglove::ViewId view) {
  return Channels()[runtime::KnownTopics().size() + static_cast<size_t>(view)];
}

std::string ServerInfoJson(uint32_t domain, const std::string& session_id) {
  return R"({"op":"serverInfo","name":"nrmc-bridge","capabilities":[],"metadata":{"dds_domain":")" +
         std::to_string(domain) + R"("},"sessionId":)" + Quoted(session_id) + "}";
}

std::string AdvertiseJson() {
  std::string s = R"({"op":"advertise","channels":[)";
  for (const Channel& c : Channels()) {
    if (c.id != 1) s += ",";
    s += R"({"id":)" + std::to_string(c.id) + R"(,"topic":)" + Quoted(c.topic) + R"(,"encoding":"cdr","schemaName":)" +
         Quoted(c.schema_name) + R"(,"schema":)" + Quoted(c.schema) + R"(,"schemaEncoding":"omgidl"})";
  }
  return s + "]}";
}

std::string StatusJson(StatusLevel level, const std::string& message) {
  return R"({"op":"status","level":)" + std::to_string(static_cast<int>(level)) + R"(,"message":)" + Quoted(message) +
         "}";
}

std::string MessageData(uint32_t subscription, uint64_t receive_ns, std::string_view payload) {
  std::string m(kMessageDataHeader + payload.size(), '\0');
  m[0] = 0x01;
  static_assert(std::endian::native == std::endian::little, "the protocol's integers are little-endian");
  std::memcpy(&m[1], &subscription, 4);
  std::memcpy(&m[5], &receive_ns, 8);
  if (!payload.empty()) std::memcpy(&m[kMessageDataHeader], payload.data(), payload.size());
  return m;
}

}  // namespace nrmc::bridge
