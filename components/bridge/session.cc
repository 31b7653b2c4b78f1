#include "bridge/session.h"

#include <nlohmann/json.hpp>

#include "bridge/channels.h"

namespace nrmc::bridge {
namespace {

using Json = nlohmann::json;

// The ops of the protocol's client messages that need a capability nrmc-bridge does not announce.
bool UnofferedOp(const std::string& op) {
  for (const char* o :
       {"advertise", "unadvertise", "getParameters", "setParameters", "subscribeParameterUpdates",
        "unsubscribeParameterUpdates", "subscribeConnectionGraph", "unsubscribeConnectionGraph", "fetchAsset"})
    if (op == o) return true;
  return false;
}

// An unsigned 32-bit integer (not a float, not negative, not larger).
bool U32(const Json& j, uint64_t* out) {
  if (!j.is_number_unsigned()) return false;
  *out = j.get<uint64_t>();
  return *out <= UINT32_MAX;
}

void Error(Session::Outcome* out, const std::string& message) { out->replies.push_back(StatusJson(kError, message)); }

}  // namespace

std::string Excerpt(std::string_view s, size_t max) {
  std::string out;
  for (size_t i = 0; i < s.size() && i < max; ++i) out += s[i] >= 0x20 && s[i] < 0x7f ? s[i] : '?';
  if (s.size() > max) out += "...";
  return out;
}

void Session::Subscribe(uint64_t id, uint64_t channel, Outcome* out) {
  const Channel* c = FindChannel(channel);
  if (c == nullptr)
    return Error(out, "subscribe: no channel " + std::to_string(channel) + " (advertised: 1 to " +
                          std::to_string(Channels().size()) + ")");
  if (by_id_.count(static_cast<uint32_t>(id)) != 0)
    return Error(out, "subscribe: subscription id " + std::to_string(id) + " is in use (channel " +
                          std::to_string(by_id_.at(static_cast<uint32_t>(id))) + ")");
  if (by_channel_.count(c->id) != 0)
    return Error(out, "subscribe: channel " + std::to_string(c->id) + " (" + c->topic + ") is subscribed already, as " +
                          std::to_string(by_channel_.at(c->id)));
  by_id_[static_cast<uint32_t>(id)] = c->id;
  by_channel_[c->id] = static_cast<uint32_t>(id);
  out->subscribed.push_back(c->id);
}

Session::Outcome Session::OnText(std::string_view text) {
  Outcome out;
  // No exceptions: a parse error gives a discarded value (docs/design.md, "Error handling").
  const Json j = Json::parse(text.begin(), text.end(), nullptr, false);
  if (j.is_discarded()) {
    Error(&out, "not JSON: \"" + Excerpt(text) + "\" (" + std::to_string(text.size()) + " bytes)");
    return out;
  }
  if (!j.is_object() || !j.contains("op") || !j["op"].is_string()) {
    Error(&out, "not a message: a JSON object with a string \"op\" expected, got \"" + Excerpt(text) + "\"");
    return out;
  }
  const std::string op = j["op"].get<std::string>();
  if (op == "subscribe") {
    if (!j.contains("subscriptions") || !j["subscriptions"].is_array()) {
      Error(&out, "subscribe: no \"subscriptions\" array");
      return out;
    }
    size_t i = 0;
    for (const Json& s : j["subscriptions"]) {
      uint64_t id = 0, channel = 0;
      if (!s.is_object() || !s.contains("id") || !s.contains("channelId") || !U32(s["id"], &id) ||
          !U32(s["channelId"], &channel))
        Error(&out, "subscribe: subscriptions[" + std::to_string(i) +
                        "] is not {\"id\": uint32, \"channelId\": uint32}: " + Excerpt(s.dump()));
      else
        Subscribe(id, channel, &out);
      ++i;
    }
  } else if (op == "unsubscribe") {
    if (!j.contains("subscriptionIds") || !j["subscriptionIds"].is_array()) {
      Error(&out, "unsubscribe: no \"subscriptionIds\" array");
      return out;
    }
    for (const Json& s : j["subscriptionIds"]) {
      uint64_t id = 0;
      if (!U32(s, &id)) {
        Error(&out, "unsubscribe: subscription id " + Excerpt(s.dump()) + " is not a uint32");
        continue;
      }
      const auto it = by_id_.find(static_cast<uint32_t>(id));
      if (it == by_id_.end()) {
        Error(&out, "unsubscribe: no subscription " + std::to_string(id));
        continue;
      }
      out.unsubscribed.push_back(it->second);
      out.ended.push_back(it->first);
      by_channel_.erase(it->second);
      by_id_.erase(it);
    }
  } else if (UnofferedOp(op)) {
    Error(&out, "op \"" + op + "\": not offered by nrmc-bridge (it announces no capabilities: read-only)");
  } else {
    Error(&out, "unknown op \"" + Excerpt(op) + "\"");
  }
  return out;
}

Session::Outcome Session::OnBinary(std::string_view data) {
  Outcome out;
  Error(&out, "binary message (opcode " + (data.empty() ? std::string("none") : std::to_string(uint8_t(data[0]))) +
                  ", " + std::to_string(data.size()) +
                  " bytes): not offered by nrmc-bridge (no client publishing, no services: read-only)");
  return out;
}

std::vector<uint32_t> Session::End() {
  std::vector<uint32_t> channels;
  for (const auto& [id, channel] : by_id_) channels.push_back(channel);
  by_id_.clear();
  by_channel_.clear();
  return channels;
}

std::optional<uint32_t> Session::SubscriptionOn(uint32_t channel) const {
  const auto it = by_channel_.find(channel);
  if (it == by_channel_.end()) return std::nullopt;
  return it->second;
}

}  // namespace nrmc::bridge
