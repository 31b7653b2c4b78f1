// One client's side of the Foxglove WebSocket protocol in nrmc-bridge: its
// messages parsed and checked, its subscriptions (docs/design.md, "Live
// bridge"). Pure: no sockets, no DDS; the bridge acts on the outcome.
//
// Accepted: {"op":"subscribe","subscriptions":[{"id":N,"channelId":C},...]}
// and {"op":"unsubscribe","subscriptionIds":[N,...]}. Everything else gets a
// status message (level error) naming what was wrong, and changes nothing:
// text that is not JSON or not an object, no "op", an op the bridge does not
// offer (client publishing, parameters, services, connection graph, assets),
// an unknown op, an entry that is not {"id","channelId"} with unsigned 32-bit
// integers, an unknown channel, an id already in use, a second subscription
// to one channel, an unsubscribe of an id that is not subscribed, any binary
// message. Entries of one message are taken one by one: the good ones apply.
// Thread-compatible.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace nrmc::bridge {

class Session {
 public:
  struct Outcome {
    std::vector<std::string> replies;    // status messages (JSON text) for the client
    std::vector<uint32_t> subscribed;    // channels whose subscription began
    std::vector<uint32_t> unsubscribed;  // channels whose subscription ended
    std::vector<uint32_t> ended;         // ... and those subscriptions' ids
  };
  Outcome OnText(std::string_view text);
  Outcome OnBinary(std::string_view data);
  // Ends every subscription (the client went away); returns their channels.
  std::vector<uint32_t> End();
  // The client's subscription id on `channel`, if any.
  std::optional<uint32_t> SubscriptionOn(uint32_t channel) const;
  size_t subscriptions() const { return by_id_.size(); }

 private:
  void Subscribe(uint64_t id, uint64_t channel, Outcome* out);
  std::map<uint32_t, uint32_t> by_id_;       // subscription id -> channel
  std::map<uint32_t, uint32_t> by_channel_;  // channel -> subscription id
};

// At most `max` characters of `s`, printable ASCII only (others as '?'), for
// quoting a client's text in a status message.
std::string Excerpt(std::string_view s, size_t max = 60);

}  // namespace nrmc::bridge
