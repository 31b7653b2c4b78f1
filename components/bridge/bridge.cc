#include "bridge/bridge.h"

#include <signal.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <thread>

#include "bridge/channels.h"
#include "bridge/session.h"
#include "bridge/ws_server.h"
#include "foxglove/views.h"
#include "recorder/cli.h"
#include "runtime/builtin.h"
#include "runtime/loop.h"
#include "runtime/participant.h"
#include "runtime/raw_topic.h"

namespace nrmc::bridge {
namespace {

using runtime::RawReader;
using runtime::RawSample;
using runtime::TopicInfo;
using ConnId = WsServer::ConnId;

constexpr char kUsage[] = R"(usage: nrmc-bridge [--domain N] [--listen HOST:PORT] [--security DIR] [--queue N] [--stats]

Serves the graph's DDS topics live over the Foxglove WebSocket protocol
(foxglove.websocket.v1): open ws://127.0.0.1:8765 in Foxglove. One channel per
topic (cdr, its IDL type as the omgidl schema, as in the recordings) and the
Foxglove views (foxglove/camera/image, foxglove/camera/pose, foxglove/features,
foxglove/prediction, foxglove/residual). A topic's DDS reader exists only while
a client subscribes to it (or to a view made from it). Read-only.

  --domain N        DDS domain id, 0..230 (default 0)
  --listen HOST:PORT  the address to serve on (default 127.0.0.1:8765; port 0:
                    a free one, printed)
  --security DIR    DDS Security with the credentials of identity "bridge" in DIR
                    (deploy/security-pki.sh)
  --queue N         messages kept per subscription while its client is slow,
                    1..100000 (default 16); beyond, the oldest is dropped and counted
  --stats           print the readers, clients and counts every second (stderr)

SIGINT/SIGTERM stop it. Exit codes: 0 stopped, 1 failed (DDS, the socket), 2 usage error.
)";

// The topic table's index of `t`.
size_t TopicIndex(const TopicInfo* t) { return static_cast<size_t>(t - runtime::KnownTopics().data()); }

class Bridge;

// One topic's reader, while it exists. Its listener takes on a Cyclone thread.
struct ReaderSlot {
  Bridge* bridge = nullptr;
  size_t topic = 0;
  std::mutex mu;     // the reader's Take: its listener, and the first take on the server thread
  RawReader reader;  // declared last: deleted first (dds_delete waits for a listener in progress)
};

struct Client {
  Session session;
  // Per subscription id, the Message Data frames not yet handed to the socket:
  // a subscription of large messages (the image) that backs up drops its own
  // oldest, not the twists of another subscription.
  std::map<uint32_t, std::deque<std::string>> queues;
  size_t queued = 0;  // frames in all queues
  uint64_t sent = 0, dropped = 0;
};

class Bridge {
 public:
  Bridge(const BridgeOptions& options, const runtime::Participant& participant)
      : options_(options),
        participant_(participant),
        topic_refs_(runtime::KnownTopics().size(), 0),
        channel_refs_(Channels().size() + 1, 0),
        slots_(runtime::KnownTopics().size()) {}
  ~Bridge() { slots_.clear(); }  // the readers (and their listeners) go before the server

  Status Start() {
    WsServer::Handlers h;
    h.on_open = [this](ConnId id) { OnOpen(id); };
    h.on_close = [this](ConnId id) { OnClose(id); };
    h.on_text = [this](ConnId id, std::string_view text) { Apply(id, clients_[id].session.OnText(text)); };
    h.on_binary = [this](ConnId id, std::string_view data) { Apply(id, clients_[id].session.OnBinary(data)); };
    const std::string error = server_.Listen(options_.host, options_.port, kMaxClients, std::move(h));
    if (!error.empty()) return Status::Io(error);
    std::printf("nrmc-bridge: serving domain %u on ws://%s:%u (%s, %zu channels)\n", options_.domain,
                options_.host.c_str(), server_.port(), kSubprotocol, Channels().size());
    std::fflush(stdout);
    PrintReaders();
    if (options_.stats) Tick();
    return Status::Ok();
  }
  void Serve() { server_.Run(); }
  void Stop() { server_.Stop(); }
  std::string Totals() const { return std::to_string(clients_served_) + " clients served, " + Counts(); }

 private:
  // ------------------------------------------------------------ server thread
  void OnOpen(ConnId id) {
    clients_[id];
    ++clients_served_;
    server_.Send(id, ServerInfoJson(options_.domain, session_id_), false);
    server_.Send(id, AdvertiseJson(), false);
    PrintReaders();
  }

  void OnClose(ConnId id) {
    const auto it = clients_.find(id);
    if (it == clients_.end()) return;
    for (uint32_t channel : it->second.session.End()) Release(channel);
    std::fprintf(stderr, "nrmc-bridge: client %llu gone: sent %llu messages, dropped %llu\n",
                 static_cast<unsigned long long>(id), static_cast<unsigned long long>(it->second.sent),
                 static_cast<unsigned long long>(it->second.dropped));
    clients_.erase(it);
    PrintReaders();
  }

  void Apply(ConnId id, const Session::Outcome& out) {
    for (const std::string& r : out.replies) server_.Send(id, r, false);
    for (uint32_t sub : out.ended) {  // its queued frames go with it
      Client& c = clients_[id];
      if (const auto q = c.queues.find(sub); q != c.queues.end()) {
        c.queued -= q->second.size();
        c.queues.erase(q);
      }
    }
    for (uint32_t channel : out.unsubscribed) Release(channel);
    for (uint32_t channel : out.subscribed) Acquire(channel);
    if (!out.subscribed.empty() || !out.unsubscribed.empty()) PrintReaders();
  }

  void Acquire(uint32_t channel) {
    ++channel_refs_[channel];
    for (const TopicInfo* t : FindChannel(channel)->sources)
      if (topic_refs_[TopicIndex(t)]++ == 0) AddReader(TopicIndex(t));
  }

  void Release(uint32_t channel) {
    --channel_refs_[channel];
    for (const TopicInfo* t : FindChannel(channel)->sources)
      if (--topic_refs_[TopicIndex(t)] == 0) slots_[TopicIndex(t)].reset();  // the reader is deleted
    bool views = false;
    for (const Channel& c : Channels()) views = views || (c.is_view && channel_refs_[c.id] > 0);
    if (!views) converter_ = foxglove::ViewConverter();  // nothing kept for nobody
  }

  void AddReader(size_t topic) {
    const TopicInfo& info = runtime::KnownTopics()[topic];
    runtime::TapQos qos;
    qos.reliable = qos.transient_local = runtime::IsTransientLocal(info.lockstep);
    qos.depth = qos.transient_local ? 1 : std::string_view(info.name) == runtime::topics::kImage ? 4 : 64;
    auto slot = std::make_unique<ReaderSlot>();
    slot->bridge = this;
    slot->topic = topic;
    auto reader = RawReader::Create(participant_, info, runtime::MakeTapQos(qos).get());
    if (!reader.ok()) {
      const std::string message = "no reader of " + std::string(info.name) + ": " + reader.status().message();
      std::fprintf(stderr, "nrmc-bridge: %s\n", message.c_str());
      for (const auto& [id, c] : clients_) server_.Send(id, StatusJson(kError, message), false);
      return;
    }
    slot->reader = std::move(*reader);
    dds_listener_t* listener = dds_create_listener(slot.get());
    dds_lset_data_available(listener, &Bridge::OnDataAvailable);
    const dds_return_t rc = dds_set_listener(slot->reader.get(), listener);
    dds_delete_listener(listener);
    if (rc < 0) std::fprintf(stderr, "nrmc-bridge: dds_set_listener(%s): %s\n", info.name, dds_strretcode(rc));
    ReaderSlot* s = slot.get();
    slots_[topic] = std::move(slot);
    TakeFrom(s);  // what arrived before the listener was set (a latched sample)
  }

  // Samples of `topic` taken by its reader: to every subscriber of its
  // channel, and through the views made from it to theirs.
  void Deliver(size_t topic, const std::vector<RawSample>& batch) {
    if (!slots_[topic]) return;  // taken before its reader was deleted: nobody asks any more
    const TopicInfo& info = runtime::KnownTopics()[topic];
    const Channel& channel = *TopicChannel(info.name);
    const bool views = ViewsFrom(&info);
    for (const RawSample& s : batch) {
      if (s.kind != runtime::SampleKind::kData) continue;
      ++taken_;
      taken_bytes_ += s.cdr.size();
      const uint64_t received = static_cast<uint64_t>(s.received_wall_ns);
      Fan(channel.id, received, s.cdr);
      if (!views) continue;
      auto decoded = runtime::DecodeCdr(info.descriptor, s.cdr);
      if (!decoded.ok()) {
        ++undecodable_;  // sent as it came on its own channel; no view
        continue;
      }
      view_messages_.clear();
      converter_.OnSample(info.name, decoded->get(), &view_messages_);
      for (const foxglove::ViewMessage& v : view_messages_) Fan(ViewChannel(v.view).id, received, v.cdr);
    }
  }

  // Whether a subscribed view is made from `topic`.
  bool ViewsFrom(const TopicInfo* topic) const {
    for (const Channel& c : Channels())
      if (c.is_view && channel_refs_[c.id] > 0 &&
          std::find(c.sources.begin(), c.sources.end(), topic) != c.sources.end())
        return true;
    return false;
  }

  void Fan(uint32_t channel, uint64_t received, std::string_view payload) {
    if (channel_refs_[channel] == 0) return;
    for (auto& [id, c] : clients_)
      if (const std::optional<uint32_t> sub = c.session.SubscriptionOn(channel))
        Enqueue(id, &c, *sub, MessageData(*sub, received, payload));
  }

  void Enqueue(ConnId id, Client* c, uint32_t sub, std::string frame) {
    std::deque<std::string>& q = c->queues[sub];
    if (q.size() >= options_.queue) {  // the client is slow: this subscription's oldest goes
      q.pop_front();
      --c->queued;
      ++c->dropped;
      ++dropped_;
    }
    q.push_back(std::move(frame));
    ++c->queued;
    Flush(id, c);
  }

  // Hands queued frames to the socket while little waits there, the smallest
  // waiting frame first: a slow link carries every twist, and as many images
  // as it can. websocketpp 0.8.2 says nothing when a write completes, so a
  // backlog is retried every 5 ms.
  void Flush(ConnId id, Client* c) {
    while (c->queued > 0 && server_.Buffered(id) < kInFlightBytes) {
      std::deque<std::string>* q = nullptr;
      for (auto& [sub, frames] : c->queues)
        if (!frames.empty() && (q == nullptr || frames.front().size() < q->front().size())) q = &frames;
      if (q == nullptr) {
        c->queued = 0;  // (cannot happen: queued counts the frames in the queues)
        break;
      }
      const size_t n = q->front().size();
      if (!server_.Send(id, q->front(), true)) {  // closing: on_close cleans up
        c->queues.clear();
        c->queued = 0;
        return;
      }
      q->pop_front();
      --c->queued;
      ++c->sent;
      ++sent_;
      sent_bytes_ += n;
    }
    if (c->queued > 0 && !retry_armed_) {
      retry_armed_ = true;
      server_.After(5, [this] {
        retry_armed_ = false;
        for (auto& [cid, client] : clients_) Flush(cid, &client);
      });
    }
  }

  std::string Counts() const {
    return "from DDS " + std::to_string(taken_) + " samples (" + std::to_string(taken_bytes_) + " bytes), sent " +
           std::to_string(sent_) + " messages (" + std::to_string(sent_bytes_) + " bytes), dropped " +
           std::to_string(dropped_) + (undecodable_ ? ", undecodable " + std::to_string(undecodable_) : "");
  }

  void PrintReaders() {
    std::string readers;
    for (size_t t = 0; t < slots_.size(); ++t)
      if (slots_[t]) readers += (readers.empty() ? "" : ", ") + std::string(runtime::KnownTopics()[t].name);
    std::fprintf(stderr, "nrmc-bridge: readers: %s; clients %zu; %s\n", readers.empty() ? "none" : readers.c_str(),
                 clients_.size(), Counts().c_str());
  }

  void Tick() {
    server_.After(1000, [this] {
      PrintReaders();
      Tick();
    });
  }

  // ------------------------------------------------------------ listener threads
  static void OnDataAvailable(dds_entity_t, void* arg) {
    ReaderSlot* slot = static_cast<ReaderSlot*>(arg);
    slot->bridge->TakeFrom(slot);
  }

  // Takes what the reader holds and posts it to the server thread; never waits for a client.
  void TakeFrom(ReaderSlot* slot) {
    auto batch = std::make_shared<std::vector<RawSample>>();
    {
      std::lock_guard<std::mutex> lock(slot->mu);
      const Result<int> n = slot->reader.Take(batch.get());
      if (!n.ok()) std::fprintf(stderr, "nrmc-bridge: %s\n", n.status().message().c_str());
    }
    if (batch->empty()) return;
    server_.Post([this, topic = slot->topic, batch] { Deliver(topic, *batch); });
  }

  const BridgeOptions& options_;
  const runtime::Participant& participant_;
  const std::string session_id_ = std::to_string(dds_time());
  WsServer server_;
  std::vector<int> topic_refs_;                     // per table topic: subscriptions that need its reader
  std::vector<int> channel_refs_;                   // per channel id: subscriptions
  std::vector<std::unique_ptr<ReaderSlot>> slots_;  // per table topic: its reader while needed
  std::map<ConnId, Client> clients_;
  foxglove::ViewConverter converter_;
  std::vector<foxglove::ViewMessage> view_messages_;
  bool retry_armed_ = false;
  uint64_t clients_served_ = 0, taken_ = 0, taken_bytes_ = 0, sent_ = 0, sent_bytes_ = 0, dropped_ = 0,
           undecodable_ = 0;
};

Result<uint64_t> Unsigned(const std::string& flag, const std::string& v, uint64_t lo, uint64_t hi) {
  char* end = nullptr;
  errno = 0;
  const unsigned long long n = std::strtoull(v.c_str(), &end, 10);
  if (v.empty() || v[0] == '-' || *end != '\0' || errno != 0 || n < lo || n > hi)
    return Status::InvalidArgument(flag + " " + v + ": not an integer in [" + std::to_string(lo) + ", " +
                                   std::to_string(hi) + "]");
  return static_cast<uint64_t>(n);
}

}  // namespace

const char* BridgeUsage() { return kUsage; }

Result<BridgeOptions> ParseBridgeArgs(const std::vector<std::string>& args) {
  BridgeOptions o;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string a = args[i];
    if (a == "--help" || a == "-h") {
      o.help = true;
    } else if (a == "--domain") {
      NRMC_ASSIGN_OR_RETURN(const std::string v, recorder::cli::Value(args, &i));
      NRMC_ASSIGN_OR_RETURN(o.domain, recorder::cli::Domain(v));
    } else if (a == "--listen") {
      NRMC_ASSIGN_OR_RETURN(const std::string v, recorder::cli::Value(args, &i));
      const size_t colon = v.rfind(':');
      if (colon == std::string::npos || colon == 0)
        return Status::InvalidArgument("--listen " + v + ": HOST:PORT expected (e.g. 127.0.0.1:8765)");
      o.host = v.substr(0, colon);
      if (o.host.size() > 2 && o.host.front() == '[' && o.host.back() == ']')
        o.host = o.host.substr(1, o.host.size() - 2);
      NRMC_ASSIGN_OR_RETURN(const uint64_t port, Unsigned("--listen " + v + ": port", v.substr(colon + 1), 0, 65535));
      o.port = static_cast<uint16_t>(port);
    } else if (a == "--security") {
      NRMC_ASSIGN_OR_RETURN(o.security_dir, recorder::cli::Value(args, &i));
    } else if (a == "--queue") {
      NRMC_ASSIGN_OR_RETURN(const std::string v, recorder::cli::Value(args, &i));
      NRMC_ASSIGN_OR_RETURN(o.queue, Unsigned("--queue", v, 1, 100000));
    } else if (a == "--stats") {
      o.stats = true;
    } else {
      return Status::InvalidArgument("unknown argument '" + a + "'");
    }
  }
  return o;
}

int RunBridge(const BridgeOptions& options) {
  runtime::BlockShutdownSignals();  // before DDS starts its threads
  signal(SIGPIPE, SIG_IGN);         // a client gone mid-write is an error code, not a signal
  if (Status s = recorder::cli::Security(options.security_dir, "bridge"); !s.ok()) {
    std::fprintf(stderr, "nrmc-bridge: %s\n", s.message().c_str());
    return 2;
  }
  auto participant = runtime::Participant::Create(options.domain, "nrmc-bridge");
  if (!participant.ok()) {
    std::fprintf(stderr, "nrmc-bridge: %s\n", participant.status().message().c_str());
    return 1;
  }
  Bridge bridge(options, *participant);
  if (Status s = bridge.Start(); !s.ok()) {
    std::fprintf(stderr, "nrmc-bridge: %s\n", s.message().c_str());
    return 1;
  }
  std::thread server([&bridge] { bridge.Serve(); });
  runtime::Loop loop(*participant);  // waits for SIGINT/SIGTERM (runtime/loop.h)
  const Status st = loop.Run();
  bridge.Stop();
  server.join();
  const int sig = runtime::ShutdownSignal();
  std::printf("nrmc-bridge: stopped by %s: %s\n",
              sig != 0 ? runtime::ShutdownSignalDescription().c_str() : "the loop ending", bridge.Totals().c_str());
  std::fflush(stdout);
  if (!st.ok()) {
    std::fprintf(stderr, "nrmc-bridge: %s\n", st.message().c_str());
    return 1;
  }
  return 0;
}

int BridgeMain(int argc, char** argv) {
  auto options = ParseBridgeArgs(std::vector<std::string>(argv + 1, argv + argc));
  if (!options.ok()) {
    std::fprintf(stderr, "nrmc-bridge: %s\n%s", options.status().message().c_str(), kUsage);
    return 2;
  }
  if (options->help) {
    std::fputs(kUsage, stdout);
    return 0;
  }
  return RunBridge(*options);
}

}  // namespace nrmc::bridge
