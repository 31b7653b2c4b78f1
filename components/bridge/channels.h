// What nrmc-bridge advertises and the Foxglove WebSocket protocol's server
// messages (github.com/foxglove/ws-protocol, docs/spec.md, subprotocol
// foxglove.websocket.v1; docs/design.md, "Live bridge").
//
// Channels: one per topic of the topic table (runtime::KnownTopics(), in its
// order), encoding "cdr", schemaEncoding "omgidl", schemaName the IDL type
// ("nrmc::camera::Image") and schema its self-contained IDL text
// (idl/idl_text.h), the same as the recordings' MCAP schemas; then one per
// Foxglove view (foxglove/views.h: "foxglove/camera/image" ..., their own
// omgidl schemas). A channel's messages are Cyclone's serialized bytes
// unchanged (graph topics) or the view's XCDR1 bytes. Pure functions.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "foxglove/views.h"
#include "runtime/topic_table.h"

namespace nrmc::bridge {

struct Channel {
  uint32_t id = 0;  // 1, 2, ...: the table's topics in order, then the views
  std::string topic, schema_name, schema;
  // The graph topics whose readers this channel needs while subscribed: the
  // topic itself, or a view's sources (foxglove::ViewSources).
  std::vector<const runtime::TopicInfo*> sources;
  bool is_view = false;
  foxglove::ViewId view = foxglove::ViewId::kImage;  // when is_view
};

// Every channel, in id order.
const std::vector<Channel>& Channels();
// The channel with `id`, or nullptr.
const Channel* FindChannel(uint64_t id);
// The channel of graph topic `topic` (not a view), or nullptr.
const Channel* TopicChannel(std::string_view topic);
// The channel of view `view`.
const Channel& ViewChannel(foxglove::ViewId view);

enum StatusLevel { kInfo = 0, kWarning = 1, kError = 2 };

// {"op":"serverInfo","name":"nrmc-bridge","capabilities":[],...}: no optional
// capability (no client publishing, parameters, services, time messages).
std::string ServerInfoJson(uint32_t domain, const std::string& session_id);
// {"op":"advertise","channels":[...]} with every channel.
std::string AdvertiseJson();
// {"op":"status","level":level,"message":message}.
std::string StatusJson(StatusLevel level, const std::string& message);
// The binary Message Data frame: opcode 0x01, subscription id (uint32 LE),
// receive timestamp (uint64 LE, ns), payload.
std::string MessageData(uint32_t subscription, uint64_t receive_ns, std::string_view payload);
inline constexpr size_t kMessageDataHeader = 13;

}  // namespace nrmc::bridge
