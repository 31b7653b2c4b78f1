// monitor/watch_state.h: the lines of `nrmc-monitor watch` from scripted
// discovery, status and topic events (no DDS): joins, clean leaves vs lease
// expiries, host joined/lost/back (never our own host), status transitions,
// deadlines only while the graph runs, incompatible QoS once per pair.
#include "monitor/watch_state.h"

#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace nrmc::monitor {
namespace {

using runtime::DiscoveryEvent;

constexpr int64_t kMs = 1000000;
constexpr uint64_t kSelf = 1;

DiscoveryEvent Joined(uint64_t handle, const std::string& component, const std::string& host, int pid) {
  DiscoveryEvent e;
  e.kind = DiscoveryEvent::Kind::kParticipant;
  e.handle = handle;
  e.participant.handle = handle;
  e.participant.entity_name = component;
  e.participant.properties[runtime::kPropertyComponent] = component;
  e.participant.properties[runtime::kPropertyHost] = host;
  e.participant.properties[runtime::kPropertyCyclonePid] = std::to_string(pid);
  return e;
}

DiscoveryEvent Removed(DiscoveryEvent::Kind kind, uint64_t handle, int64_t ts) {
  DiscoveryEvent e;
  e.kind = kind;
  e.alive = false;
  e.handle = handle;
  e.source_timestamp_ns = ts;
  return e;
}
DiscoveryEvent Left(uint64_t handle, int64_t ts) { return Removed(DiscoveryEvent::Kind::kParticipant, handle, ts); }

DiscoveryEvent Endpoint(uint64_t handle, uint64_t participant, const std::string& topic, bool writer,
                        runtime::QosSummary qos = {}) {
  DiscoveryEvent e;
  e.kind = writer ? DiscoveryEvent::Kind::kWriter : DiscoveryEvent::Kind::kReader;
  e.handle = handle;
  e.endpoint.handle = handle;
  e.endpoint.participant_handle = participant;
  e.endpoint.topic = topic;
  e.endpoint.type = "T";
  e.endpoint.writer = writer;
  e.endpoint.qos = qos;
  return e;
}

WatchState Make(double grace_s = 0.5) {
  WatchOptions o;
  o.own_host = "hM";
  o.self_handle = kSelf;
  o.verdict_grace_s = grace_s;
  return WatchState(o);
}

std::string Join(const std::vector<std::string>& lines) {
  std::string out;
  for (const std::string& l : lines) out += l + "\n";
  return out;
}

TEST(MonitorWatchStateTest, JoinsPrintParticipantsThenEachNewHostOnce) {
  WatchState w = Make();
  const auto lines = w.OnDiscovery({Joined(kSelf, "nrmc-monitor", "hM", 5), Joined(10, "camera-sim", "hA", 100),
                                    Joined(11, "feature-tracker", "hA", 101), Joined(12, "predictor", "hB", 200)},
                                   0);
  EXPECT_EQ(lines, (std::vector<std::string>{
                       "nrmc-monitor: participant joined: camera-sim on hA (pid 100)",
                       "nrmc-monitor: participant joined: feature-tracker on hA (pid 101)",
                       "nrmc-monitor: participant joined: predictor on hB (pid 200)",
                       "nrmc-monitor: host joined: hA (camera-sim pid 100, feature-tracker pid 101)",
                       "nrmc-monitor: host joined: hB (predictor pid 200)",
                   }));
  // A later participant of a known host: no host line.
  EXPECT_EQ(w.OnDiscovery({Joined(13, "servo-controller", "hA", 102)}, 0),
            (std::vector<std::string>{"nrmc-monitor: participant joined: servo-controller on hA (pid 102)"}));
  // The same participant again (a QoS update): nothing.
  EXPECT_TRUE(w.OnDiscovery({Joined(13, "servo-controller", "hA", 102)}, 0).empty());
  EXPECT_EQ(w.participants(), 4u);
}

TEST(MonitorWatchStateTest, LeaseExpiryRemovesEndpointsWithTheParticipantsTimestamp) {
  WatchState w = Make();
  w.OnDiscovery({Joined(10, "predictor", "hB", 200), Endpoint(100, 10, "t", true), Endpoint(101, 10, "u", false)}, 0);
  // Cyclone: the participant first, then its endpoints, all stamped with the expiry time.
  const auto lines = w.OnDiscovery({Left(10, 5000), Removed(DiscoveryEvent::Kind::kWriter, 100, 5000),
                                    Removed(DiscoveryEvent::Kind::kReader, 101, 5000)},
                                   1 * kMs);
  EXPECT_EQ(lines, (std::vector<std::string>{"nrmc-monitor: participant lost (lease expired): predictor on hB (pid 200)",
                                             "nrmc-monitor: host lost: hB (predictor pid 200)"}));
}

TEST(MonitorWatchStateTest, EndpointsRemovedInALaterBatchStillMeanLeaseExpiry) {
  WatchState w = Make();
  w.OnDiscovery({Joined(10, "predictor", "hB", 200), Endpoint(100, 10, "t", true)}, 0);
  EXPECT_TRUE(w.OnDiscovery({Left(10, 5000)}, 1 * kMs).empty()) << "verdict waits for its endpoints";
  const auto lines = w.OnDiscovery({Removed(DiscoveryEvent::Kind::kWriter, 100, 5000)}, 2 * kMs);
  ASSERT_EQ(lines.size(), 2u) << Join(lines);
  EXPECT_EQ(lines[0], "nrmc-monitor: participant lost (lease expired): predictor on hB (pid 200)");
}

TEST(MonitorWatchStateTest, EndpointsWithdrawnFirstMeanACleanLeave) {
  WatchState w = Make();
  w.OnDiscovery({Joined(10, "predictor", "hB", 200), Joined(11, "servo-controller", "hB", 201),
                 Endpoint(100, 10, "t", true), Endpoint(101, 10, "u", false)},
                0);
  EXPECT_TRUE(w.OnDiscovery({Removed(DiscoveryEvent::Kind::kWriter, 100, 4000),
                             Removed(DiscoveryEvent::Kind::kReader, 101, 4001)},
                            0)
                  .empty());
  EXPECT_EQ(w.OnDiscovery({Left(10, 4002)}, 0),
            (std::vector<std::string>{"nrmc-monitor: participant left: predictor on hB (pid 200)"}))
      << "hB still has the servo: no host line";
}

TEST(MonitorWatchStateTest, EndpointsThatNeverGoAreALeaseExpiryAfterTheGrace) {
  WatchState w = Make(0.5);
  w.OnDiscovery({Joined(10, "predictor", "hB", 200), Endpoint(100, 10, "t", true)}, 0);
  EXPECT_TRUE(w.OnDiscovery({Left(10, 5000)}, 0).empty());
  EXPECT_TRUE(w.OnTick(400 * kMs).empty());
  const auto lines = w.OnTick(600 * kMs);
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(lines[0], "nrmc-monitor: participant lost (lease expired): predictor on hB (pid 200)");
}

TEST(MonitorWatchStateTest, ParticipantWithoutEndpointsIsGoneWithoutAVerdict) {
  WatchState w = Make();
  w.OnDiscovery({Joined(10, "ddsperf", "hB", 300)}, 0);
  const auto lines = w.OnDiscovery({Left(10, 1)}, 0);
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[0], "nrmc-monitor: participant gone (no endpoints, cause unknown): ddsperf on hB (pid 300)");
  EXPECT_EQ(lines[1], "nrmc-monitor: host lost: hB (ddsperf pid 300)");
}

TEST(MonitorWatchStateTest, HostLostListsEveryParticipantThatWentSinceItLastGainedOne) {
  WatchState w = Make();
  w.OnDiscovery({Joined(10, "predictor", "hB", 200), Joined(11, "servo-controller", "hB", 201),
                 Endpoint(100, 10, "t", true), Endpoint(110, 11, "t", false)},
                0);
  // Killed together: each expires on its own lease.
  auto a = w.OnDiscovery({Left(10, 7000), Removed(DiscoveryEvent::Kind::kWriter, 100, 7000)}, 0);
  EXPECT_EQ(a, (std::vector<std::string>{"nrmc-monitor: participant lost (lease expired): predictor on hB (pid 200)"}));
  auto b = w.OnDiscovery({Left(11, 7300), Removed(DiscoveryEvent::Kind::kReader, 110, 7300)}, 0);
  EXPECT_EQ(b, (std::vector<std::string>{
                   "nrmc-monitor: participant lost (lease expired): servo-controller on hB (pid 201)",
                   "nrmc-monitor: host lost: hB (predictor pid 200, servo-controller pid 201)"}));
  // Back with a new process: host back lists what is there now.
  auto c = w.OnDiscovery({Joined(12, "predictor", "hB", 250)}, 0);
  EXPECT_EQ(c, (std::vector<std::string>{"nrmc-monitor: participant joined: predictor on hB (pid 250)",
                                         "nrmc-monitor: host back: hB (predictor pid 250)"}));
  // Lost again: only the new one is listed.
  auto d = w.OnDiscovery({Left(12, 9000)}, 0);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d[1], "nrmc-monitor: host lost: hB (predictor pid 250)");
}

TEST(MonitorWatchStateTest, ARestartOnTheHostResetsTheList) {
  WatchState w = Make();
  w.OnDiscovery({Joined(10, "servo-controller", "hB", 200), Joined(11, "predictor", "hB", 201)}, 0);
  w.OnDiscovery({Left(10, 1)}, 0);                               // the old servo went
  w.OnDiscovery({Joined(12, "servo-controller", "hB", 202)}, 0);  // restarted
  w.OnDiscovery({Left(11, 2)}, 0);
  const auto lines = w.OnDiscovery({Left(12, 3)}, 0);
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[1], "nrmc-monitor: host lost: hB (predictor pid 201, servo-controller pid 202)");
}

TEST(MonitorWatchStateTest, OwnHostIsNeverLost) {
  WatchState w = Make();
  w.OnDiscovery({Joined(10, "camera-sim", "hM", 100)}, 0);
  EXPECT_EQ(w.OnDiscovery({Left(10, 1)}, 0),
            (std::vector<std::string>{"nrmc-monitor: participant gone (no endpoints, cause unknown): camera-sim on hM (pid 100)"}));
  EXPECT_EQ(w.OnDiscovery({Joined(11, "camera-sim", "hM", 101)}, 0),
            (std::vector<std::string>{"nrmc-monitor: participant joined: camera-sim on hM (pid 101)"}))
      << "no host back either";
}

TEST(MonitorWatchStateTest, SelfIsLeftOut) {
  WatchState w = Make();
  EXPECT_TRUE(w.OnDiscovery({Joined(kSelf, "nrmc-monitor", "hM", 5), Endpoint(50, kSelf, "t", false)}, 0).empty());
  EXPECT_TRUE(w.OnDiscovery({Left(kSelf, 1)}, 0).empty());
  EXPECT_EQ(w.participants(), 0u);
}

StatusInfo Status(const std::string& component, nrmc_system_ComponentState state, const std::string& detail) {
  StatusInfo s;
  s.component = component;
  s.pid = 100;
  s.host = "kernel-hostname";
  s.state = state;
  s.detail = detail;
  return s;
}

TEST(MonitorWatchStateTest, StatusTransitionsUseTheDiscoveryHost) {
  WatchState w = Make();
  w.OnDiscovery({Joined(10, "camera-sim", "hA", 100), Endpoint(100, 10, "nrmc/system/status", true)}, 0);
  EXPECT_EQ(w.OnStatus(Status("camera-sim", nrmc_system_STATE_READY, "waiting"), 100, 0),
            (std::vector<std::string>{"nrmc-monitor: status: camera-sim on hA (pid 100): READY (waiting)"}));
  EXPECT_TRUE(w.OnStatus(Status("camera-sim", nrmc_system_STATE_READY, "still waiting"), 100, 0).empty())
      << "same state: no line";
  EXPECT_EQ(w.OnStatus(Status("camera-sim", nrmc_system_STATE_RUNNING, "learning"), 100, 0),
            (std::vector<std::string>{"nrmc-monitor: status: camera-sim on hA (pid 100): READY -> RUNNING (learning)"}));
  EXPECT_TRUE(w.graph_running());
  // A status whose writer is not discovered keeps the sample's own host.
  EXPECT_EQ(w.OnStatus(Status("predictor", nrmc_system_STATE_STARTING, ""), 999, 0),
            (std::vector<std::string>{"nrmc-monitor: status: predictor on kernel-hostname (pid 100): STARTING"}));
}

TEST(MonitorWatchStateTest, DeadlinesOnlyWhileTheGraphRuns) {
  WatchState w = Make();  // deadline 5 periods, held 1 s
  const std::string image = "nrmc/camera/image";
  w.OnDiscovery({Joined(10, "camera-sim", "hA", 100), Endpoint(100, 10, "nrmc/system/status", true)}, 0);
  // Not running yet: silence is no miss.
  w.OnTopicSample(image, FrameTime{true, 10, 0.1}, 0);
  EXPECT_TRUE(w.OnTick(5000 * kMs).empty());
  w.OnStatus(Status("camera-sim", nrmc_system_STATE_RUNNING, "learning"), 100, 0);
  int64_t t = 5000 * kMs;
  for (uint64_t f = 11; f < 20; ++f, t += 10 * kMs) EXPECT_TRUE(w.OnTopicSample(image, {true, f, f * 0.01}, t).empty());
  int64_t last = t - 10 * kMs;
  // A gap that ends within the hold: one line with its length.
  EXPECT_TRUE(w.OnTick(last + 45 * kMs).empty()) << "within 5 periods (50 ms)";
  EXPECT_TRUE(w.OnTick(last + 60 * kMs).empty()) << "held";
  const auto gap = w.OnTopicSample(image, {true, 20, 0.2}, last + 300 * kMs);
  ASSERT_EQ(gap.size(), 1u);
  EXPECT_EQ(gap[0], "nrmc-monitor: deadline missed: nrmc/camera/image: gap of 0.300 s (deadline 50.0 ms = 5 x period "
                    "10.00 ms)");
  // A silence that lasts: reported after deadline + hold, once, then "ok" when samples come back.
  last += 300 * kMs;
  EXPECT_TRUE(w.OnTick(last + 100 * kMs).empty());
  EXPECT_TRUE(w.OnTick(last + 1000 * kMs).empty());
  const auto missed = w.OnTick(last + 1100 * kMs);
  ASSERT_EQ(missed.size(), 1u);
  EXPECT_EQ(missed[0], "nrmc-monitor: deadline missed: nrmc/camera/image: no sample for 1.100 s (deadline 50.0 ms = "
                       "5 x period 10.00 ms)");
  EXPECT_TRUE(w.OnTick(last + 3000 * kMs).empty()) << "once per silence";
  const auto ok = w.OnTopicSample(image, {true, 21, 0.21}, last + 3500 * kMs);
  ASSERT_EQ(ok.size(), 1u);
  EXPECT_EQ(ok[0], "nrmc-monitor: deadline ok: nrmc/camera/image: samples again after 3.500 s");
  // The run ends a moment after its last frame: the held silence is dropped.
  last += 3500 * kMs;
  EXPECT_TRUE(w.OnTick(last + 200 * kMs).empty());
  w.OnStatus(Status("camera-sim", nrmc_system_STATE_STOPPING, "run complete"), 100, 0);
  EXPECT_FALSE(w.graph_running());
  EXPECT_TRUE(w.OnTick(last + 5000 * kMs).empty());
}

TEST(MonitorWatchStateTest, CameraGoneMeansNotRunning) {
  WatchState w = Make();
  w.OnDiscovery({Joined(10, "camera-sim", "hA", 100), Endpoint(100, 10, "nrmc/system/status", true)}, 0);
  w.OnStatus(Status("camera-sim", nrmc_system_STATE_RUNNING, "learning"), 100, 0);
  EXPECT_TRUE(w.graph_running());
  w.OnDiscovery({Removed(DiscoveryEvent::Kind::kWriter, 100, 10)}, 0);
  EXPECT_FALSE(w.graph_running()) << "its status writer is gone";
}

TEST(MonitorWatchStateTest, IncompatibleQosOncePerPair) {
  WatchState w = Make();
  runtime::QosSummary reliable;
  reliable.reliability = runtime::ReliabilityKind::kReliable;
  const auto lines = w.OnDiscovery({Joined(10, "camera-sim", "hA", 100), Joined(11, "tracker", "hB", 101),
                                    Endpoint(100, 10, "nrmc/camera/image", true, runtime::QosSummary{}),
                                    Endpoint(110, 11, "nrmc/camera/image", false, reliable)},
                                   0);
  int found = 0;
  for (const std::string& l : lines) {
    if (l.rfind("nrmc-monitor: incompatible qos: ", 0) != 0) continue;
    ++found;
    EXPECT_EQ(l, "nrmc-monitor: incompatible qos: nrmc/camera/image: incompatible QoS between writer camera-sim@hA "
                 "(pid 100) and reader tracker@hB (pid 101): reliability: writer offers best-effort, reader requests "
                 "reliable");
  }
  EXPECT_EQ(found, 1) << Join(lines);
  // A second, compatible reader: nothing new.
  EXPECT_TRUE(w.OnDiscovery({Endpoint(111, 11, "nrmc/camera/image", false)}, 0).empty());
  // An incompatible reader that comes and goes within one batch: nothing either (and no crash).
  EXPECT_TRUE(w.OnDiscovery({Endpoint(112, 11, "nrmc/camera/image", false, reliable),
                             Removed(DiscoveryEvent::Kind::kReader, 112, 5)},
                            0)
                  .empty());
}

}  // namespace
}  // namespace nrmc::monitor
