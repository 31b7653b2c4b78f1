// monitor/report.h, monitor/sample_format.h, monitor/args.h and
// monitor/topic_table.h without DDS: the ps rows (sorting, status by writer,
// fallbacks), topics' warnings, the hz line format, echo bodies, and the
// command line (ranges, unknown topics, options per subcommand).
#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "monitor/args.h"
#include "monitor/report.h"
#include "monitor/sample_format.h"
#include "monitor/topic_table.h"

namespace nrmc::monitor {
namespace {

using runtime::DiscoverySnapshot;
using runtime::EndpointInfo;
using runtime::ParticipantInfo;

ParticipantInfo P(uint64_t handle, const std::string& component, const std::string& host, int pid) {
  ParticipantInfo p;
  p.handle = handle;
  p.entity_name = component;
  if (!component.empty()) p.properties[runtime::kPropertyComponent] = component;
  if (!host.empty()) p.properties[runtime::kPropertyHost] = host;
  p.properties[runtime::kPropertyCycloneHostname] = "kernel";
  p.properties[runtime::kPropertyCyclonePid] = std::to_string(pid);
  return p;
}

EndpointInfo E(uint64_t handle, uint64_t participant, const std::string& topic, bool writer,
               runtime::QosSummary qos = {}) {
  EndpointInfo e;
  e.handle = handle;
  e.participant_handle = participant;
  e.topic = topic;
  e.type = "nrmc::T";
  e.writer = writer;
  e.qos = qos;
  return e;
}

TEST(MonitorPsTest, RowsSortedByHostThenComponentWithTheirStatus) {
  DiscoverySnapshot s;
  s.participants[1] = P(1, "nrmc-monitor", "hM", 9);
  s.participants[2] = P(2, "servo-controller", "h2", 30);
  s.participants[3] = P(3, "camera-sim", "h2", 10);
  s.participants[4] = P(4, "predictor", "h1", 20);
  s.participants[5] = P(5, "", "", 40);  // a foreign participant: no nrmc properties
  s.participants[5].properties[runtime::kPropertyCycloneProcessName] = "ddsperf";
  s.participants[5].entity_name.clear();
  s.writers[30] = E(30, 3, "nrmc/system/status", true);
  StatusInfo st;
  st.component = "camera-sim";
  st.state = nrmc_system_STATE_RUNNING;
  st.detail = "learning";
  st.frames = 1234;
  st.dropped = 2;
  const std::vector<PsRow> rows = PsRows(s, /*self=*/1, {{30, st}, {999, st}});
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(rows[0].host, "h1");
  EXPECT_EQ(rows[1].component, "camera-sim");
  EXPECT_EQ(rows[2].component, "servo-controller");
  EXPECT_EQ(rows[3].host, "kernel");
  EXPECT_EQ(rows[3].component, "ddsperf");
  EXPECT_EQ(rows[3].pid, 40);
  ASSERT_TRUE(rows[1].status.has_value());
  EXPECT_FALSE(rows[0].status.has_value());
  const std::string text = FormatPs(rows);
  EXPECT_EQ(text.substr(0, text.find('\n')), "HOST    PID  COMPONENT         STATE    FRAMES  DROPPED  DETAIL");
  EXPECT_NE(text.find("h2       10  camera-sim        RUNNING    1234        2  learning"), std::string::npos) << text;
  EXPECT_NE(text.find("(no status)"), std::string::npos);
}

TEST(MonitorTopicsTest, WarningsForIncompatiblePairsAndOneSidedTopics) {
  DiscoverySnapshot s;
  s.participants[1] = P(1, "nrmc-monitor", "hM", 9);
  s.participants[2] = P(2, "camera-sim", "h1", 10);
  s.participants[3] = P(3, "feature-tracker", "h2", 11);
  runtime::QosSummary reliable;
  reliable.reliability = runtime::ReliabilityKind::kReliable;
  s.writers[20] = E(20, 2, "nrmc/camera/image", true, runtime::QosSummary{});  // best-effort
  s.readers[21] = E(21, 3, "nrmc/camera/image", false, reliable);
  s.writers[22] = E(22, 2, "nrmc/camera/ground_truth", true, reliable);
  s.readers[23] = E(23, 3, "nrmc/vision/object", false);
  s.readers[24] = E(24, 1, "nrmc/camera/ground_truth", false);  // the monitor's own: left out
  const std::vector<std::string> w = TopicWarnings(s, 1);
  ASSERT_EQ(w.size(), 3u);
  EXPECT_EQ(w[0],
            "nrmc/camera/image: incompatible QoS between writer camera-sim@h1 (pid 10) and reader feature-tracker@h2 "
            "(pid 11): reliability: writer offers best-effort, reader requests reliable");
  EXPECT_EQ(w[1], "nrmc/camera/ground_truth: writers but no readers (info): camera-sim@h1 (pid 10)");
  EXPECT_EQ(w[2], "nrmc/vision/object: readers but no writers (info): feature-tracker@h2 (pid 11)");
  const std::string text = FormatTopics(s, 1, false);
  EXPECT_NE(text.find("nrmc/camera/image  nrmc::T  (1 writer, 1 reader)\n"), std::string::npos) << text;
  EXPECT_NE(text.find("  writer  camera-sim@h1 (pid 10)       best-effort, volatile, keep-last 1\n"), std::string::npos)
      << text;
  EXPECT_NE(text.find("WARNINGS\n"), std::string::npos);
  EXPECT_NE(FormatTopics(s, 1, true).find("guid "), std::string::npos);
}

TEST(MonitorTopicsTest, DifferentTypesOnOneTopicAreAProblem) {
  EndpointInfo w = E(1, 1, "t", true), r = E(2, 2, "t", false);
  r.type = "other::T";
  const auto p = PairProblems(w, r);
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p[0].policy, "type");
  EXPECT_TRUE(PairProblems(w, E(3, 2, "t", false)).empty());
}

TEST(MonitorHzTest, LineFormat) {
  RateStats r;
  r.samples = 500;
  r.rate_hz = 100.02;
  r.min_interval_s = 0.0098;
  r.max_interval_s = 0.0103;
  r.std_interval_s = 0.0001;
  EXPECT_EQ(FormatHzLine("nrmc/camera/image", r),
            "nrmc/camera/image: 100.02 Hz  (min 9.8 ms  max 10.3 ms  std 0.1 ms  window 500)");
  r.span_s = 4.99;
  EXPECT_EQ(FormatHzSummary("nrmc/camera/image", r).rfind("nrmc-monitor hz: nrmc/camera/image: mean 100.02 Hz over 4.99 s (500 samples", 0), 0u);
  EXPECT_EQ(FormatHzLine("x", RateStats{}), "x: no rate yet (0 samples in the window)");
  FrameCoverage frames;
  for (uint64_t f = 1000; f < 1500; ++f) frames.Add(f);
  const std::string summary = FormatHzSummary("nrmc/camera/image", r, &frames);
  EXPECT_EQ(summary.substr(summary.find("; frames")), "; frames 1000..1499, 0 not received") << summary;
}

TEST(MonitorEchoTest, TwistShowsItsSixValues) {
  nrmc_control_Twist t{};
  t.frame = 42;
  t.t = 0.42;
  t.phase = nrmc_common_PHASE_CANCELLING;
  t.mode = 3;
  const double v[6] = {0.5, -1.25, 2e-3, 0.125, -0.0625, 3.5};
  for (int i = 0; i < 6; ++i) t.velocity[i] = v[i];
  const std::string body = FormatBody(t);
  EXPECT_NE(body.find("frame: 42  t: 0.4200 s  phase: cancelling"), std::string::npos) << body;
  EXPECT_NE(body.find("velocity: vx 0.500000  vy -1.250000  vz 0.002000  (m/s)  wx 0.125000  wy -0.062500  wz 3.500000"),
            std::string::npos)
      << body;
}

TEST(MonitorEchoTest, ImageShowsSizesNotPixels) {
  auto image = std::make_unique<nrmc_camera_Image>();  // 315 kB: not on the stack
  nrmc_camera_Image& m = *image;
  m.width = 640;
  m.height = 480;
  std::fill(m.pixels, m.pixels + 640 * 480, 7);
  m.state.frame = 5;
  m.stamps.capture_ns = 1000000000;
  m.stamps.tracker_in_ns = 1000500000;
  const std::string body = FormatBody(m);
  EXPECT_NE(body.find("image: 640 x 480 mono8, 307200 pixel bytes\n"), std::string::npos) << body;
  EXPECT_NE(body.find("tracker_in +0.500 ms"), std::string::npos) << body;
  EXPECT_LT(body.size(), 1000u) << "no pixel dump";
}

TEST(MonitorEchoTest, FeaturesShowTheFirstPointsAndStatusEveryField) {
  std::vector<nrmc_vision_Feature> pts(6);
  for (int i = 0; i < 6; ++i) pts[i] = {i, 100.0 + i, 200.0 + i, i != 2, true};
  nrmc_vision_Features f{};
  f.points._buffer = pts.data();
  f.points._length = 6;
  f.state.frame = 9;
  const std::string body = FormatBody(f);
  EXPECT_NE(body.find("points: 6 (5 measured, 6 valid)"), std::string::npos) << body;
  EXPECT_NE(body.find("id 2  u 102.000  v 202.000  coasting"), std::string::npos) << body;
  EXPECT_EQ(body.find("id 4 "), std::string::npos) << "only the first four";
  EXPECT_NE(body.find("... 2 more"), std::string::npos);

  nrmc_system_ComponentStatus s{};
  s.component = const_cast<char*>("predictor");
  s.pid = 77;
  s.host = const_cast<char*>("vm");
  s.state = nrmc_system_STATE_DEGRADED;
  s.detail = const_cast<char*>("model v2");
  s.progress = 0.5;
  s.frames = 10;
  s.dropped = 3;
  s.last_warning = const_cast<char*>("bad sample");
  const std::string st = FormatBody(s);
  for (const char* want : {"component: \"predictor\"", "pid: 77  host: \"vm\"", "state: DEGRADED  progress: 0.5",
                           "detail: \"model v2\"", "frames: 10  dropped: 3", "last_warning: \"bad sample\"", "stamp: "})
    EXPECT_NE(st.find(want), std::string::npos) << want << "\n" << st;
}

// The monitor's table is runtime::KnownTopics() (names, order, types, latched) plus its own columns.
TEST(MonitorTopicTableTest, IsTheRuntimeTableWithTheMonitorsColumns) {
  const std::vector<runtime::TopicInfo>& known = runtime::KnownTopics();
  ASSERT_EQ(OurTopics().size(), known.size());
  for (size_t i = 0; i < known.size(); ++i) {
    EXPECT_STREQ(OurTopics()[i].name, known[i].name) << i;
    EXPECT_EQ(TypeName(OurTopics()[i].type), known[i].descriptor->m_typename) << known[i].name;
    EXPECT_EQ(OurTopics()[i].latched, runtime::IsTransientLocal(known[i].lockstep)) << known[i].name;
  }
  for (const char* latched : {"nrmc/camera/object_model", "nrmc/vision/desired_features", "nrmc/model/appearance",
                              "nrmc/system/status"})
    EXPECT_TRUE(FindOurTopic(latched)->latched) << latched;
  EXPECT_FALSE(FindOurTopic("nrmc/camera/image")->latched);
}

TEST(MonitorTopicTableTest, EveryRuntimeTopicWithItsType) {
  EXPECT_EQ(OurTopics().size(), 12u);
  ASSERT_NE(FindOurTopic("nrmc/camera/image"), nullptr);
  EXPECT_EQ(TypeName(FindOurTopic("nrmc/camera/image")->type), "nrmc::camera::Image");
  EXPECT_EQ(TypeName(FindOurTopic("nrmc/vision/desired_features")->type), "nrmc::vision::Features");
  EXPECT_EQ(TypeName(FindOurTopic("nrmc/system/status")->type), "nrmc::system::ComponentStatus");
  EXPECT_EQ(FindOurTopic("nrmc/nope"), nullptr);
  EXPECT_EQ(PeriodicTopics().size(), 6u);
  EXPECT_TRUE(MonitorQos(*FindOurTopic("nrmc/model/appearance"), true).transient_local);
  EXPECT_FALSE(MonitorQos(*FindOurTopic("nrmc/model/appearance"), false).transient_local);
  EXPECT_FALSE(MonitorQos(*FindOurTopic("nrmc/camera/image"), true).reliable);
}

Result<Args> Parse(std::vector<std::string> v) { return ParseArgs(v); }

TEST(MonitorArgsTest, DefaultsAndValues) {
  auto a = Parse({"ps"});
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(a->command, Command::kPs);
  EXPECT_EQ(a->domain, 0u);
  EXPECT_EQ(a->wait_s, 2);
  a = Parse({"hz", "nrmc/camera/image", "--domain", "230", "--duration", "5", "--window", "2"});
  ASSERT_TRUE(a.ok()) << a.status().message();
  EXPECT_EQ(a->domain, 230u);
  EXPECT_EQ(a->duration_s, 5);
  EXPECT_EQ(a->window_s, 2);
  EXPECT_EQ(a->topics, std::vector<std::string>{"nrmc/camera/image"});
  a = Parse({"latency"});
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(a->duration_s, 5) << "latency's default";
  a = Parse({"watch"});
  ASSERT_TRUE(a.ok());
  // Not the image by default (its bandwidth); the features stall with it.
  EXPECT_EQ(a->deadline_topics,
            (std::vector<std::string>{"nrmc/vision/features", "nrmc/control/prediction", "nrmc/control/twist"}));
  a = Parse({"watch", "--deadline-topics", "none"});
  ASSERT_TRUE(a.ok());
  EXPECT_TRUE(a->deadline_topics.empty());
  a = Parse({"watch", "--deadline-topics", "nrmc/control/twist,nrmc/camera/state"});
  ASSERT_TRUE(a.ok()) << a.status().message();
  EXPECT_EQ(a->deadline_topics.size(), 2u);
  EXPECT_EQ(Parse({"--help"})->command, Command::kHelp);
  EXPECT_EQ(Parse({"echo", "--help"})->command, Command::kHelp);
}

TEST(MonitorArgsTest, ErrorsNameTheBadArgument) {
  auto message = [](std::vector<std::string> v) {
    auto a = ParseArgs(v);
    EXPECT_FALSE(a.ok());
    return a.ok() ? std::string() : a.status().message();
  };
  EXPECT_EQ(message({"ps", "--domain", "231"}), "--domain 231: not an integer in [0, 230]");
  EXPECT_EQ(message({"ps", "--domain", "-1"}), "--domain -1: not an integer in [0, 230]");
  EXPECT_EQ(message({"ps", "--domain", "x"}), "--domain x: not an integer in [0, 230]");
  EXPECT_EQ(message({"ps", "--domain"}), "--domain needs a value");
  EXPECT_EQ(message({"ps", "--wait", "-2"}), "--wait -2: not a number of seconds in [0, 3600]");
  EXPECT_EQ(message({"ps", "--verbose"}), "'--verbose' is not an option of 'ps' (see --help)");
  EXPECT_EQ(message({"frobnicate"}), "unknown subcommand 'frobnicate' (ps, topics, hz, echo, latency, watch)");
  EXPECT_EQ(message({}), "no subcommand (ps, topics, hz, echo, latency, watch)");
  EXPECT_EQ(message({"hz"}).rfind("'hz' needs a TOPIC (known: nrmc/camera/image, ", 0), 0u);
  EXPECT_EQ(message({"hz", "nrmc/camera/imag"}).rfind("unknown topic 'nrmc/camera/imag' (known: nrmc/camera/image, ", 0), 0u);
  EXPECT_EQ(message({"hz", "nrmc/camera/image", "--duration", "5", "--count", "3"}),
            "hz: --duration and --count exclude each other");
  EXPECT_EQ(message({"hz", "nrmc/camera/image", "nrmc/control/twist"}), "'hz': unexpected argument 'nrmc/control/twist'");
  EXPECT_EQ(message({"echo", "nrmc/control/twist", "--count", "0"}), "--count 0: not an integer in [1, 1000000000]");
  EXPECT_EQ(message({"latency", "nrmc/x"}).rfind("unknown topic 'nrmc/x'", 0), 0u);
  EXPECT_EQ(message({"watch", "--deadline-topics", "nrmc/model/appearance"}).rfind(
                "--deadline-topics: 'nrmc/model/appearance' is not a periodic topic", 0),
            0u);
  EXPECT_EQ(message({"hz", "nrmc/camera/image", "--window", "0"}), "--window 0: not a number of seconds in (0, 3600]");
}

}  // namespace
}  // namespace nrmc::monitor
