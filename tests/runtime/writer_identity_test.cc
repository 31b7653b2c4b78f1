// Writer identity (runtime/writer_identity.h, docs/design.md "Writer
// identity"): the user_data every writer carries, and a node's reader
// (MakeReader) that takes only the topic's table writer's samples, counting
// and naming the others once per writer.
//
// DDS domains: 210 TableReaderTakesOnlyTheTableWriter.
#include "runtime/writer_identity.h"

#include <unistd.h>

#include <functional>
#include <string>
#include <vector>

#include <dds/dds.h>
#include <gtest/gtest.h>

#include "runtime/builtin.h"
#include "runtime/participant.h"
#include "runtime/topic_table.h"
#include "runtime/types.h"

namespace nrmc::runtime {
namespace {

constexpr uint32_t kDomainTableReader = 210;

TEST(WriterIdentityTest, IdentityNamesTheComponentPidAndHost) {
  const std::string id = WriterIdentity("servo-controller");
  EXPECT_EQ(id.rfind("nrmc:component=servo-controller;pid=" + std::to_string(getpid()) + ";host=", 0), 0u) << id;
  EXPECT_EQ(IdentityComponent(id), "servo-controller");
  EXPECT_EQ(IdentityComponent("nrmc:component=predictor"), "predictor");
  EXPECT_EQ(IdentityComponent(""), "");
  EXPECT_EQ(IdentityComponent("component=servo-controller"), "");
  EXPECT_EQ(IdentityComponent(std::string("nrmc:component=\0x;", 18)), std::string("\0x", 2));
}

TEST(WriterIdentityTest, OnlyTheTableWriterIsAllowed) {
  EXPECT_TRUE(WriterAllowed("servo-controller", "servo-controller"));
  EXPECT_FALSE(WriterAllowed("servo-controller", "predictor"));
  EXPECT_FALSE(WriterAllowed("servo-controller", ""));
  EXPECT_FALSE(WriterAllowed("servo-controller", "servo-controller2"));
  // The status topic: any writer of the table, nothing else.
  for (const char* c : {"camera-sim", "feature-tracker", "manifold-learner", "predictor", "servo-controller"})
    EXPECT_TRUE(WriterAllowed(kEveryComponent, c)) << c;
  EXPECT_FALSE(WriterAllowed(kEveryComponent, "nrmc-replay"));
  EXPECT_FALSE(WriterAllowed(kEveryComponent, kEveryComponent));
  EXPECT_FALSE(WriterAllowed(kEveryComponent, ""));
}

bool WaitFor(const std::function<bool()>& done) {
  const dds_time_t end = dds_time() + DDS_SECS(10);
  while (!done()) {
    if (dds_time() >= end) return false;
    dds_sleepfor(DDS_MSECS(10));
  }
  return true;
}

nrmc_control_Twist Twist(uint64_t frame) {
  nrmc_control_Twist t{};
  t.frame = frame;
  return t;
}

// The servo's writer, a stray second publisher (its own participant, no
// identity of the servo) and one that claims the predictor: the camera's
// twist reader takes the servo's samples only.
TEST(WriterIdentityTest, TableReaderTakesOnlyTheTableWriter) {
  auto camera = Participant::Create(kDomainTableReader, "camera-sim");
  auto servo = Participant::Create(kDomainTableReader, "servo-controller");
  auto stray = Participant::Create(kDomainTableReader, "intruder");
  ASSERT_TRUE(camera.ok() && servo.ok() && stray.ok());
  const RunQos run;
  auto reader = MakeReader<nrmc_control_Twist>(*camera, topics::kTwist, run);
  ASSERT_TRUE(reader.ok()) << reader.status().message();
  std::vector<std::pair<std::string, bool>> refusals;
  reader->admission()->set_sink([&](const std::string& w, bool new_writer) { refusals.emplace_back(w, new_writer); });
  auto real = MakeWriter<nrmc_control_Twist>(*servo, topics::kTwist, run);
  auto foreign = MakeWriter<nrmc_control_Twist>(*stray, topics::kTwist, run);
  auto port = PortFor(topics::kTwist, run);
  ASSERT_TRUE(port.ok());
  auto claims_predictor = Writer<nrmc_control_Twist>::Create(*stray, *port, "predictor");
  ASSERT_TRUE(real.ok() && foreign.ok() && claims_predictor.ok());
  ASSERT_TRUE(WaitFor([&] { return reader->Matched() == 3; })) << reader->Matched();

  // Keep-last 1 per instance: one write, one take, each time.
  std::vector<uint64_t> got;
  auto write_and_take = [&](Writer<nrmc_control_Twist>& w, uint64_t frame) {
    ASSERT_TRUE(w.Write(Twist(frame)).ok());
    const size_t before = refusals.size() + got.size();
    ASSERT_TRUE(WaitFor([&] {
      auto n = reader->Take([&](const nrmc_control_Twist& t, const dds_sample_info_t&) { got.push_back(t.frame); });
      EXPECT_TRUE(n.ok());
      return refusals.size() + got.size() > before;
    })) << "frame " << frame << " never taken nor refused";
  };
  write_and_take(*real, 1);
  write_and_take(*foreign, 1000000000);
  write_and_take(*foreign, 1000000001);
  write_and_take(*claims_predictor, 7);
  write_and_take(*real, 2);
  EXPECT_EQ(got, (std::vector<uint64_t>{1, 2}));
  EXPECT_EQ(reader->admission()->refused(), 3u);
  ASSERT_EQ(refusals.size(), 3u);
  // Named once per new writer: its GUID, its host, what it claimed.
  EXPECT_TRUE(refusals[0].second);
  EXPECT_FALSE(refusals[1].second);
  EXPECT_TRUE(refusals[2].second);
  for (const auto& [w, first] : refusals) {
    EXPECT_NE(w.find("nrmc/control/twist: refused a sample from writer "), std::string::npos) << w;
    EXPECT_NE(w.find("of participant "), std::string::npos) << w;
    EXPECT_NE(w.find("on host " + LocalHostName()), std::string::npos) << w;
    EXPECT_NE(w.find("the topic's writer is servo-controller"), std::string::npos) << w;
  }
  EXPECT_NE(refusals[0].first.find("identity \"nrmc:component=intruder;"), std::string::npos) << refusals[0].first;
  EXPECT_NE(refusals[2].first.find("identity \"nrmc:component=predictor;"), std::string::npos) << refusals[2].first;
}

}  // namespace
}  // namespace nrmc::runtime
