// Request/reply (runtime/service.h) on real DDS over loopback with the update
// service's types: a round trip, correlation by (client, seq) with two
// clients on the same topics, a timeout with no server, a stale reply after
// the timeout, and the checks on a received update request.
#include "runtime/service.h"

#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <dds/dds.h>
#include <gtest/gtest.h>

#include "runtime/messages.h"
#include "runtime/participant.h"
#include "runtime/types.h"

namespace nrmc::runtime {
namespace {

constexpr uint32_t kDomainRoundTrip = 70;  // two clients, one server
constexpr uint32_t kDomainTimeout = 71;    // no server, then a late one

using Client = ServiceClient<nrmc_model_UpdateRequest, nrmc_model_UpdateReply>;
using Server = ServiceServer<nrmc_model_UpdateRequest, nrmc_model_UpdateReply>;

ServicePorts Ports() {
  return {{"nrmc/test/update_request", QosProfile::kStream, QosParams{8}},
          {"nrmc/test/update_reply", QosProfile::kStream, QosParams{8}}};
}

template <typename E>
E Must(Result<E> r, const char* what) {
  EXPECT_TRUE(r.ok()) << what << ": " << r.status().message();
  return std::move(r).value();
}

bool WaitFor(const std::function<bool()>& done, dds_duration_t timeout = DDS_SECS(5)) {
  const dds_time_t end = dds_time() + timeout;
  while (!done()) {
    if (dds_time() >= end) return false;
    dds_sleepfor(DDS_MSECS(5));
  }
  return true;
}

// Six rows: the smallest dimension a request may have (three points).
UpdateRequestMsg MakeRequest(int frames, double first_value) {
  Eigen::MatrixXd a(6, frames);
  Eigen::VectorXd t(frames);
  for (int j = 0; j < frames; ++j) {
    a.col(j).setConstant(first_value + j);
    t(j) = 0.01 * j;
  }
  return UpdateRequestMsg(a, t, 3, 2.5, "test");
}

// A server whose reply reports the request's frame count and first value as the "version".
Status Answer(const nrmc_model_UpdateRequest& req, nrmc_model_UpdateReply* rep) {
  auto frames = FromMsg(req);
  rep->ok = frames.ok();
  rep->error = const_cast<char*>(frames.ok() ? "" : "bad request");
  rep->version = frames.ok() ? static_cast<uint32_t>(frames->appearances(0, 0)) : 0;
  rep->k = frames.ok() ? static_cast<int32_t>(frames->appearances.cols()) : 0;
  return Status::Ok();
}

TEST(ServiceTest, RepliesReachOnlyTheirClient) {
  auto pc = Must(Participant::Create(kDomainRoundTrip, "predictor"), "participant");
  auto ps = Must(Participant::Create(kDomainRoundTrip, "manifold-learner"), "participant");
  Client a = Must(Client::Create(pc, Ports(), "client-a"), "client a");
  Client b = Must(Client::Create(pc, Ports(), "client-b"), "client b");
  Server server = Must(Server::Create(ps, Ports()), "server");
  // Both directions are volatile: requests need the server's reader, replies the clients' readers.
  ASSERT_TRUE(WaitFor([&] { return a.ServersMatched() > 0 && b.ServersMatched() > 0 && server.ClientsMatched() == 2; }));
  UpdateRequestMsg ra = MakeRequest(20, 100), rb = MakeRequest(30, 200);
  const uint64_t sa = Must(a.Send(ra.msg(), 5.0), "send a");
  const uint64_t sb = Must(b.Send(rb.msg(), 5.0), "send b");
  EXPECT_EQ(sa, 1u);
  EXPECT_EQ(sb, 1u);  // same sequence, different client: still told apart
  int served = 0;
  ASSERT_TRUE(WaitFor([&] {
    served += Must(server.Serve(Answer), "serve");
    return served == 2;
  }));
  std::vector<uint32_t> got_a, got_b;
  int ignored_a = 0, ignored_b = 0;
  ASSERT_TRUE(WaitFor([&] {
    ignored_a += Must(a.TakeReplies([&](const nrmc_model_UpdateReply& r) { got_a.push_back(r.version); }), "take a");
    ignored_b += Must(b.TakeReplies([&](const nrmc_model_UpdateReply& r) { got_b.push_back(r.version); }), "take b");
    return got_a.size() == 1 && got_b.size() == 1;
  }));
  EXPECT_EQ(got_a[0], 100u);
  EXPECT_EQ(got_b[0], 200u);
  EXPECT_EQ(a.pending(), 0u);
  EXPECT_EQ(b.pending(), 0u);
  // Each client saw the other's reply and ignored it.
  EXPECT_EQ(ignored_a, 1);
  EXPECT_EQ(ignored_b, 1);
}

TEST(ServiceTest, TimeoutWithoutServerAndStaleReplyIgnored) {
  auto pc = Must(Participant::Create(kDomainTimeout, "predictor"), "participant");
  Client c = Must(Client::Create(pc, Ports(), "client-timeout"), "client");
  UpdateRequestMsg r = MakeRequest(10, 1);
  const dds_time_t before = dds_time();
  const uint64_t seq = Must(c.Send(r.msg(), 0.2), "send");
  EXPECT_EQ(c.pending(), 1u);
  EXPECT_GE(c.NextDeadline(), before + DDS_MSECS(200));
  std::vector<uint64_t> expired;
  c.Expire(before, [&](uint64_t s) { expired.push_back(s); });
  EXPECT_TRUE(expired.empty()) << "expired before its deadline";
  dds_sleepfor(DDS_MSECS(250));
  c.Expire(dds_time(), [&](uint64_t s) { expired.push_back(s); });
  ASSERT_EQ(expired.size(), 1u);
  EXPECT_EQ(expired[0], seq);
  EXPECT_EQ(c.pending(), 0u);
  EXPECT_EQ(c.NextDeadline(), DDS_NEVER);

  // A server that answers late (here: a reply to the expired sequence) is ignored.
  auto ps = Must(Participant::Create(kDomainTimeout, "manifold-learner"), "participant");
  Server server = Must(Server::Create(ps, Ports()), "server");
  ASSERT_TRUE(WaitFor([&] { return c.ServersMatched() > 0 && server.ClientsMatched() > 0; }));
  UpdateRequestMsg again = MakeRequest(10, 7);
  const uint64_t seq2 = Must(c.Send(again.msg(), 5.0), "send 2");
  EXPECT_EQ(seq2, seq + 1);
  // Simulate the late reply to `seq` by serving a forged request with the old sequence first.
  {
    auto forged = Must(Writer<nrmc_model_UpdateRequest>::Create(pc, Ports().request), "forged writer");
    ASSERT_TRUE(WaitFor([&] { return forged.Matched() > 0; }));
    UpdateRequestMsg old = MakeRequest(10, 1);
    old.msg()->client = const_cast<char*>("client-timeout");
    old.msg()->seq = seq;
    ASSERT_TRUE(forged.Write(*old.msg()).ok());
    int served = 0;
    ASSERT_TRUE(WaitFor([&] {
      served += Must(server.Serve(Answer), "serve");
      return served == 2;
    }));
  }
  std::vector<uint32_t> got;
  int ignored = 0;
  ASSERT_TRUE(WaitFor([&] {
    ignored += Must(c.TakeReplies([&](const nrmc_model_UpdateReply& rep) { got.push_back(rep.version); }), "take");
    return got.size() == 1 && ignored == 1;
  }));
  EXPECT_EQ(got[0], 7u);
}

TEST(UpdateRequestMsgTest, RoundTripAndHostileRequests) {
  UpdateRequestMsg m = MakeRequest(5, 2);
  auto ok = FromMsg(*m.msg());
  ASSERT_TRUE(ok.ok()) << ok.status().message();
  EXPECT_EQ(ok->appearances.rows(), 6);
  EXPECT_EQ(ok->appearances.cols(), 5);
  EXPECT_EQ(ok->appearances(0, 4), 6.0);
  EXPECT_EQ(ok->base_version, 3u);

  auto expect_error = [](nrmc_model_UpdateRequest r, const std::string& needle) {
    auto got = FromMsg(r);
    ASSERT_FALSE(got.ok()) << needle;
    EXPECT_NE(got.status().message().find(needle), std::string::npos) << got.status().message();
  };
  nrmc_model_UpdateRequest r = *m.msg();
  r.dim = 3;
  expect_error(r, "dim 3");
  r = *m.msg();
  r.dim = 8;  // 8 x 5 != 30 values
  expect_error(r, "30 appearance values for dim 8 x 5 frames");
  r = *m.msg();
  r.dim = 2000000;  // huge dim x frames must not wrap around
  expect_error(r, "for dim 2000000");
  r = *m.msg();
  r.times._length = 0;
  expect_error(r, "no frames");
  std::vector<double> times = {0, 0.01, 0.01, 0.03, 0.04};
  r = *m.msg();
  r.times._buffer = times.data();
  expect_error(r, "times[2]");
  std::vector<double> bad(30, 1.0);
  bad[7] = std::numeric_limits<double>::quiet_NaN();
  r = *m.msg();
  r.appearances._buffer = bad.data();
  expect_error(r, "appearances[7] is not finite");
}

}  // namespace
}  // namespace nrmc::runtime
