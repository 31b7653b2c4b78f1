// runtime endpoints, loop, status reporter and participant on real DDS over
// the loopback configuration. Every test uses its own domain so tests (and
// ctest's one-process-per-test runs) never see each other's samples.
#include "runtime/endpoint.h"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <dds/dds.h>
#include <gtest/gtest.h>

#include "runtime/dds_error.h"
#include "runtime/loop.h"
#include "runtime/participant.h"
#include "runtime/status_reporter.h"
#include "runtime/types.h"

namespace nrmc::runtime {
namespace {

// Domain ids, one per test, distinct, within 60..99.
constexpr uint32_t kDomainStreamLoop = 60;   // Writer/Reader pair + Loop::Watch
constexpr uint32_t kDomainLatched = 61;      // kLatched late joiner
constexpr uint32_t kDomainStatus = 62;       // StatusReporter on StatusPort()
constexpr uint32_t kDomainStop = 63;         // Loop::Stop from another thread
constexpr uint32_t kDomainTimer = 64;        // Loop::SetTimer
constexpr uint32_t kDomainWhenReady = 65;    // WhenReady on a predicate
constexpr uint32_t kDomainWhenMatched = 66;  // WhenReady on discovery, then write
constexpr uint32_t kDomainTakeOrder = 67;    // Reader::Take batches beyond 16 samples
constexpr uint32_t kDomainTimerError = 68;   // a timer handler's error ends Run
constexpr uint32_t kDomainNames = 69;        // Participant keeps domain and name
constexpr uint32_t kDomainTimers = 79;       // independent Loop::Timer handles
constexpr uint32_t kDomainLargeTake = 58;    // a large-sample take ends while samples keep coming

constexpr dds_duration_t kMatchTimeout = DDS_SECS(5);

Participant MakeParticipant(uint32_t domain, const std::string& name) {
  auto p = Participant::Create(domain, name);
  EXPECT_TRUE(p.ok()) << p.status().message();
  return std::move(p).value();
}

template <typename E>
E Must(Result<E> r, const char* what) {
  EXPECT_TRUE(r.ok()) << what << ": " << r.status().message();
  return std::move(r).value();
}

// Polls `done` every 10 ms until it holds or `timeout` passes.
bool WaitFor(const std::function<bool()>& done, dds_duration_t timeout = kMatchTimeout) {
  const dds_time_t end = dds_time() + timeout;
  while (!done()) {
    if (dds_time() >= end) return false;
    dds_sleepfor(DDS_MSECS(10));
  }
  return true;
}

// Stops `loop` from another thread after `after`, unless destroyed first.
class StopAfter {
 public:
  StopAfter(Loop* loop, dds_duration_t after)
      : thread_([this, loop, after] {
          std::unique_lock<std::mutex> lock(mu_);
          if (!cv_.wait_for(lock, std::chrono::nanoseconds(after), [this] { return cancelled_; })) {
            fired_ = true;
            loop->Stop();
          }
        }) {}
  ~StopAfter() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      cancelled_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  bool fired() {
    std::lock_guard<std::mutex> lock(mu_);
    return fired_;
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  bool cancelled_ = false, fired_ = false;
  std::thread thread_;  // last: starts after the members it uses exist
};

nrmc_control_Twist MakeTwist(uint64_t frame) {
  nrmc_control_Twist t{};
  t.camera_id = 0;
  t.frame = frame;
  t.t = 0.01 * static_cast<double>(frame);
  t.phase = nrmc_common_PHASE_CANCELLING;
  t.mode = 3;
  for (int i = 0; i < 6; ++i) t.velocity[i] = static_cast<double>(frame) + 0.125 * (i + 1) - (i % 2 ? 1.0 : 0.0);
  t.stamps.capture_ns = 1000 + static_cast<int64_t>(frame);
  t.error_norm = 0.5 * static_cast<double>(frame);
  return t;
}

void ExpectSameTwist(const nrmc_control_Twist& got, const nrmc_control_Twist& want) {
  EXPECT_EQ(got.frame, want.frame);
  EXPECT_EQ(got.t, want.t);
  EXPECT_EQ(got.phase, want.phase);
  EXPECT_EQ(got.mode, want.mode);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(got.velocity[i], want.velocity[i]) << "frame " << want.frame << " v" << i;
  EXPECT_EQ(got.stamps.capture_ns, want.stamps.capture_ns);
  EXPECT_EQ(got.error_norm, want.error_norm);
}

TEST(EndpointTest, WriterReaderPairDeliversInOrderThroughTheLoop) {
  Participant pub = MakeParticipant(kDomainStreamLoop, "endpoint-test-pub");
  Participant sub = MakeParticipant(kDomainStreamLoop, "endpoint-test-sub");
  const Port port{"nrmc/test/twist_stream", QosProfile::kStream, QosParams{.depth = 16}};
  auto writer = Must(Writer<nrmc_control_Twist>::Create(pub, port), "writer");
  auto reader = Must(Reader<nrmc_control_Twist>::Create(sub, port), "reader");
  EXPECT_EQ(writer.topic(), "nrmc/test/twist_stream");
  EXPECT_EQ(reader.topic(), "nrmc/test/twist_stream");
  ASSERT_TRUE(WaitFor([&] { return writer.Matched() > 0 && reader.Matched() > 0; }))
      << "not matched within 5 s: writer " << writer.Matched() << ", reader " << reader.Matched();
  EXPECT_EQ(writer.Matched(), 1);
  EXPECT_EQ(reader.Matched(), 1);

  for (uint64_t f = 0; f < 3; ++f) ASSERT_TRUE(writer.Write(MakeTwist(f)).ok());

  Loop loop(sub);
  std::vector<nrmc_control_Twist> got;
  int handler_calls = 0;
  ASSERT_TRUE(loop.Watch(reader.get(), [&]() -> Status {
                    ++handler_calls;
                    auto n = reader.Take([&](const nrmc_control_Twist& t, const dds_sample_info_t& info) {
                      EXPECT_TRUE(info.valid_data);
                      got.push_back(t);
                    });
                    if (!n.ok()) return n.status();
                    if (got.size() >= 3) loop.Stop();
                    return Status::Ok();
                  }).ok());
  loop.SetTimer(dds_time() + DDS_SECS(5), [] { return Status::Internal("timed out waiting for 3 samples"); });
  const Status s = loop.Run();
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_TRUE(loop.stopped());
  EXPECT_GE(handler_calls, 1);
  ASSERT_EQ(got.size(), 3u);
  for (uint64_t f = 0; f < 3; ++f) ExpectSameTwist(got[f], MakeTwist(f));
}

TEST(EndpointTest, TakeHandsOverMoreThanOneBatchInOrder) {
  Participant p = MakeParticipant(kDomainTakeOrder, "endpoint-test-take");
  const Port port{"nrmc/test/twist_many", QosProfile::kStream, QosParams{.depth = 64}};
  auto writer = Must(Writer<nrmc_control_Twist>::Create(p, port), "writer");
  auto reader = Must(Reader<nrmc_control_Twist>::Create(p, port), "reader");
  ASSERT_TRUE(WaitFor([&] { return writer.Matched() > 0 && reader.Matched() > 0; }));
  constexpr int kSamples = 40;  // > the 16-sample batch of Take
  for (int f = 0; f < kSamples; ++f) ASSERT_TRUE(writer.Write(MakeTwist(static_cast<uint64_t>(f))).ok());
  std::vector<uint64_t> frames;
  ASSERT_TRUE(WaitFor([&] {
    auto n = reader.Take([&](const nrmc_control_Twist& t, const dds_sample_info_t&) { frames.push_back(t.frame); });
    EXPECT_TRUE(n.ok());
    return frames.size() >= static_cast<size_t>(kSamples);
  }));
  ASSERT_EQ(frames.size(), static_cast<size_t>(kSamples));
  for (int f = 0; f < kSamples; ++f) EXPECT_EQ(frames[f], static_cast<uint64_t>(f));
  auto none = reader.Take([](const nrmc_control_Twist&, const dds_sample_info_t&) {});
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(*none, 0);
}

// Large samples (the image) are taken one at a time into the reader's own sample. The
// take once went on "until none is left": when every take let the next sample in (a
// writer as fast as the take, here one write per sample taken) it never returned (the
// tracker at 1 kHz stamped seconds of images with one time). It takes at most the
// history's depth, and the rest come on the next call.
TEST(EndpointTest, ALargeSampleTakeEndsWhileSamplesKeepComing) {
  Participant p = MakeParticipant(kDomainLargeTake, "endpoint-test-large");
  const Port port{"nrmc/test/image_flood", QosProfile::kStream, QosParams{.depth = 4}};
  auto writer = Must(Writer<nrmc_camera_Image>::Create(p, port), "writer");
  auto reader = Must(Reader<nrmc_camera_Image>::Create(p, port), "reader");
  ASSERT_TRUE(WaitFor([&] { return writer.Matched() > 0 && reader.Matched() > 0; }));
  static_assert(sizeof(nrmc_camera_Image) > Reader<nrmc_camera_Image>::kLargeSampleBytes);
  auto image = std::make_unique<nrmc_camera_Image>();
  uint64_t next = 0;
  auto write_next = [&] {
    image->state.frame = next++;
    ASSERT_TRUE(writer.Write(*image).ok());
  };
  for (int i = 0; i < 4; ++i) write_next();
  std::vector<uint64_t> frames;
  auto take = [&] {
    return reader.Take([&](const nrmc_camera_Image& m, const dds_sample_info_t&) {
      frames.push_back(m.state.frame);
      if (next < 1000) write_next();  // one more arrives during each take (local delivery is immediate)
    });
  };
  auto n = take();
  ASSERT_TRUE(n.ok()) << n.status().message();
  EXPECT_EQ(*n, 4) << "one call took " << *n << " samples of a depth-4 history";
  EXPECT_EQ(frames, (std::vector<uint64_t>{0, 1, 2, 3}));
  n = take();  // the four that came meanwhile
  ASSERT_TRUE(n.ok());
  EXPECT_EQ(*n, 4);
  EXPECT_EQ(frames.back(), 7u);
}

TEST(EndpointTest, LatchedSampleReachesALateJoiner) {
  Participant pub = MakeParticipant(kDomainLatched, "endpoint-test-latched-pub");
  const Port port{"nrmc/test/twist_latched", QosProfile::kLatched};
  auto writer = Must(Writer<nrmc_control_Twist>::Create(pub, port), "writer");
  ASSERT_EQ(writer.Matched(), 0);
  ASSERT_TRUE(writer.Write(MakeTwist(7)).ok());

  // The reader exists only after the write.
  Participant sub = MakeParticipant(kDomainLatched, "endpoint-test-latched-sub");
  auto reader = Must(Reader<nrmc_control_Twist>::Create(sub, port), "reader");
  std::vector<nrmc_control_Twist> got;
  ASSERT_TRUE(WaitFor([&] {
    auto n = reader.Take([&](const nrmc_control_Twist& t, const dds_sample_info_t&) { got.push_back(t); });
    EXPECT_TRUE(n.ok());
    return !got.empty();
  })) << "the late joiner did not get the latched sample within 5 s";
  ASSERT_EQ(got.size(), 1u);
  ExpectSameTwist(got[0], MakeTwist(7));
  EXPECT_EQ(reader.Matched(), 1);
}

struct ReceivedStatus {
  std::string component, host, detail, last_warning;
  int32_t pid = 0;
  nrmc_system_ComponentState state{};
  double progress = 0;
  uint64_t frames = 0, dropped = 0;
  int64_t stamp_ns = 0;
};

ReceivedStatus Copy(const nrmc_system_ComponentStatus& s) {
  ReceivedStatus r;
  r.component = s.component ? s.component : "";
  r.host = s.host ? s.host : "";
  r.detail = s.detail ? s.detail : "";
  r.last_warning = s.last_warning ? s.last_warning : "";
  r.pid = s.pid;
  r.state = s.state;
  r.progress = s.progress;
  r.frames = s.frames;
  r.dropped = s.dropped;
  r.stamp_ns = s.stamp_ns;
  return r;
}

TEST(EndpointTest, StatusReporterSetAndDropAreVisibleOnTheStatusPort) {
  Participant node = MakeParticipant(kDomainStatus, "endpoint-test-node");
  Participant tool = MakeParticipant(kDomainStatus, "endpoint-test-tool");
  const Port port = StatusPort();
  EXPECT_STREQ(port.topic, topics::kStatus);
  EXPECT_EQ(port.qos, QosProfile::kStatus);
  auto reader = Must(Reader<nrmc_system_ComponentStatus>::Create(tool, port), "status reader");
  auto reporter = Must(StatusReporter::Create(node, "endpoint-test-component"), "status reporter");
  EXPECT_EQ(reporter.component(), "endpoint-test-component");
  ASSERT_TRUE(WaitFor([&] { return reader.Matched() > 0; }));

  const dds_time_t before = dds_time();
  ASSERT_TRUE(reporter.Set(nrmc_system_STATE_RUNNING, "cancelling, frame 12", 0.5).ok());
  ASSERT_TRUE(reporter.Drop("features: point 3 is not finite").ok());
  ASSERT_TRUE(reporter.Drop("features: 5 points, expected 4").ok());
  EXPECT_EQ(reporter.dropped(), 2u);

  std::vector<ReceivedStatus> got;
  ASSERT_TRUE(WaitFor([&] {
    auto n = reader.Take(
        [&](const nrmc_system_ComponentStatus& s, const dds_sample_info_t&) { got.push_back(Copy(s)); });
    EXPECT_TRUE(n.ok());
    return !got.empty() && got.back().dropped == 2;
  })) << "no status with 2 drops within 5 s (" << got.size() << " received)";
  const ReceivedStatus& last = got.back();
  EXPECT_EQ(last.component, "endpoint-test-component");
  EXPECT_EQ(last.pid, static_cast<int32_t>(getpid()));
  EXPECT_FALSE(last.host.empty());
  EXPECT_EQ(last.state, nrmc_system_STATE_RUNNING);
  EXPECT_EQ(last.detail, "cancelling, frame 12");
  EXPECT_EQ(last.progress, 0.5);
  EXPECT_EQ(last.dropped, 2u);
  EXPECT_EQ(last.frames, 0u);
  EXPECT_EQ(last.last_warning, "features: 5 points, expected 4");
  EXPECT_GE(last.stamp_ns, before);
  // Drop counts never go backwards in what arrives.
  for (size_t i = 1; i < got.size(); ++i) EXPECT_GE(got[i].dropped, got[i - 1].dropped);

  // Transient-local: a tool that starts now still sees the latest status.
  auto late = Must(Reader<nrmc_system_ComponentStatus>::Create(tool, port), "late status reader");
  std::vector<ReceivedStatus> late_got;
  ASSERT_TRUE(WaitFor([&] {
    auto n = late.Take(
        [&](const nrmc_system_ComponentStatus& s, const dds_sample_info_t&) { late_got.push_back(Copy(s)); });
    EXPECT_TRUE(n.ok());
    return !late_got.empty();
  }));
  EXPECT_EQ(late_got.back().dropped, 2u);
  EXPECT_EQ(late_got.back().last_warning, "features: 5 points, expected 4");
  EXPECT_EQ(late_got.back().state, nrmc_system_STATE_RUNNING);
}

TEST(LoopTest, StopFromAnotherThreadEndsRun) {
  Participant p = MakeParticipant(kDomainStop, "loop-test-stop");
  Loop loop(p);
  EXPECT_FALSE(loop.stopped());
  const auto start = std::chrono::steady_clock::now();
  std::thread stopper([&loop] {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    loop.Stop();
  });
  const Status s = loop.Run();
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  stopper.join();
  EXPECT_TRUE(s.ok()) << s.message();
  EXPECT_TRUE(loop.stopped());
  EXPECT_GE(elapsed, 0.09);
  EXPECT_LT(elapsed, 2.0) << "Run did not return within 2 s of Stop";
}

TEST(LoopTest, TimerFiresOnce) {
  Participant p = MakeParticipant(kDomainTimer, "loop-test-timer");
  Loop loop(p);
  int fired = 0;
  dds_time_t fired_at = 0;
  const dds_time_t start = dds_time();
  loop.SetTimer(start + DDS_MSECS(50), [&] {
    ++fired;
    fired_at = dds_time();
    return Status::Ok();
  });
  StopAfter stop(&loop, DDS_MSECS(400));  // long after the timer: a second firing would show
  const Status s = loop.Run();
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_TRUE(stop.fired());
  EXPECT_EQ(fired, 1);
  EXPECT_GE(fired_at, start + DDS_MSECS(50));
  EXPECT_LT(fired_at, start + DDS_MSECS(350));
}

// Each timer keeps its own deadline: arming one leaves the others armed,
// they fire earliest first, and a cancelled one never fires.
TEST(LoopTest, TimersAreIndependent) {
  Participant p = MakeParticipant(kDomainTimers, "loop-test-timers");
  Loop loop(p);
  Loop::Timer late = loop.NewTimer(), early = loop.NewTimer(), cancelled = loop.NewTimer();
  std::vector<std::string> order;
  const dds_time_t start = dds_time();
  late.Set(start + DDS_MSECS(120), [&] {
    order.push_back("late");
    return Status::Ok();
  });
  early.Set(start + DDS_MSECS(40), [&] {
    order.push_back("early");
    // Re-arming a timer from its handler works and touches no other timer.
    early.Set(dds_time() + DDS_MSECS(20), [&] {
      order.push_back("early again");
      return Status::Ok();
    });
    return Status::Ok();
  });
  cancelled.Set(start + DDS_MSECS(60), [&] {
    order.push_back("cancelled");
    return Status::Ok();
  });
  EXPECT_TRUE(cancelled.armed());
  cancelled.Cancel();
  EXPECT_FALSE(cancelled.armed());
  loop.SetTimer(start + DDS_MSECS(80), [&] {  // the loop's own timer is one more, not a replacement
    order.push_back("default");
    return Status::Ok();
  });
  StopAfter stop(&loop, DDS_MSECS(400));
  const Status s = loop.Run();
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(order, (std::vector<std::string>{"early", "early again", "default", "late"}));
  EXPECT_FALSE(late.armed());
}

TEST(LoopTest, TimerErrorEndsRunWithThatError) {
  Participant p = MakeParticipant(kDomainTimerError, "loop-test-timer-error");
  Loop loop(p);
  loop.SetTimer(dds_time() + DDS_MSECS(20), [] { return Status::Internal("timer says no"); });
  StopAfter stop(&loop, DDS_SECS(3));
  const Status s = loop.Run();
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.message(), "timer says no");
  EXPECT_FALSE(stop.fired());
}

TEST(LoopTest, WhenReadyCallsThenOnceThePredicateHolds) {
  Participant p = MakeParticipant(kDomainWhenReady, "loop-test-when-ready");
  Loop loop(p);
  const dds_time_t start = dds_time();
  int checks = 0, then_calls = 0;
  dds_time_t then_at = 0;
  bool ready_when_called = false;
  auto ready = [&] {
    ++checks;
    return dds_time() >= start + DDS_MSECS(100);
  };
  WhenReady(
      &loop, ready,
      [&] {
        ++then_calls;
        then_at = dds_time();
        ready_when_called = dds_time() >= start + DDS_MSECS(100);
        return Status::Ok();
      },
      0.01);
  StopAfter stop(&loop, DDS_MSECS(500));
  const Status s = loop.Run();
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(then_calls, 1);
  EXPECT_TRUE(ready_when_called);
  EXPECT_GE(then_at, start + DDS_MSECS(100));
  EXPECT_LT(then_at, start + DDS_MSECS(450));
  EXPECT_GE(checks, 2) << "the predicate was not polled";
  const int checks_at_end = checks;
  EXPECT_LE(checks_at_end, 60) << "polled far more often than every 10 ms";

  // A predicate that holds already: `then` runs on the next loop pass.
  Loop again(p);
  int immediate = 0;
  WhenReady(&again, [] { return true; }, [&] {
    ++immediate;
    again.Stop();
    return Status::Ok();
  });
  StopAfter guard(&again, DDS_SECS(3));
  ASSERT_TRUE(again.Run().ok());
  EXPECT_EQ(immediate, 1);
  EXPECT_FALSE(guard.fired());
}

TEST(LoopTest, WhenMatchedThenWriteIsTheNodePattern) {
  Participant p = MakeParticipant(kDomainWhenMatched, "loop-test-when-matched");
  const Port port{"nrmc/test/twist_when_matched", QosProfile::kCommand};
  auto writer = Must(Writer<nrmc_control_Twist>::Create(p, port), "writer");
  auto reader = Must(Reader<nrmc_control_Twist>::Create(p, port), "reader");
  Loop loop(p);
  std::vector<uint64_t> frames;
  ASSERT_TRUE(loop.Watch(reader.get(), [&]() -> Status {
                    auto n = reader.Take(
                        [&](const nrmc_control_Twist& t, const dds_sample_info_t&) { frames.push_back(t.frame); });
                    if (!n.ok()) return n.status();
                    if (!frames.empty()) loop.Stop();
                    return Status::Ok();
                  }).ok());
  WhenReady(&loop, [&] { return writer.Matched() > 0 && reader.Matched() > 0; },
            [&] { return writer.Write(MakeTwist(11)); });
  StopAfter guard(&loop, kMatchTimeout);
  const Status s = loop.Run();
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_FALSE(guard.fired()) << "no sample within 5 s";
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0], 11u);
}

TEST(ParticipantTest, RejectsADomainIdOutOfRange) {
  auto p = Participant::Create(231, "participant-test");
  ASSERT_FALSE(p.ok());
  const std::string& m = p.status().message();
  EXPECT_NE(m.find("231"), std::string::npos) << m;
  EXPECT_NE(m.find("[0, 230]"), std::string::npos) << m;
  EXPECT_NE(m.find("out of range"), std::string::npos) << m;
  EXPECT_FALSE(Participant::Create(100000, "participant-test").ok());
}

TEST(ParticipantTest, KeepsItsDomainAndName) {
  Participant p = MakeParticipant(kDomainNames, "participant-test-name");
  EXPECT_EQ(p.domain_id(), kDomainNames);
  EXPECT_EQ(p.name(), "participant-test-name");
  EXPECT_GT(p.get(), 0);
  char name[64] = "";
  dds_qos_t* qos = dds_create_qos();
  ASSERT_GE(dds_get_qos(p.get(), qos), 0);
  char* got = nullptr;
  ASSERT_TRUE(dds_qget_entity_name(qos, &got));
  if (got) {
    std::snprintf(name, sizeof(name), "%s", got);
    dds_free(got);
  }
  dds_delete_qos(qos);
  EXPECT_STREQ(name, "participant-test-name");
}

TEST(DdsErrorTest, DdsCheckNamesTheCallAndTheReason) {
  const Status s = DdsCheck(DDS_RETCODE_BAD_PARAMETER, "dds_x");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("dds_x"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find(dds_strretcode(DDS_RETCODE_BAD_PARAMETER)), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("(-3)"), std::string::npos) << s.message();
  EXPECT_EQ(s.code(), Code::kInternal);
  EXPECT_TRUE(DdsCheck(DDS_RETCODE_OK, "dds_x").ok());
  EXPECT_TRUE(DdsCheck(42, "dds_x").ok());  // entity handles are positive
}

}  // namespace
}  // namespace nrmc::runtime
