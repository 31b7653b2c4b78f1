// The channel table of nrmc-bridge (bridge/channels.h): every topic of the
// topic table advertised with its IDL type and self-contained IDL text (the
// recordings' schemas), then the Foxglove views with theirs and the table
// topics they are made from; the advertise, serverInfo, status and Message
// Data messages as the protocol (foxglove.websocket.v1) lays them out.
#include "bridge/channels.h"

#include <gtest/gtest.h>

#include <cstring>
#include <nlohmann/json.hpp>
#include <set>

#include "foxglove/views.h"
#include "idl_text.h"
#include "runtime/topic_table.h"

namespace nrmc::bridge {
namespace {

using Json = nlohmann::json;

TEST(BridgeChannelsTest, EveryTableTopicThenEveryViewWithItsSchema) {
  const std::vector<runtime::TopicInfo>& topics = runtime::KnownTopics();
  const std::vector<foxglove::ViewInfo>& views = foxglove::Views();
  const std::vector<Channel>& channels = Channels();
  ASSERT_EQ(channels.size(), topics.size() + views.size());
  for (size_t i = 0; i < topics.size(); ++i) {
    const Channel& c = channels[i];
    SCOPED_TRACE(topics[i].name);
    EXPECT_EQ(c.id, i + 1);
    EXPECT_FALSE(c.is_view);
    EXPECT_EQ(c.topic, topics[i].name);
    EXPECT_EQ(c.schema_name, topics[i].type_name());
    EXPECT_EQ(c.schema, idl::TypeIdl(topics[i].type_name()));
    EXPECT_NE(c.schema.find("struct " + c.schema_name.substr(c.schema_name.rfind(':') + 1)), std::string::npos);
    EXPECT_EQ(c.schema.find("#include"), std::string::npos) << "not self-contained";
    ASSERT_EQ(c.sources.size(), 1u);
    EXPECT_EQ(c.sources[0], &topics[i]);
    EXPECT_EQ(TopicChannel(topics[i].name), &c);
    EXPECT_EQ(FindChannel(c.id), &c);
  }
  for (size_t k = 0; k < views.size(); ++k) {
    const Channel& c = channels[topics.size() + k];
    SCOPED_TRACE(views[k].topic);
    EXPECT_TRUE(c.is_view);
    EXPECT_EQ(c.view, views[k].id);
    EXPECT_EQ(&ViewChannel(views[k].id), &c);
    EXPECT_EQ(c.topic, views[k].topic);
    EXPECT_EQ(c.schema_name, views[k].schema_name);
    EXPECT_EQ(c.schema, views[k].schema_text);
    // The view's sources are table topics (foxglove/views.cc names them without the table).
    const std::vector<std::string>& sources = foxglove::ViewSources(views[k].id);
    ASSERT_EQ(c.sources.size(), sources.size());
    for (size_t j = 0; j < sources.size(); ++j) {
      ASSERT_NE(c.sources[j], nullptr) << sources[j] << " is not a topic of the table";
      EXPECT_EQ(c.sources[j]->name, sources[j]);
      EXPECT_TRUE(foxglove::FeedsViews(sources[j]));
    }
    EXPECT_EQ(TopicChannel(views[k].topic), nullptr);
  }
  EXPECT_EQ(FindChannel(0), nullptr);
  EXPECT_EQ(FindChannel(channels.size() + 1), nullptr);
  // The image's views need the image reader; the twist feeds none.
  EXPECT_EQ(ViewChannel(foxglove::ViewId::kImage).sources[0]->name, std::string(runtime::topics::kImage));
  EXPECT_EQ(ViewChannel(foxglove::ViewId::kPose).sources[0]->name, std::string(runtime::topics::kImage));
  EXPECT_FALSE(foxglove::FeedsViews(runtime::topics::kTwist));
}

TEST(BridgeChannelsTest, AdvertiseListsEveryChannelAsTheProtocolSays) {
  const Json a = Json::parse(AdvertiseJson(), nullptr, false);
  ASSERT_FALSE(a.is_discarded());
  EXPECT_EQ(a["op"], "advertise");
  ASSERT_TRUE(a["channels"].is_array());
  ASSERT_EQ(a["channels"].size(), Channels().size());
  std::set<uint64_t> ids;
  for (size_t i = 0; i < Channels().size(); ++i) {
    const Json& j = a["channels"][i];
    const Channel& c = Channels()[i];
    EXPECT_EQ(j["id"].get<uint64_t>(), c.id);
    EXPECT_EQ(j["topic"], c.topic);
    EXPECT_EQ(j["encoding"], "cdr");
    EXPECT_EQ(j["schemaName"], c.schema_name);
    EXPECT_EQ(j["schema"], c.schema);  // escaped and read back unchanged
    EXPECT_EQ(j["schemaEncoding"], "omgidl");
    ids.insert(c.id);
  }
  EXPECT_EQ(ids.size(), Channels().size());

  const Json info = Json::parse(ServerInfoJson(70, "123"), nullptr, false);
  ASSERT_FALSE(info.is_discarded());
  EXPECT_EQ(info["op"], "serverInfo");
  EXPECT_EQ(info["name"], "nrmc-bridge");
  EXPECT_TRUE(info["capabilities"].is_array());
  EXPECT_TRUE(info["capabilities"].empty());
  EXPECT_EQ(info["metadata"]["dds_domain"], "70");
  EXPECT_EQ(info["sessionId"], "123");

  const Json st = Json::parse(StatusJson(kError, "bad \"x\"\n"), nullptr, false);
  ASSERT_FALSE(st.is_discarded());
  EXPECT_EQ(st["op"], "status");
  EXPECT_EQ(st["level"], 2);
  EXPECT_EQ(st["message"], "bad \"x\"\n");
}

TEST(BridgeChannelsTest, MessageDataFrame) {
  const std::string m = MessageData(0x01020304u, 0x1122334455667788ull, std::string_view("\x00\x01\x00\x00xyz", 7));
  ASSERT_EQ(m.size(), kMessageDataHeader + 7);
  EXPECT_EQ(m[0], 0x01);
  const uint8_t sub[4] = {0x04, 0x03, 0x02, 0x01};  // little-endian
  EXPECT_EQ(std::memcmp(m.data() + 1, sub, 4), 0);
  const uint8_t ts[8] = {0x88, 0x77, 0x66, 0x55, 0x44, 0x33, 0x22, 0x11};
  EXPECT_EQ(std::memcmp(m.data() + 5, ts, 8), 0);
  EXPECT_EQ(m.substr(kMessageDataHeader), std::string("\x00\x01\x00\x00xyz", 7));
}

}  // namespace
}  // namespace nrmc::bridge
