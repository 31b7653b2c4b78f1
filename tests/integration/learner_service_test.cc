// The manifold learner's update service and model store, with the real
// manifold-learner process and this test as the client:
//  - a model store seeded with v1: the learner restores and publishes it;
//  - a malformed request (wrong dimension) is answered with the reason and
//    changes nothing (no new version on the topic, nothing new on disk);
//  - a good request gives v2: replied, published, stored;
//  - a request to a stopped (SIGSTOP) learner times out at the caller, and
//    its late reply is ignored;
//  - SIGKILL and restart: v2 (the newest) is restored; a truncated newest file
//    is rejected with a message naming it and the previous version is used;
//  - the learner SIGKILLed at random moments while it stores an update: after
//    a restart the restored version is never older than the newest version
//    that was published (no published model is lost), and no file is rejected.
//
// DDS domains (one per test; every integration test has its own, 100..229):
//   174 ServiceRoundTripStoreAndRestore
//   175 KilledDuringAnUpdateLosesNoPublishedModel
#include <signal.h>

#include <cstdio>
#include <filesystem>
#include <random>
#include <regex>
#include <string>

#include <gtest/gtest.h>

#include "model_service_util.h"

namespace nrmc::itest {
namespace {

constexpr unsigned kDomainService = 174;
constexpr unsigned kDomainKilled = 175;

TEST(LearnerServiceTest, ServiceRoundTripStoreAndRestore) {
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  StoreV1(tmp / "models");
  const std::string config = LearnerConfig(tmp);
  Peer peer(kDomainService);
  auto learner = StartLearner(config, kDomainService);
  ASSERT_NE(learner, nullptr);
  ASSERT_TRUE(learner->WaitForLine("model v1 restored from the model store", 20).has_value())
      << Tail(learner->lines());
  ASSERT_TRUE(peer.WaitForVersion(1, 10)) << "v1 not published";
  ASSERT_TRUE(peer.WaitForService(10)) << "the update service is not matched";

  // Wrong dimension: refused with the reason, nothing changes.
  auto bad = Request(&peer, 0, 300, 6, 5.0, 10.0);
  ASSERT_TRUE(bad.has_value()) << "no reply to the malformed request";
  EXPECT_FALSE(bad->ok);
  EXPECT_NE(bad->error.find("dimension 6 does not match the model's 8"), std::string::npos) << bad->error;
  EXPECT_EQ(bad->version, 1u);
  learner->ReadFor(0.3);
  EXPECT_TRUE(peer.TakeVersions().empty()) << "a refused request published a model";
  EXPECT_EQ(StoredVersions(tmp / "models"), std::vector<uint32_t>({1}));

  // A good request: v2 replied, published, stored.
  auto good = Request(&peer, 200, 400, 8, 5.0, 10.0);
  ASSERT_TRUE(good.has_value()) << "no reply\n" << Tail(learner->lines());
  EXPECT_TRUE(good->ok) << good->error;
  EXPECT_EQ(good->version, 2u);
  EXPECT_TRUE(peer.WaitForVersion(2, 5)) << "v2 not published";
  EXPECT_EQ(StoredVersions(tmp / "models"), std::vector<uint32_t>({1, 2}));
  EXPECT_TRUE(learner->WaitForLine("model v2 published (update 1 from learner-service-test-client#2", 5).has_value())
      << Tail(learner->lines());

  // A stopped learner: the caller times out; the late reply (after SIGCONT) is ignored.
  // (Based on v2, its frames timed after the last update's by more than min_interval_s.)
  ASSERT_EQ(kill(learner->pid(), SIGSTOP), 0);
  auto timed_out = Request(&peer, 100, 300, 8, 0.5, 1.5, 2, 7.0);
  EXPECT_FALSE(timed_out.has_value()) << "a stopped learner replied";
  std::vector<uint64_t> expired;
  peer.client().Expire(dds_time(), [&](uint64_t seq) { expired.push_back(seq); });
  EXPECT_EQ(expired, std::vector<uint64_t>({3}));
  ASSERT_EQ(kill(learner->pid(), SIGCONT), 0);
  EXPECT_TRUE(peer.WaitForVersion(3, 10)) << "the resumed learner did not apply the late request";
  int stale = 0;
  for (int i = 0; i < 100 && stale == 0; ++i) {
    auto n = peer.client().TakeReplies([&](const nrmc_model_UpdateReply&) { ADD_FAILURE() << "stale reply taken"; });
    ASSERT_TRUE(n.ok());
    stale += *n;
    dds_sleepfor(DDS_MSECS(10));
  }
  EXPECT_EQ(stale, 1) << "the late reply should arrive and be ignored";

  // SIGKILL and restart: the newest version (v3) is restored and published again.
  learner->KillGroup();
  learner = StartLearner(config, kDomainService);
  ASSERT_TRUE(learner->WaitForLine("model v3 restored from the model store", 20).has_value())
      << Tail(learner->lines());
  EXPECT_TRUE(peer.WaitForVersion(3, 10));

  // A truncated newest file: rejected, named, and v2 is used.
  learner->KillGroup();
  const std::string newest = tmp / "models/model-0000000003.nrmcm";
  ASSERT_TRUE(std::filesystem::exists(newest));
  std::filesystem::resize_file(newest, std::filesystem::file_size(newest) / 2);
  learner = StartLearner(config, kDomainService);
  const auto rejected = learner->WaitForLine("model store: rejected", 20);
  ASSERT_TRUE(rejected.has_value()) << Tail(learner->lines());
  EXPECT_NE(rejected->find("model-0000000003.nrmcm"), std::string::npos) << *rejected;
  EXPECT_NE(rejected->find("truncated"), std::string::npos) << *rejected;
  ASSERT_TRUE(learner->WaitForLine("model v2 restored from the model store", 20).has_value())
      << Tail(learner->lines());
  EXPECT_TRUE(peer.WaitForVersion(2, 10));
  EXPECT_TRUE(std::filesystem::exists(newest)) << "the rejected file is kept for inspection";
}

TEST(LearnerServiceTest, KilledDuringAnUpdateLosesNoPublishedModel) {
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  StoreV1(tmp / "models");
  const std::string config = LearnerConfig(tmp);
  Peer peer(kDomainKilled);
  std::mt19937 rng(5);
  // The update takes ~50-300 ms here (period re-estimate and refinement); the store write well under 1 ms
  // at D = 8 (tests/storage kills writes of a 1 MB model mid-way).
  std::uniform_int_distribution<int> delay_us(0, 300000);
  int killed_mid_update = 0;
  for (int round = 0; round < 8; ++round) {
    auto learner = StartLearner(config, kDomainKilled);
    ASSERT_NE(learner, nullptr);
    const auto restored = learner->WaitForLine("restored from the model store", 20);
    ASSERT_TRUE(restored.has_value()) << Tail(learner->lines());
    EXPECT_EQ(FindLine(learner->lines(), "rejected"), -1) << Tail(learner->lines());
    std::smatch m;
    ASSERT_TRUE(std::regex_search(*restored, m, std::regex("model v([0-9]+) restored"))) << *restored;
    const uint32_t restored_version = static_cast<uint32_t>(std::stoul(m[1].str()));
    // Every version that was ever published is still there after the kill.
    EXPECT_GE(restored_version, peer.newest()) << "round " << round << ": a published model was lost";
    ASSERT_TRUE(peer.WaitForVersion(restored_version, 10));
    // The killed learner's endpoints stay matched until their lease ends: give the new one's discovery time.
    learner->ReadFor(0.5);
    ASSERT_TRUE(peer.WaitForService(10));
    // A request, then SIGKILL at a random moment while the learner updates and stores.
    const Eigen::MatrixXd& a = SeedModel().appearances;
    Eigen::VectorXd times(600);
    for (int j = 0; j < 600; ++j) times(j) = 0.01 * j;
    runtime::UpdateRequestMsg msg(a.middleCols(100, 600), times, restored_version, 3.0, "kill test");
    ASSERT_TRUE(peer.client().Send(msg.msg(), 5.0).ok());
    const int us = delay_us(rng);
    dds_sleepfor(DDS_USECS(us));
    learner->KillGroup();
    const std::vector<uint32_t> seen = peer.TakeVersions();
    peer.NoteVersions(seen);
    const bool published = !seen.empty();
    killed_mid_update += !published;
    std::printf("[integration] round %d: killed after %d us; restored v%u before; %s\n", round, us, restored_version,
                published ? "the update was published" : "killed before publishing");
  }
  auto learner = StartLearner(config, kDomainKilled);
  const auto restored = learner->WaitForLine("restored from the model store", 20);
  ASSERT_TRUE(restored.has_value()) << Tail(learner->lines());
  EXPECT_EQ(FindLine(learner->lines(), "rejected"), -1) << Tail(learner->lines());
  std::smatch m;
  ASSERT_TRUE(std::regex_search(*restored, m, std::regex("model v([0-9]+) restored"))) << *restored;
  EXPECT_GE(static_cast<uint32_t>(std::stoul(m[1].str())), peer.newest());
  std::printf("[integration] %d of 8 kills came before the update was published; newest published v%u\n",
              killed_mid_update, peer.newest());
}

}  // namespace
}  // namespace nrmc::itest
