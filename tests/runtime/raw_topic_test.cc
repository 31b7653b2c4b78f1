// runtime/raw_topic: serialized samples of every topic of the graph on real
// DDS (loopback): typed writer -> RawReader bytes -> RawWriter -> typed
// reader gives the same sample and the same bytes; the recorder's reader QoS
// matches every writer the project creates; malformed bytes are an error,
// never a crash.
//
// DDS domains (one per test, 76..79):
//   76 RawTopicTest.RoundTripEveryTopic
//   77 RawTopicTest.RecorderQosMatchesEveryWriter
//   78 RawTopicTest.SampleInfoAndDispose
#include "runtime/messages.h"
#include "runtime/raw_topic.h"

#include <cstring>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "runtime/endpoint.h"
#include "runtime/participant.h"
#include "runtime/types.h"

namespace nrmc::runtime {
namespace {

constexpr uint32_t kDomainRoundTrip = 76;
constexpr uint32_t kDomainQos = 77;
constexpr uint32_t kDomainInfo = 78;

Participant MakeParticipant(uint32_t domain, const std::string& name) {
  auto p = Participant::Create(domain, name);
  EXPECT_TRUE(p.ok()) << p.status().message();
  return std::move(p).value();
}

bool WaitFor(const std::function<bool()>& done, dds_duration_t timeout = DDS_SECS(10)) {
  const dds_time_t end = dds_time() + timeout;
  while (!done()) {
    if (dds_time() >= end) return false;
    dds_sleepfor(DDS_MSECS(5));
  }
  return true;
}

// Storage for the sequences and strings of the test samples (borrowed by them).
struct Storage {
  std::vector<double> d1 = {1.5, -2.25, 3e-300, 4e300, -0.0};
  std::vector<double> d2 = {0.125, 7, 8, 9, 10, 11, 12, 13};
  std::vector<double> d3 = {42};
  std::vector<uint8_t> pixels = std::vector<uint8_t>(64 * 48);
  std::vector<nrmc_vision_Feature> points;
  std::string client = "predictor-123-45678", reason = "persistent prediction error", component = "predictor",
              host = "host-a", detail = "model v2; update: armed", warning = "dropped: frame 7";
  Storage() {
    for (size_t i = 0; i < pixels.size(); ++i) pixels[i] = static_cast<uint8_t>(i * 37 + 11);
    for (int i = 0; i < 4; ++i) points.push_back({i, 100.25 + i, 200.5 - i, i % 2 == 0, i != 3});
  }
};

template <typename Seq, typename V>
void Lend(Seq* seq, std::vector<V>& v) {
  seq->_buffer = v.data();
  seq->_length = seq->_maximum = static_cast<uint32_t>(v.size());
  seq->_release = false;
}

nrmc_common_Stamps Stamps() { return {1000000001, 1000000002, 1000000003, 1000000004, 0, -6, 7}; }

nrmc_common_CameraState State(Storage& s) {
  nrmc_common_CameraState c{};
  c.frame = 1234567890123ull;
  c.t = 12.34;
  c.phase = nrmc_common_PHASE_CANCELLING;
  c.pose_jump = true;
  c.cancel_start = -1;
  for (int i = 0; i < 9; ++i) c.pose.rotation[i] = i == 0 || i == 4 || i == 8 ? 1.0 : 1e-17 * i;
  c.pose.translation[0] = 0.1;
  c.pose.translation[2] = -1;
  c.intrinsics = {800, 801.5, 320.25, 240.75, 640, 480};
  Lend(&c.depth, s.d2);
  return c;
}

// A filled sample of every topic's type, as raw memory of that type.
struct TestSample {
  std::shared_ptr<void> sample;
};

TestSample Make(const TopicInfo& t, Storage& s) {
  auto hold = [](auto v) {
    using V = decltype(v);
    return TestSample{std::shared_ptr<void>(new V(v), [](void* p) { delete static_cast<V*>(p); })};
  };
  const std::string name = t.name;
  if (name == topics::kImage) {
    auto m = std::make_shared<nrmc_camera_Image>();  // 315 kB: not on the stack
    m->camera_id = 3;
    m->stamps = Stamps();
    EXPECT_TRUE(nrmc::runtime::ToImageState(State(s), &m->state).ok());
    m->width = 64;
    m->height = 48;
    std::copy(s.pixels.begin(), s.pixels.end(), m->pixels);
    return TestSample{std::static_pointer_cast<void>(m)};
  }
  if (name == topics::kCameraState) return hold(State(s));
  if (name == topics::kGroundTruth) {
    nrmc_camera_GroundTruth m{};
    m.camera_id = 1;
    m.frame = 99;
    m.t = 0.99;
    m.phase = nrmc_common_PHASE_DONE;
    m.residual_px = 0.5;
    m.passive_px = 12.5;
    Lend(&m.reference_px, s.d2);
    Lend(&m.oracle_feedforward, s.d1);
    // oracle_lead stays empty: an empty sequence must survive too
    return hold(m);
  }
  if (name == topics::kObjectModel) {
    nrmc_camera_ObjectModel m{};
    m.camera_id = 2;
    Lend(&m.points_w, s.d1);
    return hold(m);
  }
  if (name == topics::kFeatures || name == topics::kDesiredFeatures) {
    nrmc_vision_Features m{};
    m.camera_id = 4;
    m.stamps = Stamps();
    m.state = State(s);
    Lend(&m.points, s.points);
    return hold(m);
  }
  if (name == topics::kModel) {
    nrmc_model_AppearanceModel m{};
    m.model_id = 0;
    m.version = 2;
    m.created_ns = 1700000000123456789;
    m.learned_frames = 1000;
    m.dt = 0.01;
    m.dim = 8;
    m.k = 1;
    m.theta = 0.99;
    Lend(&m.mean, s.d2);
    Lend(&m.basis, s.d2);
    Lend(&m.eigenvalues, s.d1);
    m.knots = 5;
    Lend(&m.control_points, s.d1);
    m.period_s = 2.0001;
    m.fit_rms = 1e-9;
    m.reference_pose = State(s).pose;
    return hold(m);
  }
  if (name == topics::kUpdateRequest) {
    nrmc_model_UpdateRequest m{};
    m.client = s.client.data();
    m.seq = 7;
    m.base_version = 1;
    m.dim = 8;
    Lend(&m.appearances, s.d2);
    Lend(&m.times, s.d3);
    m.error_px = 3.5;
    m.reason = s.reason.data();
    return hold(m);
  }
  if (name == topics::kUpdateReply) {
    nrmc_model_UpdateReply m{};
    m.client = s.client.data();
    m.seq = 7;
    m.ok = false;
    m.error = s.reason.data();
    m.version = 1;
    m.k = 2;
    m.period_s = 2;
    m.elapsed_ms = 12.5;
    return hold(m);
  }
  if (name == topics::kPrediction) {
    nrmc_control_Prediction m{};
    m.camera_id = 5;
    m.stamps = Stamps();
    m.frame = 1001;
    m.t = 10.01;
    m.model_version = 1;
    m.observed = true;
    m.usable = true;
    m.phase = 0.3333333333333333;
    m.rate_hz = 0.5;
    Lend(&m.feedforward, s.d2);
    Lend(&m.predicted_reference, s.d2);
    m.rejected_observations = 2;
    m.reacquisitions = 1;
    return hold(m);
  }
  if (name == topics::kTwist) {
    nrmc_control_Twist m{};
    m.camera_id = 6;
    m.stamps = Stamps();
    m.frame = 1001;
    m.t = 10.01;
    m.phase = nrmc_common_PHASE_CANCELLING;
    m.mode = 3;
    for (int i = 0; i < 6; ++i) m.velocity[i] = 0.1 * (i + 1) - 0.35;
    m.limited = true;
    m.feedforward_used = true;
    m.error_norm = 0.002;
    m.feedforward_skipped = 1;
    m.limited_frames = 2;
    m.lost_feature_frames = 3;
    return hold(m);
  }
  if (name == topics::kStatus) {
    nrmc_system_ComponentStatus m{};
    m.component = s.component.data();
    m.pid = 4242;
    m.host = s.host.data();
    m.state = nrmc_system_STATE_DEGRADED;
    m.detail = s.detail.data();
    m.progress = -1;
    m.frames = 12345;
    m.dropped = 1;
    m.last_warning = s.warning.data();
    m.stamp_ns = 1700000000000000000;
    return hold(m);
  }
  ADD_FAILURE() << "no test sample for " << name;
  return {};
}

// A typed endpoint pair created from a descriptor (the raw API has no C++ type).
struct TypedPair {
  Entity topic, writer, reader;
};
TypedPair MakeTyped(const Participant& wp, const Participant& rp, const TopicInfo& t, Entity* reader_topic) {
  TypedPair e;
  e.topic = Entity(dds_create_topic(wp.get(), t.descriptor, t.name, nullptr, nullptr));
  *reader_topic = Entity(dds_create_topic(rp.get(), t.descriptor, t.name, nullptr, nullptr));
  Qos wq = MakeQos(t.lockstep.qos, t.lockstep.params);
  e.writer = Entity(dds_create_writer(wp.get(), e.topic.get(), wq.get(), nullptr));
  Qos rq = MakeQos(t.lockstep.qos, t.lockstep.params);
  e.reader = Entity(dds_create_reader(rp.get(), reader_topic->get(), rq.get(), nullptr));
  EXPECT_GT(e.writer.get(), 0) << t.name;
  EXPECT_GT(e.reader.get(), 0) << t.name;
  return e;
}

// Every topic: a typed writer's sample comes out of a RawReader as bytes;
// those bytes through a RawWriter reach a typed reader as the same sample
// and a RawReader as the same bytes.
TEST(RawTopicTest, RoundTripEveryTopic) {
  Participant a = MakeParticipant(kDomainRoundTrip, "raw-a");
  Participant b = MakeParticipant(kDomainRoundTrip, "raw-b");
  Storage storage;
  ASSERT_EQ(KnownTopics().size(), 12u);
  for (const TopicInfo& t : KnownTopics()) {
    SCOPED_TRACE(t.name);
    const TestSample original = Make(t, storage);
    ASSERT_TRUE(original.sample);
    Entity reader_topic;
    TypedPair typed = MakeTyped(a, b, t, &reader_topic);
    Qos rq = RecorderReaderQos(t.lockstep);
    auto raw_r = RawReader::Create(b, t, rq.get());
    ASSERT_TRUE(raw_r.ok()) << raw_r.status().message();
    auto raw_w = RawWriter::Create(a, t, t.lockstep);
    ASSERT_TRUE(raw_w.ok()) << raw_w.status().message();
    ASSERT_TRUE(WaitFor([&] {
      dds_publication_matched_status_t s{};
      dds_get_publication_matched_status(typed.writer.get(), &s);
      return s.current_count == 2 && raw_r->Matched() == 2 && raw_w->Matched() == 2;
    })) << "discovery";

    // 1. typed -> raw bytes.
    ASSERT_EQ(dds_write(typed.writer.get(), original.sample.get()), DDS_RETCODE_OK);
    std::vector<RawSample> got;
    ASSERT_TRUE(WaitFor([&] { return raw_r->Take(&got).ok() && !got.empty(); }));
    ASSERT_EQ(got.size(), 1u);
    const std::string bytes = got[0].cdr;
    EXPECT_EQ(got[0].kind, SampleKind::kData);
    EXPECT_TRUE(got[0].has_writer_guid);
    EXPECT_GT(got[0].source_timestamp_ns, 0);
    // Our serializer writes what Cyclone wrote (header, padding and all).
    EXPECT_EQ(EncodeCdr(t.descriptor, original.sample.get()), bytes);
    ASSERT_GE(bytes.size(), 8u);
    EXPECT_EQ(bytes[0], 0x00);
    EXPECT_EQ(bytes[1], 0x01) << "CDR_LE";
    EXPECT_EQ(bytes.size() % 4, 0u);
    // Drain the typed reader (it got the typed write too).
    {
      void* ptrs[4] = {nullptr};
      dds_sample_info_t infos[4];
      ASSERT_TRUE(WaitFor([&] {
        const int n = dds_take(typed.reader.get(), ptrs, infos, 4, 4);
        if (n > 0) dds_return_loan(typed.reader.get(), ptrs, n);
        return n > 0;
      }));
    }

    // 2. raw bytes -> RawWriter -> typed reader: the same sample.
    ASSERT_TRUE(raw_w->Write(bytes).ok());
    void* ptrs[1] = {nullptr};
    dds_sample_info_t info{};
    ASSERT_TRUE(WaitFor([&] { return dds_take(typed.reader.get(), ptrs, &info, 1, 1) == 1; }));
    ASSERT_TRUE(info.valid_data);
    // Field by field is what the serialized form says: equal bytes <=> every
    // field equal (doubles bit for bit, sequences with their lengths).
    EXPECT_EQ(EncodeCdr(t.descriptor, ptrs[0]), EncodeCdr(t.descriptor, original.sample.get()));
    dds_return_loan(typed.reader.get(), ptrs, 1);

    // 3. ... and the bytes a raw reader receives from the RawWriter are the recorded ones.
    got.clear();
    ASSERT_TRUE(WaitFor([&] { return raw_r->Take(&got).ok() && !got.empty(); }));
    ASSERT_EQ(got.size(), 1u);
    EXPECT_EQ(got[0].cdr, bytes);
    EXPECT_NE(got[0].publication_handle, 0u);
  }
}

// Spot checks of the decoded fields (the bytes comparison above covers them all).
TEST(RawTopicTest, DecodeGivesTheFields) {
  Storage storage;
  const TopicInfo* t = FindTopic(topics::kPrediction);
  ASSERT_NE(t, nullptr);
  const TestSample p = Make(*t, storage);
  auto d = DecodeCdr(t->descriptor, EncodeCdr(t->descriptor, p.sample.get()));
  ASSERT_TRUE(d.ok()) << d.status().message();
  const auto* m = d->as<nrmc_control_Prediction>();
  EXPECT_EQ(m->frame, 1001u);
  EXPECT_EQ(m->phase, 0.3333333333333333);
  EXPECT_EQ(m->stamps.servo_in_ns, -6);
  ASSERT_EQ(m->feedforward._length, storage.d2.size());
  for (size_t i = 0; i < storage.d2.size(); ++i) EXPECT_EQ(m->feedforward._buffer[i], storage.d2[i]);
  EXPECT_EQ(m->object_lead._length, 0u);
  const TopicInfo* st = FindTopic(topics::kStatus);
  const TestSample s = Make(*st, storage);
  auto ds = DecodeCdr(st->descriptor, EncodeCdr(st->descriptor, s.sample.get()));
  ASSERT_TRUE(ds.ok());
  EXPECT_STREQ(ds->as<nrmc_system_ComponentStatus>()->detail, "model v2; update: armed");
  EXPECT_EQ(ds->as<nrmc_system_ComponentStatus>()->state, nrmc_system_STATE_DEGRADED);
}

// The other byte order decodes to the same sample (normalised on the way in).
TEST(RawTopicTest, BigEndianDecodesToTheSameSample) {
  Storage storage;
  for (const TopicInfo& t : KnownTopics()) {
    SCOPED_TRACE(t.name);
    const TestSample original = Make(t, storage);
    const std::string le = EncodeCdr(t.descriptor, original.sample.get(), CdrByteOrder::kLittle);
    const std::string be = EncodeCdr(t.descriptor, original.sample.get(), CdrByteOrder::kBig);
    EXPECT_NE(le, be);
    EXPECT_EQ(be[1], 0x00);
    auto d = DecodeCdr(t.descriptor, be);
    ASSERT_TRUE(d.ok()) << d.status().message();
    EXPECT_EQ(EncodeCdr(t.descriptor, d->get(), CdrByteOrder::kLittle), le);
  }
}

// Truncated, extended-with-garbage and bit-flipped bytes: an error or a
// valid sample, never a crash; too short is always an error.
TEST(RawTopicTest, MalformedBytesAreErrorsNotCrashes) {
  Storage storage;
  std::mt19937 rng(7);
  for (const TopicInfo& t : KnownTopics()) {
    SCOPED_TRACE(t.name);
    const TestSample original = Make(t, storage);
    const std::string good = EncodeCdr(t.descriptor, original.sample.get());
    ASSERT_TRUE(DecodeCdr(t.descriptor, good).ok());
    for (size_t n = 0; n < good.size(); ++n) {
      // Cutting only padding leaves a valid sample; anything shorter than the
      // payload must be refused.
      const size_t pad = static_cast<unsigned char>(good[3]) & 3u;
      if (n >= good.size() - pad) continue;
      auto d = DecodeCdr(t.descriptor, std::string_view(good.data(), n));
      EXPECT_FALSE(d.ok()) << "truncated to " << n << " of " << good.size() << " bytes";
    }
    for (int trial = 0; trial < 300; ++trial) {
      std::string bad = good;
      const int flips = 1 + static_cast<int>(rng() % 4);
      for (int f = 0; f < flips; ++f) bad[rng() % bad.size()] ^= static_cast<char>(1u << (rng() % 8));
      (void)DecodeCdr(t.descriptor, bad);  // must not crash; either outcome is fine
    }
    std::string bad_header = good;
    bad_header[1] = 0x05;  // not a representation id
    auto d = DecodeCdr(t.descriptor, bad_header);
    ASSERT_FALSE(d.ok());
    EXPECT_NE(d.status().message().find("representation"), std::string::npos) << d.status().message();
  }
  // A sequence length far beyond the data.
  const TopicInfo* om = FindTopic(topics::kObjectModel);
  std::string huge = EncodeCdr(om->descriptor, Make(*om, storage).sample.get());
  huge[8] = huge[9] = huge[10] = static_cast<char>(0x7f);
  EXPECT_FALSE(DecodeCdr(om->descriptor, huge).ok());
  // A RawWriter refuses what does not decode and names the topic (no DDS traffic needed).
}

// XCDR2 is refused: Cyclone 0.10.2's normaliser checks an XCDR2 sequence of
// doubles against half its length, so these bytes (12 doubles announced, room
// for 8) passed it and the decode read (and, big-endian, byte-swapped) past the
// buffer (found by tests/fuzz/cdr_fuzz under ASan). The same bytes as XCDR1
// are refused by the length check.
TEST(RawTopicTest, Xcdr2IsRefusedBeforeCycloneNormalisesIt) {
  const TopicInfo* om = FindTopic(topics::kObjectModel);
  std::string bytes("\x00\x06\x00\x00", 4);             // CDR2_BE, no padding
  bytes += std::string("\x00\x00\x00\x00", 4);          // camera_id
  bytes += std::string("\x00\x00\x00\x0c", 4);          // points_w: 12 doubles (96 bytes) ...
  bytes += std::string(64, '\x3f');                       // ... of which 64 bytes are there
  auto xcdr2 = DecodeCdr(om->descriptor, bytes);
  ASSERT_FALSE(xcdr2.ok());
  EXPECT_NE(xcdr2.status().message().find("XCDR2"), std::string::npos) << xcdr2.status().message();
  bytes[1] = 0x00;  // CDR_BE: XCDR1
  EXPECT_FALSE(DecodeCdr(om->descriptor, bytes).ok());
  bytes[1] = 0x07;  // CDR2_LE
  EXPECT_FALSE(DecodeCdr(om->descriptor, bytes).ok());
}

// The recorder's reader matches every writer port of the table (lockstep and
// realtime variants), and a reliable reader does not match a best-effort
// writer (the mismatch the recorder warns about).
TEST(RawTopicTest, RecorderQosMatchesEveryWriter) {
  Participant a = MakeParticipant(kDomainQos, "qos-a");
  Participant b = MakeParticipant(kDomainQos, "qos-b");
  for (const TopicInfo& t : KnownTopics()) {
    for (const Port* port : {&t.lockstep, &t.realtime}) {
      SCOPED_TRACE(std::string(t.name) + " " + DescribeQos(port->qos, port->params));
      auto w = RawWriter::Create(a, t, *port);
      ASSERT_TRUE(w.ok()) << w.status().message();
      Qos q = RecorderReaderQos(*port);
      auto r = RawReader::Create(b, t, q.get());
      ASSERT_TRUE(r.ok()) << r.status().message();
      EXPECT_TRUE(WaitFor([&] { return r->Matched() == 1 && w->Matched() == 1; }));
      EXPECT_EQ(r->IncompatibleWriters(), 0u);
    }
  }
  const TopicInfo* image = FindTopic(topics::kImage);
  ASSERT_NE(image->lockstep.qos, image->realtime.qos);
  auto best_effort = RawWriter::Create(a, *image, image->realtime);
  ASSERT_TRUE(best_effort.ok());
  Qos reliable = RecorderReaderQos(image->lockstep);
  auto r = RawReader::Create(b, *image, reliable.get());
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(WaitFor([&] { return r->IncompatibleWriters() >= 1; })) << "no incompatible-QoS report";
  EXPECT_EQ(DescribeRecorderReaderQos(image->lockstep), "reliable, keep-all");
  EXPECT_EQ(DescribeRecorderReaderQos(image->realtime), "best-effort, keep-all");
  EXPECT_EQ(DescribeRecorderReaderQos(FindTopic(topics::kModel)->lockstep), "reliable, keep-all, transient-local");
}

// Sample info: the writer's GUID, the source timestamp, a dispose as a
// key-only sample; a late transient-local reader still gets the model.
TEST(RawTopicTest, SampleInfoAndDispose) {
  Participant a = MakeParticipant(kDomainInfo, "info-a");
  Participant b = MakeParticipant(kDomainInfo, "info-b");
  Storage storage;
  const TopicInfo* t = FindTopic(topics::kModel);
  Entity topic(dds_create_topic(a.get(), t->descriptor, t->name, nullptr, nullptr));
  Qos wq = MakeQos(t->lockstep.qos, t->lockstep.params);
  Entity writer(dds_create_writer(a.get(), topic.get(), wq.get(), nullptr));
  ASSERT_GT(writer.get(), 0);
  const TestSample m = Make(*t, storage);
  const dds_time_t before = dds_time();
  ASSERT_EQ(dds_write(writer.get(), m.sample.get()), DDS_RETCODE_OK);
  // The reader comes later: transient-local brings the model anyway.
  Qos rq = RecorderReaderQos(t->lockstep);
  auto r = RawReader::Create(b, *t, rq.get());
  ASSERT_TRUE(r.ok());
  std::vector<RawSample> got;
  ASSERT_TRUE(WaitFor([&] { return r->Take(&got).ok() && !got.empty(); }));
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].kind, SampleKind::kData);
  EXPECT_GE(got[0].source_timestamp_ns, before);
  EXPECT_LE(got[0].source_timestamp_ns, got[0].received_wall_ns);
  EXPECT_GT(got[0].received_mono_ns, 0);
  dds_guid_t guid{};
  ASSERT_EQ(dds_get_guid(writer.get(), &guid), DDS_RETCODE_OK);
  ASSERT_TRUE(got[0].has_writer_guid);
  EXPECT_EQ(std::memcmp(got[0].writer_guid.data(), guid.v, 16), 0);
  ASSERT_EQ(dds_dispose(writer.get(), m.sample.get()), DDS_RETCODE_OK);
  got.clear();
  ASSERT_TRUE(WaitFor([&] { return r->Take(&got).ok() && !got.empty(); }));
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].kind, SampleKind::kDisposed);
  EXPECT_FALSE(got[0].cdr.empty()) << "the key of the disposed instance";
  // The RawWriter refuses bytes that are not a model and names the topic.
  auto w = RawWriter::Create(a, *t, t->lockstep);
  ASSERT_TRUE(w.ok());
  const Status bad = w->Write(std::string("\x00\x01\x00\x00\x01", 5));
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.code(), Code::kInvalidArgument);
  EXPECT_NE(bad.message().find(topics::kModel), std::string::npos) << bad.message();
}

}  // namespace
}  // namespace nrmc::runtime
