// Hostile models and update requests from a foreign participant (the test),
// into the real processes (docs/design.md, "Model update", "Model checks"):
//  - the probe's six forged update requests made the learner publish and store
//    six versions: now one update per base version and min_interval_s, a
//    replay or a request of the wrong content is refused with its reason and
//    counted, the store holds no version that was refused, and a restarted
//    learner restores the last good one;
//  - the probe's foreign model with a higher version was adopted by the
//    predictor and blocked every later real version, and a 100 000-knot model
//    stalled it: in a running lockstep graph such models (and NaN, unordered,
//    huge and replayed ones) are refused and counted, every process keeps
//    running, and rho is the in-process run's.
//
// DDS domains (one per test; this file has 217..222):
//   217 ForgedAndMalformedRequestsStoreNothing
//   218 ForeignModelsAreRefusedInARunningGraph
#include <signal.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "model_service_util.h"
#include "runtime/qos.h"
#include "runtime/status_reporter.h"

namespace nrmc::itest {
namespace {

constexpr unsigned kDomainRequests = 217;
constexpr unsigned kDomainGraph = 218;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

namespace topics = runtime::topics;

// The newest status of each component (dropped, last warning, detail).
class StatusWatch {
 public:
  explicit StatusWatch(const runtime::Participant& p) {
    auto r = runtime::Reader<nrmc_system_ComponentStatus>::Create(p, runtime::StatusPort());
    EXPECT_TRUE(r.ok()) << r.status().ToString();
    reader_ = std::move(r).value();
  }
  void Poll() {
    (void)reader_.Take([&](const nrmc_system_ComponentStatus& s, const dds_sample_info_t&) {
      if (s.component == nullptr) return;
      Seen& x = seen_[s.component];
      x.dropped = s.dropped;
      x.detail = s.detail ? s.detail : "";
      x.last_warning = s.last_warning ? s.last_warning : "";
    });
  }
  struct Seen {
    uint64_t dropped = 0;
    std::string detail, last_warning;
  };
  const Seen& of(const std::string& component) { return seen_[component]; }

 private:
  runtime::Reader<nrmc_system_ComponentStatus> reader_;
  std::map<std::string, Seen> seen_;
};

// The seed's frames [first, first + m), timed from first_time.
struct Frames {
  Eigen::MatrixXd a;
  Eigen::VectorXd t;
};
Frames SeedFrames(int first, int m, double first_time) {
  Frames f{SeedModel().appearances.middleCols(first, m), Eigen::VectorXd(m)};
  for (int j = 0; j < m; ++j) f.t(j) = first_time + 0.01 * j;
  return f;
}

TEST(HostileModelTest, ForgedAndMalformedRequestsStoreNothing) {
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  StoreV1(tmp / "models");
  const std::string config = LearnerConfig(tmp);
  Peer peer(kDomainRequests);
  auto p = runtime::Participant::Create(kDomainRequests, "hostile-model-status");
  ASSERT_TRUE(p.ok());
  StatusWatch status(*p);
  auto learner = StartLearner(config, kDomainRequests);
  ASSERT_NE(learner, nullptr);
  ASSERT_TRUE(learner->WaitForLine("model v1 restored from the model store", 20).has_value()) << Tail(learner->lines());
  ASSERT_TRUE(peer.WaitForVersion(1, 10));
  ASSERT_TRUE(peer.WaitForService(10));

  // The probe: six identical forged requests back to back. One update (v2);
  // the other five are replays of a base that is no longer current.
  const Frames good = SeedFrames(200, 400, 2.0);
  runtime::UpdateRequestMsg forged(good.a, good.t, 1, 3.0, "forged");
  std::vector<uint64_t> sent;
  for (int i = 0; i < 6; ++i) {
    auto seq = peer.client().Send(forged.msg(), 20.0);
    ASSERT_TRUE(seq.ok());
    sent.push_back(*seq);
  }
  std::vector<Reply> replies;
  const auto start = Clock::now();
  while (replies.size() < 6 && SecondsSince(start) < 20) {
    auto n = peer.client().TakeReplies([&](const nrmc_model_UpdateReply& r) {
      replies.push_back(Reply{r.ok, r.error != nullptr ? r.error : "", r.version});
    });
    ASSERT_TRUE(n.ok());
    dds_sleepfor(DDS_MSECS(5));
  }
  ASSERT_EQ(replies.size(), 6u) << Tail(learner->lines());
  int accepted = 0;
  for (const Reply& r : replies) {
    if (r.ok) {
      ++accepted;
      EXPECT_EQ(r.version, 2u);
    } else {
      EXPECT_EQ(r.error, "base version 1 is not the current version 2 (a stale, replayed or foreign request)");
      EXPECT_EQ(r.version, 2u);
    }
  }
  EXPECT_EQ(accepted, 1) << "six forged requests, one update";
  EXPECT_TRUE(peer.WaitForVersion(2, 5));
  EXPECT_EQ(StoredVersions(tmp / "models"), std::vector<uint32_t>({1, 2}));

  // Malformed requests, each based on the current v2 unless said otherwise.
  struct Case {
    const char* name;
    std::function<void(Frames*)> frames;  // edits the frames before the message is built
    std::function<void(nrmc_model_UpdateRequest*)> edit;
    double error_px;
    uint32_t base;
    const char* expected;
  };
  const auto none = [](Frames*) {};
  const auto same = [](nrmc_model_UpdateRequest*) {};
  const std::vector<Case> cases = {
      {"overlapping times", none, same, 3.0, 2, "after the last update's last frame (5.99 s): one update per min_interval_s"},
      {"replayed old base", [](Frames* f) { f->t.array() += 20; }, same, 3.0, 1,
       "base version 1 is not the current version 2"},
      {"NaN error", [](Frames* f) { f->t.array() += 20; }, same, kNaN, 2, "update request: error_px = nan"},
      {"inf error", [](Frames* f) { f->t.array() += 20; }, same, INFINITY, 2, "update request: error_px = inf"},
      {"NaN time", [](Frames* f) { f->t.array() += 20; f->t(5) = kNaN; }, same, 3.0, 2, "update request: times[5] is not finite"},
      {"negative times", [](Frames* f) { f->t.array() -= 10; }, same, 3.0, 2, "times[0] = -8 s is not finite and >= 0"},
      {"frames too close", [](Frames* f) { f->t.array() += 20; f->t(7) = f->t(6) + 1e-4; }, same, 3.0, 2,
       "times[7] = 22.0601 s is not half a frame after times[6] = 22.06 s"},
      {"NaN appearance", [](Frames* f) { f->t.array() += 20; f->a(3, 9) = kNaN; }, same, 3.0, 2,
       "update request: appearances[75] is not finite"},
      {"inconsistent sizes", [](Frames* f) { f->t.array() += 20; }, [](nrmc_model_UpdateRequest* m) { m->times._length -= 1; },
       3.0, 2, "update request: 3200 appearance values for dim 8 x 399 frames"},
      {"huge dim", [](Frames* f) { f->t.array() += 20; }, [](nrmc_model_UpdateRequest* m) { m->dim = 2147483646; },
       3.0, 2, "dimension 2147483646 does not match the model's 8"},
      {"wrong dim", [](Frames* f) { f->t.array() += 20; }, [](nrmc_model_UpdateRequest* m) { m->dim = 16; m->times._length = 200; },
       3.0, 2, "dimension 16 does not match the model's 8"},
      {"too few frames", [](Frames* f) { f->t.array() += 20; }, [](nrmc_model_UpdateRequest* m) {
         m->times._length = 10;
         m->appearances._length = 80;
       },
       3.0, 2, "10 frames, outside [50, 100000]"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    Frames f = SeedFrames(200, 400, 2.0);
    c.frames(&f);
    runtime::UpdateRequestMsg msg(f.a, f.t, c.base, c.error_px, c.name);
    c.edit(msg.msg());
    auto reply = Exchange(&peer, msg.msg(), 10, 10);
    ASSERT_TRUE(reply.has_value()) << Tail(learner->lines());
    EXPECT_FALSE(reply->ok);
    EXPECT_NE(reply->error.find(c.expected), std::string::npos) << reply->error;
    EXPECT_EQ(reply->version, 2u);
  }
  // Every refusal counted (5 replays + the cases), the learner still running, nothing new published or stored.
  const uint64_t refusals = 5 + cases.size();
  const auto wait = Clock::now();
  while (status.of("manifold-learner").dropped < refusals && SecondsSince(wait) < 10) {
    status.Poll();
    learner->ReadFor(0.05);
  }
  learner->ReadFor(0.3);
  status.Poll();
  EXPECT_EQ(status.of("manifold-learner").dropped, refusals);
  EXPECT_NE(status.of("manifold-learner").last_warning.find("10 frames, outside [50, 100000]"), std::string::npos)
      << status.of("manifold-learner").last_warning;
  EXPECT_TRUE(learner->Running()) << Tail(learner->lines());
  EXPECT_TRUE(peer.TakeVersions().empty()) << "a refused request published a model";
  EXPECT_EQ(StoredVersions(tmp / "models"), std::vector<uint32_t>({1, 2}));
  std::printf("[integration] %d forged + %zu malformed requests: 1 update, %llu refusals counted\n", 6, cases.size(),
              static_cast<unsigned long long>(status.of("manifold-learner").dropped));

  // A real next update still goes through (based on v2, its frames after the interval).
  const Frames next = SeedFrames(300, 400, 8.0);
  runtime::UpdateRequestMsg real(next.a, next.t, 2, 3.0, "the real predictor");
  auto ok = Exchange(&peer, real.msg(), 20, 20);
  ASSERT_TRUE(ok.has_value());
  EXPECT_TRUE(ok->ok) << ok->error;
  EXPECT_EQ(ok->version, 3u);
  EXPECT_EQ(StoredVersions(tmp / "models"), std::vector<uint32_t>({1, 2, 3}));

  // Restarted: the newest good version, nothing rejected.
  learner->KillGroup();
  learner = StartLearner(config, kDomainRequests);
  ASSERT_TRUE(learner->WaitForLine("model v3 restored from the model store", 20).has_value()) << Tail(learner->lines());
  EXPECT_EQ(FindLine(learner->lines(), "rejected"), -1) << Tail(learner->lines());
}

// A received model sample's buffers, editable.
struct ForgedModel {
  explicit ForgedModel(const nrmc_model_AppearanceModel& src)
      : m(src),
        mean(src.mean._buffer, src.mean._buffer + src.mean._length),
        basis(src.basis._buffer, src.basis._buffer + src.basis._length),
        eigenvalues(src.eigenvalues._buffer, src.eigenvalues._buffer + src.eigenvalues._length),
        control(src.control_points._buffer, src.control_points._buffer + src.control_points._length) {}
  const nrmc_model_AppearanceModel& Msg() {
    runtime::Borrow(&m.mean, mean);
    runtime::Borrow(&m.basis, basis);
    runtime::Borrow(&m.eigenvalues, eigenvalues);
    runtime::Borrow(&m.control_points, control);
    return m;
  }
  nrmc_model_AppearanceModel m;
  std::vector<double> mean, basis, eigenvalues, control;
};

TEST(HostileModelTest, ForeignModelsAreRefusedInARunningGraph) {
  TempDir tmp;
  ASSERT_TRUE(tmp.ok());
  // It impersonates the learner (the writer check admits a model only from the topic table's
  // writer, and without DDS Security the claim is not authenticated): what is left to refuse
  // them is their content and the version policy.
  auto p = runtime::Participant::Create(kDomainGraph, "manifold-learner");
  ASSERT_TRUE(p.ok());
  StatusWatch status(*p);
  auto w = runtime::Writer<nrmc_model_AppearanceModel>::Create(*p, {topics::kModel, runtime::QosProfile::kLatched});
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  auto r = runtime::Reader<nrmc_model_AppearanceModel>::Create(*p, {topics::kModel, runtime::QosProfile::kLatched});
  ASSERT_TRUE(r.ok());
  std::string error;
  auto launch = Process::Start({LaunchBinary(), ComposeFile("oscillatory.pbtxt"), "--domain", std::to_string(kDomainGraph),
                                "--out", tmp / "out", "--timeout", "150"},
                               &error);
  ASSERT_NE(launch, nullptr) << error;

  // The real v1, once the predictor runs with it (a forged first model would be taken: the first
  // model is taken whatever its version; identity is the writer check's).
  std::optional<ForgedModel> v1;
  const auto start = Clock::now();
  while ((!v1 || status.of("predictor").detail.find("model v1") == std::string::npos) && SecondsSince(start) < 120) {
    (void)r->Take([&](const nrmc_model_AppearanceModel& m, const dds_sample_info_t& info) {
      if (info.valid_data && m.version == 1 && !v1) v1.emplace(m);
    });
    status.Poll();
    launch->ReadFor(0.02);
  }
  ASSERT_TRUE(v1.has_value()) << Tail(launch->lines());
  ASSERT_NE(status.of("predictor").detail.find("model v1"), std::string::npos) << Tail(launch->lines());

  // Forged: a far-ahead version (the probe's block), 100 000 knots (the probe's stall),
  // a NaN, unordered eigenvalues, a huge dimension, a replayed older version.
  std::vector<ForgedModel> forged;
  forged.emplace_back(v1->Msg());
  forged.back().m.version = 100;
  forged.emplace_back(v1->Msg());
  forged.back().m.version = 2;
  forged.back().m.knots = 100000;
  forged.back().m.learned_frames = 1000000;
  forged.back().control.assign(static_cast<size_t>(v1->m.k) * 100000, 0.01);
  forged.emplace_back(v1->Msg());
  forged.back().m.version = 2;
  forged.back().mean[3] = kNaN;
  forged.emplace_back(v1->Msg());
  forged.back().m.version = 2;
  std::swap(forged.back().eigenvalues[0], forged.back().eigenvalues[1]);
  forged.emplace_back(v1->Msg());
  forged.back().m.version = 2;
  forged.back().m.dim = 2000000;
  forged.emplace_back(v1->Msg());
  forged.back().m.version = 0;
  // One at a time: the model topic keeps the last sample per instance, so one written before the
  // predictor took the previous would replace it.
  for (size_t i = 0; i < forged.size(); ++i) {
    ASSERT_TRUE(w->Write(forged[i].Msg()).ok());
    const auto sent = Clock::now();
    while (status.of("predictor").dropped < i + 1 && SecondsSince(sent) < 10) {
      status.Poll();
      launch->ReadFor(0.01);
    }
    ASSERT_EQ(status.of("predictor").dropped, i + 1) << "forged model " << i << " not dropped\n" << Tail(launch->lines());
  }

  ASSERT_TRUE(launch->Wait(170)) << Tail(launch->lines());
  EXPECT_EQ(launch->exit_code(), 0) << Tail(launch->lines());
  const std::string predictor_log = ReadFile(tmp / "out/predictor.log");
  const std::vector<std::string> expected = {
      "model v100 does not follow the current v1",
      "model v2: knots 100000 is not in [4, 10000]",
      "model mean[3] is not finite",
      "model v2: eigenvalues are not descending at index 1",
      "dim 2000000 for 4 points",
      "model v0 is older than the current v1",
  };
  for (const std::string& e : expected) EXPECT_NE(predictor_log.find(e), std::string::npos) << e << "\n" << predictor_log;
  EXPECT_NE(predictor_log.find("dropped sample #6:"), std::string::npos) << predictor_log;
  EXPECT_EQ(predictor_log.find("dropped sample #7:"), std::string::npos) << predictor_log;
  // rho as in process (docs/design.md, "Clocks": 0.00649914869): nothing forged reached the loop.
  const std::string summary = ReadFile(tmp / "out/summary.json");
  const double rho = JsonNumber(summary, "ratio").value_or(-1);
  std::printf("[integration] rho %.11g with 6 forged models\n", rho);
  EXPECT_NEAR(rho, 0.00649914869, 1e-11) << summary;
  EXPECT_EQ(StoredVersions(tmp / "out/models"), std::vector<uint32_t>({1}));
}

}  // namespace
}  // namespace nrmc::itest
