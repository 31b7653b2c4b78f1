// What the integration tests of the learner's update service share
// (learner_service_test.cc, hostile_model_test.cc): the default run's learned
// model as a seeded store v1, the real manifold-learner process, and the
// test's side of the service (a model reader and an update client).
#pragma once

#include <algorithm>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/closed_loop.h"
#include "core/incremental_pca.h"
#include "process_util.h"
#include "runtime/messages.h"
#include "runtime/participant.h"
#include "runtime/service.h"
#include "runtime/types.h"
#include "storage/model_store.h"

namespace nrmc::itest {

using Client = runtime::ServiceClient<nrmc_model_UpdateRequest, nrmc_model_UpdateReply>;

// The default run's learning: a model and its training appearances.
struct Seed {
  Learning learning;
  Eigen::MatrixXd appearances;
};

inline const Seed& SeedModel() {
  static const Seed* seed = [] {
    auto learning = LearnFromReference(SimulationConfig{});
    EXPECT_TRUE(learning.ok()) << learning.status().ToString();
    auto* s = new Seed{std::move(learning).value(), {}};
    s->appearances = s->learning.appearances;
    return s;
  }();
  return *seed;
}

// Writes v1 (the seed model with its incremental-PCA state) into `dir`.
inline void StoreV1(const std::string& dir) {
  const Seed& seed = SeedModel();
  auto store = ModelStore::Open(dir);
  ASSERT_TRUE(store.ok()) << store.status().ToString();
  IncrementalPcaOptions options;
  options.forgetting = 0.5;
  IncrementalPca pca(static_cast<int>(seed.appearances.rows()), options);
  ASSERT_TRUE(pca.Update(seed.appearances).ok());
  const StoredModel m{.version = 1,
                      .origin = "seeded by the test",
                      .learned_frames = static_cast<uint64_t>(seed.appearances.cols()),
                      .dt = 0.01,
                      .model = seed.learning.model,
                      .pca = pca.state(),
                      .pca_options = pca.options()};
  ASSERT_TRUE(store->Save(m).ok());
}

inline std::string LearnerConfig(const TempDir& tmp) {
  const std::string path = tmp / "learner.pbtxt";
  WriteFile(path, "run { rate_hz: 100 learn_seconds: 10 }\nstore_dir: \"" + (tmp / "models") + "\"\n");
  return path;
}

inline std::unique_ptr<Process> StartLearner(const std::string& config, unsigned domain) {
  std::string error;
  auto p = Process::Start({ComponentBinary("manifold-learner"), "--config", config, "--domain", std::to_string(domain)},
                          &error);
  EXPECT_NE(p, nullptr) << error;
  return p;
}

// The test's side of the graph: a model reader and an update client.
class Peer {
 public:
  explicit Peer(unsigned domain) {
    // Named as the service's client component: its request writer carries that
    // identity, which the learner admits (docs/design.md, "Writer identity").
    auto p = runtime::Participant::Create(domain, "predictor");
    EXPECT_TRUE(p.ok()) << p.status().ToString();
    participant_.emplace(std::move(p).value());
    auto r = runtime::Reader<nrmc_model_AppearanceModel>::Create(
        *participant_, {runtime::topics::kModel, runtime::QosProfile::kLatched});
    EXPECT_TRUE(r.ok());
    model_r_ = std::move(r).value();
    auto c = Client::Create(*participant_, runtime::UpdateServicePorts(), "learner-service-test-client");
    EXPECT_TRUE(c.ok());
    client_ = std::move(c).value();
  }
  // Versions received on the model topic since the last call.
  std::vector<uint32_t> TakeVersions() {
    std::vector<uint32_t> v;
    (void)model_r_.Take([&](const nrmc_model_AppearanceModel& m, const dds_sample_info_t&) { v.push_back(m.version); });
    return v;
  }
  // Waits (at most timeout_s) for a model sample of `version`.
  bool WaitForVersion(uint32_t version, double timeout_s) {
    const auto start = Clock::now();
    while (SecondsSince(start) < timeout_s) {
      for (uint32_t v : TakeVersions()) {
        newest_ = std::max(newest_, v);
        if (v == version) return true;
      }
      dds_sleepfor(DDS_MSECS(5));
    }
    return false;
  }
  bool WaitForService(double timeout_s) {
    const auto start = Clock::now();
    while (SecondsSince(start) < timeout_s) {
      if (client_.ServersMatched() > 0 && client_.RepliersMatched() > 0) return true;
      dds_sleepfor(DDS_MSECS(5));
    }
    return false;
  }
  Client& client() { return client_; }
  uint32_t newest() const { return newest_; }
  void NoteVersions(const std::vector<uint32_t>& v) {
    for (uint32_t x : v) newest_ = std::max(newest_, x);
  }

 private:
  std::optional<runtime::Participant> participant_;
  runtime::Reader<nrmc_model_AppearanceModel> model_r_;
  Client client_;
  uint32_t newest_ = 0;
};

struct Reply {
  bool ok = false;
  std::string error;
  uint32_t version = 0;
};

// Sends one request (pending for timeout_s) and waits (at most wait_s) for its reply.
inline std::optional<Reply> Exchange(Peer* peer, nrmc_model_UpdateRequest* msg, double timeout_s, double wait_s) {
  auto seq = peer->client().Send(msg, timeout_s);
  EXPECT_TRUE(seq.ok());
  std::optional<Reply> reply;
  const auto start = Clock::now();
  while (!reply && SecondsSince(start) < wait_s) {
    auto n = peer->client().TakeReplies([&](const nrmc_model_UpdateReply& r) {
      reply = Reply{r.ok, r.error != nullptr ? r.error : "", r.version};
    });
    EXPECT_TRUE(n.ok());
    if (!reply) dds_sleepfor(DDS_MSECS(5));
  }
  return reply;
}

// Sends frames [first, first + m) of the seed's appearances as a request of dimension `dim`
// (the real D, or a wrong one with the values reshaped) based on `base_version`, the frames
// timed from `first_time` (< 0: their own times), and waits for the reply.
inline std::optional<Reply> Request(Peer* peer, int first, int m, int dim, double timeout_s, double wait_s,
                             uint32_t base_version = 1, double first_time = -1) {
  const Eigen::MatrixXd& a = SeedModel().appearances;
  Eigen::MatrixXd frames = a.middleCols(first, m);
  if (dim != frames.rows()) {
    Eigen::MatrixXd reshaped = Eigen::Map<Eigen::MatrixXd>(frames.data(), dim, frames.size() / dim);
    frames = reshaped;
  }
  Eigen::VectorXd times(frames.cols());
  for (Eigen::Index j = 0; j < times.size(); ++j)
    times(j) = first_time < 0 ? 0.01 * static_cast<double>(first + j) : first_time + 0.01 * static_cast<double>(j);
  runtime::UpdateRequestMsg msg(frames, times, base_version, 3.0, "integration test");
  return Exchange(peer, msg.msg(), timeout_s, wait_s);
}

inline std::vector<uint32_t> StoredVersions(const std::string& dir) {
  auto store = ModelStore::Open(dir);
  EXPECT_TRUE(store.ok());
  return store.ok() ? store->Versions() : std::vector<uint32_t>{};
}

}  // namespace nrmc::itest
