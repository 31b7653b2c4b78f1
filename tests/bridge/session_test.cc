// One client's protocol state in nrmc-bridge (bridge/session.h): subscribe and
// unsubscribe change it; every malformed, unoffered or inconsistent message
// gets an error status naming what was wrong and changes nothing.
#include "bridge/session.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "bridge/channels.h"

namespace nrmc::bridge {
namespace {

using Json = nlohmann::json;

// The one error status of `out` (its message), or "" with a test failure.
std::string OneError(const Session::Outcome& out) {
  EXPECT_EQ(out.replies.size(), 1u);
  if (out.replies.size() != 1) return "";
  const Json j = Json::parse(out.replies[0], nullptr, false);
  EXPECT_FALSE(j.is_discarded());
  EXPECT_EQ(j["op"], "status");
  EXPECT_EQ(j["level"], 2);
  return j["message"].get<std::string>();
}

TEST(BridgeSessionTest, SubscribeAndUnsubscribe) {
  Session s;
  Session::Outcome out =
      s.OnText(R"({"op":"subscribe","subscriptions":[{"id":0,"channelId":1},{"id":7,"channelId":13}]})");
  EXPECT_TRUE(out.replies.empty());
  EXPECT_EQ(out.subscribed, (std::vector<uint32_t>{1, 13}));
  EXPECT_EQ(s.SubscriptionOn(1), 0u);
  EXPECT_EQ(s.SubscriptionOn(13), 7u);
  EXPECT_EQ(s.SubscriptionOn(2), std::nullopt);
  out = s.OnText(R"({"op":"unsubscribe","subscriptionIds":[0]})");
  EXPECT_TRUE(out.replies.empty());
  EXPECT_EQ(out.unsubscribed, (std::vector<uint32_t>{1}));
  EXPECT_EQ(out.ended, (std::vector<uint32_t>{0}));
  EXPECT_EQ(s.SubscriptionOn(1), std::nullopt);
  // The id may be reused after the unsubscribe.
  out = s.OnText(R"({"op":"subscribe","subscriptions":[{"id":0,"channelId":2}]})");
  EXPECT_TRUE(out.replies.empty());
  EXPECT_EQ(s.subscriptions(), 2u);
  EXPECT_EQ(s.End(), (std::vector<uint32_t>{2, 13}));  // by subscription id
  EXPECT_EQ(s.subscriptions(), 0u);
}

TEST(BridgeSessionTest, EveryBadMessageGetsAStatusAndChangesNothing) {
  Session s;
  ASSERT_TRUE(s.OnText(R"({"op":"subscribe","subscriptions":[{"id":3,"channelId":11}]})").replies.empty());
  const std::string big_channel = std::to_string(Channels().size() + 1);
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"", "not JSON"},
      {"{\"op\":", "not JSON"},
      {std::string("\xff\xfe{}", 4), "not JSON"},
      {"[1,2]", "a JSON object with a string \"op\""},
      {"\"subscribe\"", "a JSON object with a string \"op\""},
      {R"({"subscriptions":[]})", "a JSON object with a string \"op\""},
      {R"({"op":null})", "a JSON object with a string \"op\""},
      {R"({"op":"bogus"})", "unknown op \"bogus\""},
      {R"({"op":"setParameters","parameters":[]})", "not offered"},
      {R"({"op":"advertise","channels":[]})", "not offered"},
      {R"({"op":"fetchAsset","uri":"x","requestId":1})", "not offered"},
      {R"({"op":"subscribe"})", "no \"subscriptions\" array"},
      {R"({"op":"subscribe","subscriptions":{}})", "no \"subscriptions\" array"},
      {R"({"op":"subscribe","subscriptions":[5]})", "subscriptions[0] is not"},
      {R"({"op":"subscribe","subscriptions":[{"id":1}]})", "subscriptions[0] is not"},
      {R"({"op":"subscribe","subscriptions":[{"id":-1,"channelId":1}]})", "subscriptions[0] is not"},
      {R"({"op":"subscribe","subscriptions":[{"id":1.5,"channelId":1}]})", "subscriptions[0] is not"},
      {R"({"op":"subscribe","subscriptions":[{"id":4294967296,"channelId":1}]})", "subscriptions[0] is not"},
      {R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":"1"}]})", "subscriptions[0] is not"},
      {R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":0}]})", "no channel 0"},
      {R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":)" + big_channel + "}]}", "no channel " + big_channel},
      {R"({"op":"subscribe","subscriptions":[{"id":3,"channelId":1}]})", "subscription id 3 is in use"},
      {R"({"op":"subscribe","subscriptions":[{"id":4,"channelId":11}]})",
       "channel 11 (" + Channels()[10].topic + ") is subscribed already"},
      {R"({"op":"unsubscribe"})", "no \"subscriptionIds\" array"},
      {R"({"op":"unsubscribe","subscriptionIds":[99]})", "no subscription 99"},
      {R"({"op":"unsubscribe","subscriptionIds":["3"]})", "is not a uint32"},
      {std::string(1 << 16, '['), "not JSON"},
  };
  for (const auto& [text, want] : bad) {
    SCOPED_TRACE(text.substr(0, 80));
    const Session::Outcome out = s.OnText(text);
    EXPECT_NE(OneError(out).find(want), std::string::npos) << OneError(out);
    EXPECT_TRUE(out.subscribed.empty());
    EXPECT_TRUE(out.unsubscribed.empty());
    EXPECT_EQ(s.subscriptions(), 1u);
    EXPECT_EQ(s.SubscriptionOn(11), 3u);
  }
  for (const std::string& data : {std::string(), std::string("\x01\x05\x00\x00\x00zz", 7), std::string("\x02", 1)}) {
    const Session::Outcome out = s.OnBinary(data);
    EXPECT_NE(OneError(out).find("binary message"), std::string::npos);
    EXPECT_EQ(s.subscriptions(), 1u);
  }
  // Entries of one message are taken one by one: the good one applies, the bad one is reported.
  const Session::Outcome mixed =
      s.OnText(R"({"op":"subscribe","subscriptions":[{"id":8,"channelId":9999},{"id":9,"channelId":2}]})");
  EXPECT_NE(OneError(mixed).find("no channel 9999"), std::string::npos);
  EXPECT_EQ(mixed.subscribed, (std::vector<uint32_t>{2}));
}

TEST(BridgeSessionTest, ExcerptKeepsPrintableAsciiOnly) {
  EXPECT_EQ(Excerpt("abc"), "abc");
  EXPECT_EQ(Excerpt(std::string("a\n\xff"
                                "b",
                                4)),
            "a??b");
  EXPECT_EQ(Excerpt(std::string(100, 'x'), 10), std::string(10, 'x') + "...");
}

}  // namespace
}  // namespace nrmc::bridge
