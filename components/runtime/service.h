// Request/reply over two keyless topics (docs/design.md, "Model update"): a request carries its
// id as (client, seq) fields — not a DDS key, so every request is a new
// sample and nothing is "updated in place" — and the reply echoes both, so a
// client takes only the answers to its own pending requests. Req and Rep are
// idlc-generated C types with `char* client` and `uint64_t seq` fields.
//
// The client tracks a deadline per request: Expire() hands back the requests
// whose reply did not come in time (the caller reports the timeout); a reply
// that arrives after that is ignored as stale. Both ends run inside a node's
// Loop (single-threaded); neither blocks. On table topics each end takes
// only the table writer's samples (AdmitTableWriter). Not thread-safe.
#pragma once

#include <algorithm>
#include <cstring>
#include <map>
#include <string>
#include <utility>

#include <dds/dds.h>

#include "core/status.h"
#include "runtime/endpoint.h"
#include "runtime/topic_table.h"

namespace nrmc::runtime {

// The topics and QoS of a service: reliable, volatile, keep-last `depth` both ways.
struct ServicePorts {
  Port request, reply;
};

template <typename Req, typename Rep>
class ServiceClient {
 public:
  ServiceClient() = default;
  // `client` must be unique among the service's clients (e.g. "<component>-<pid>-<nonce>").
  static Result<ServiceClient> Create(const Participant& p, const ServicePorts& ports, std::string client) {
    if (client.empty()) return Status::InvalidArgument("service client: empty client id");
    NRMC_ASSIGN_OR_RETURN(auto w, Writer<Req>::Create(p, ports.request));
    NRMC_ASSIGN_OR_RETURN(auto r, Reader<Rep>::Create(p, ports.reply));
    AdmitTableWriter(&r);
    return ServiceClient(std::move(w), std::move(r), std::move(client));
  }

  // Sends `*request` with its client and a new sequence number filled in;
  // a reply is expected within timeout_s. Returns the sequence.
  Result<uint64_t> Send(Req* request, double timeout_s) {
    const uint64_t seq = ++last_sequence_;
    request->client = client_.data();
    request->seq = seq;
    NRMC_RETURN_IF_ERROR(writer_.Write(*request));
    pending_[seq] = dds_time() + static_cast<dds_duration_t>(timeout_s * 1e9);
    return seq;
  }

  // Takes the replies: on_reply(const Rep&) for each answer to a pending
  // request of this client (which stops being pending). Returns how many
  // samples were not ours or stale (foreign clients, expired requests).
  template <typename F>
  Result<int> TakeReplies(F&& on_reply) {
    int ignored = 0;
    auto taken = reader_.Take([&](const Rep& rep, const dds_sample_info_t&) {
      auto it = rep.client != nullptr && client_ == rep.client ? pending_.find(rep.seq) : pending_.end();
      if (it == pending_.end()) {
        ++ignored;
        return;
      }
      pending_.erase(it);
      on_reply(rep);
    });
    if (!taken.ok()) return taken.status();
    return ignored;
  }

  // Removes and calls on_timeout(sequence) for every request past its deadline at `now`.
  template <typename F>
  void Expire(dds_time_t now, F&& on_timeout) {
    for (auto it = pending_.begin(); it != pending_.end();) {
      if (it->second <= now) {
        const uint64_t seq = it->first;
        it = pending_.erase(it);
        on_timeout(seq);
      } else {
        ++it;
      }
    }
  }

  // The earliest deadline of the pending requests (DDS_NEVER: none).
  dds_time_t NextDeadline() const {
    dds_time_t t = DDS_NEVER;
    for (const auto& [seq, deadline] : pending_) t = std::min(t, deadline);
    return t;
  }
  size_t pending() const { return pending_.size(); }
  const std::string& client() const { return client_; }
  // Servers (request readers) currently matched.
  int ServersMatched() const { return writer_.Matched(); }
  // Servers able to answer this client (reply writers currently matched).
  int RepliersMatched() const { return reader_.Matched(); }
  dds_entity_t reply_reader() const { return reader_.get(); }
  WriterAdmission* reply_admission() const { return reader_.admission(); }

 private:
  ServiceClient(Writer<Req> w, Reader<Rep> r, std::string client)
      : writer_(std::move(w)), reader_(std::move(r)), client_(std::move(client)) {}
  Writer<Req> writer_;
  Reader<Rep> reader_;
  std::string client_;
  uint64_t last_sequence_ = 0;
  std::map<uint64_t, dds_time_t> pending_;  // sequence -> deadline
};

template <typename Req, typename Rep>
class ServiceServer {
 public:
  ServiceServer() = default;
  static Result<ServiceServer> Create(const Participant& p, const ServicePorts& ports) {
    NRMC_ASSIGN_OR_RETURN(auto r, Reader<Req>::Create(p, ports.request));
    AdmitTableWriter(&r);
    NRMC_ASSIGN_OR_RETURN(auto w, Writer<Rep>::Create(p, ports.reply));
    return ServiceServer(std::move(r), std::move(w));
  }

  // Answers every waiting request: handle(const Req&, Rep*) fills the reply
  // (its client and sequence are set here from the request) and returns OK,
  // or an error that stops serving (a transport failure, not a bad request:
  // a bad request gets a reply that says why). Returns the requests served.
  template <typename F>
  Result<int> Serve(F&& handle) {
    Status failed = Status::Ok();
    auto taken = reader_.Take([&](const Req& req, const dds_sample_info_t&) {
      if (!failed.ok()) return;
      Rep rep{};
      failed = handle(req, &rep);
      if (!failed.ok()) return;
      rep.client = req.client;  // points into the loan, valid during the write
      rep.seq = req.seq;
      failed = writer_.Write(rep);
    });
    if (!taken.ok()) return taken.status();
    if (!failed.ok()) return failed;
    return *taken;
  }
  dds_entity_t request_reader() const { return reader_.get(); }
  WriterAdmission* request_admission() const { return reader_.admission(); }
  // Clients able to hear a reply (reply readers currently matched).
  int ClientsMatched() const { return writer_.Matched(); }

 private:
  ServiceServer(Reader<Req> r, Writer<Rep> w) : reader_(std::move(r)), writer_(std::move(w)) {}
  Reader<Req> reader_;
  Writer<Rep> writer_;
};

}  // namespace nrmc::runtime
