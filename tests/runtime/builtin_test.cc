// runtime/builtin.h: the RxO compatibility rules (against the DDS 1.4 table,
// each policy both ways, and against Cyclone's own matching), QoS summaries
// of the project's profiles, the participant property fallbacks, and the
// built-in topic snapshot on real DDS (two participants of one process with
// different NRMC_HOST, a writer/reader pair's QoS read back, an incompatible
// pair reported).
//
// DDS domains (one per test, 72..75):
//   72 SnapshotSeesTwoParticipantsWithTheirProperties
//   73 SnapshotReadsBackEndpointQos
//   74 IncompatiblePairIsReportedAndCycloneAgrees
//   75 RulesAgreeWithCycloneMatching
#include "runtime/builtin.h"

#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <functional>
#include <string>
#include <vector>

#include <dds/dds.h>
#include <gtest/gtest.h>

#include "runtime/participant.h"
#include "runtime/qos.h"
#include "runtime/types.h"

namespace nrmc::runtime {
namespace {

constexpr uint32_t kDomainProperties = 72;
constexpr uint32_t kDomainEndpointQos = 73;
constexpr uint32_t kDomainIncompatible = 74;
constexpr uint32_t kDomainCyclone = 75;

constexpr int64_t kMs = 1000000;
constexpr int64_t kS = 1000000000;

std::vector<std::string> Policies(const std::vector<QosMismatch>& m) {
  std::vector<std::string> out;
  for (const QosMismatch& x : m) out.push_back(x.policy);
  return out;
}

using V = std::vector<std::string>;

// ---- the RxO table, each policy both ways ----------------------------------

TEST(BuiltinQosRulesTest, DefaultWriterServesDefaultReader) {
  EXPECT_TRUE(CheckQosCompatibility(QosSummary::WriterDefaults(), QosSummary::ReaderDefaults()).empty());
  // A default (best-effort) reader is served by a best-effort writer too; a default writer by a reliable reader.
  EXPECT_TRUE(CheckQosCompatibility(QosSummary::ReaderDefaults(), QosSummary::ReaderDefaults()).empty());
  EXPECT_TRUE(CheckQosCompatibility(QosSummary::WriterDefaults(), QosSummary::WriterDefaults()).empty());
}

TEST(BuiltinQosRulesTest, Reliability) {
  QosSummary best_effort, reliable;
  reliable.reliability = ReliabilityKind::kReliable;
  EXPECT_EQ(Policies(CheckQosCompatibility(best_effort, reliable)), V{"reliability"});
  EXPECT_TRUE(CheckQosCompatibility(reliable, best_effort).empty());
  const auto m = CheckQosCompatibility(best_effort, reliable);
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0].offered, "best-effort");
  EXPECT_EQ(m[0].requested, "reliable");
  EXPECT_EQ(Describe(m[0]), "reliability: writer offers best-effort, reader requests reliable");
}

TEST(BuiltinQosRulesTest, DurabilityOrderVolatileTransientLocalTransientPersistent) {
  const DurabilityKind kinds[] = {DurabilityKind::kVolatile, DurabilityKind::kTransientLocal,
                                  DurabilityKind::kTransient, DurabilityKind::kPersistent};
  for (int o = 0; o < 4; ++o) {
    for (int r = 0; r < 4; ++r) {
      QosSummary w, rd;
      w.durability = kinds[o];
      rd.durability = kinds[r];
      EXPECT_EQ(CheckQosCompatibility(w, rd).empty(), o >= r) << Name(kinds[o]) << " offered, " << Name(kinds[r]);
    }
  }
}

TEST(BuiltinQosRulesTest, DeadlineOfferedAtMostRequested) {
  QosSummary w, r;
  w.deadline_ns = 10 * kMs;
  r.deadline_ns = 20 * kMs;
  EXPECT_TRUE(CheckQosCompatibility(w, r).empty());
  EXPECT_EQ(Policies(CheckQosCompatibility(r, w)), V{"deadline"});
  w.deadline_ns = r.deadline_ns;
  EXPECT_TRUE(CheckQosCompatibility(w, r).empty()) << "equal periods match";
  // No deadline offered (infinite) cannot serve a reader that needs one; the reverse is fine.
  QosSummary none;
  EXPECT_EQ(Policies(CheckQosCompatibility(none, r)), V{"deadline"});
  EXPECT_TRUE(CheckQosCompatibility(w, none).empty());
  const auto m = CheckQosCompatibility(none, r);
  EXPECT_EQ(m[0].offered, "infinite");
  EXPECT_EQ(m[0].requested, "20 ms");
}

TEST(BuiltinQosRulesTest, LatencyBudgetOfferedAtMostRequested) {
  QosSummary w, r;
  w.latency_budget_ns = 5 * kMs;
  r.latency_budget_ns = 1 * kMs;
  EXPECT_EQ(Policies(CheckQosCompatibility(w, r)), V{"latency budget"});
  EXPECT_TRUE(CheckQosCompatibility(r, w).empty());
  EXPECT_TRUE(CheckQosCompatibility(QosSummary{}, r).empty()) << "budget 0 serves any reader";
}

TEST(BuiltinQosRulesTest, LivelinessKindAndLease) {
  const LivelinessKind kinds[] = {LivelinessKind::kAutomatic, LivelinessKind::kManualByParticipant,
                                  LivelinessKind::kManualByTopic};
  for (int o = 0; o < 3; ++o) {
    for (int r = 0; r < 3; ++r) {
      QosSummary w, rd;
      w.liveliness = kinds[o];
      rd.liveliness = kinds[r];
      EXPECT_EQ(CheckQosCompatibility(w, rd).empty(), o >= r) << Name(kinds[o]) << " offered, " << Name(kinds[r]);
    }
  }
  QosSummary w, r;
  w.lease_ns = 3 * kS;
  r.lease_ns = 1 * kS;
  EXPECT_EQ(Policies(CheckQosCompatibility(w, r)), V{"liveliness"});
  EXPECT_TRUE(CheckQosCompatibility(r, w).empty());
  EXPECT_EQ(CheckQosCompatibility(w, r)[0].offered, "automatic 3 s");
  // A finite lease serves the default infinite request (our status writers vs any tool).
  EXPECT_TRUE(CheckQosCompatibility(w, QosSummary{}).empty());
  EXPECT_EQ(Policies(CheckQosCompatibility(QosSummary{}, r)), V{"liveliness"});
}

TEST(BuiltinQosRulesTest, OwnershipMustBeEqual) {
  QosSummary shared, exclusive;
  exclusive.ownership = OwnershipKind::kExclusive;
  EXPECT_EQ(Policies(CheckQosCompatibility(shared, exclusive)), V{"ownership"});
  EXPECT_EQ(Policies(CheckQosCompatibility(exclusive, shared)), V{"ownership"});
  EXPECT_TRUE(CheckQosCompatibility(exclusive, exclusive).empty());
}

TEST(BuiltinQosRulesTest, DestinationOrder) {
  QosSummary reception, source;
  source.destination_order = DestinationOrderKind::kBySourceTimestamp;
  EXPECT_EQ(Policies(CheckQosCompatibility(reception, source)), V{"destination order"});
  EXPECT_TRUE(CheckQosCompatibility(source, reception).empty());
}

TEST(BuiltinQosRulesTest, PresentationScopeCoherentOrdered) {
  const PresentationScope scopes[] = {PresentationScope::kInstance, PresentationScope::kTopic,
                                      PresentationScope::kGroup};
  for (int o = 0; o < 3; ++o) {
    for (int r = 0; r < 3; ++r) {
      QosSummary w, rd;
      w.presentation = scopes[o];
      rd.presentation = scopes[r];
      EXPECT_EQ(CheckQosCompatibility(w, rd).empty(), o >= r) << Name(scopes[o]) << " offered, " << Name(scopes[r]);
    }
  }
  QosSummary plain, coherent, ordered;
  coherent.coherent_access = true;
  ordered.ordered_access = true;
  EXPECT_EQ(Policies(CheckQosCompatibility(plain, coherent)), V{"presentation"});
  EXPECT_TRUE(CheckQosCompatibility(coherent, plain).empty());
  EXPECT_EQ(Policies(CheckQosCompatibility(plain, ordered)), V{"presentation"});
  EXPECT_TRUE(CheckQosCompatibility(ordered, plain).empty());
}

TEST(BuiltinQosRulesTest, PartitionsNeedACommonNameWildcardsOnOneSide) {
  auto with = [](std::vector<std::string> p) {
    QosSummary q;
    q.partitions = std::move(p);
    return q;
  };
  EXPECT_TRUE(CheckQosCompatibility(with({}), with({})).empty()) << "both in the default partition";
  EXPECT_EQ(Policies(CheckQosCompatibility(with({"a"}), with({}))), V{"partition"});
  EXPECT_EQ(Policies(CheckQosCompatibility(with({}), with({"a"}))), V{"partition"});
  EXPECT_TRUE(CheckQosCompatibility(with({"a"}), with({"a"})).empty());
  EXPECT_TRUE(CheckQosCompatibility(with({"x", "y"}), with({"y"})).empty());
  EXPECT_TRUE(CheckQosCompatibility(with({"cam*"}), with({"camera"})).empty());
  EXPECT_TRUE(CheckQosCompatibility(with({"camera"}), with({"cam*"})).empty());
  EXPECT_EQ(Policies(CheckQosCompatibility(with({"cam*"}), with({"cam*"}))), V{"partition"})
      << "two wildcards never match";
  EXPECT_EQ(Policies(CheckQosCompatibility(with({"cam*"}), with({"model"}))), V{"partition"});
}

TEST(BuiltinQosRulesTest, DataRepresentationTheWriterUsesMustBeAccepted) {
  QosSummary xcdr2, only1, both;
  xcdr2.data_representation = {DDS_DATA_REPRESENTATION_XCDR2};
  only1.data_representation = {DDS_DATA_REPRESENTATION_XCDR1};
  both.data_representation = {DDS_DATA_REPRESENTATION_XCDR1, DDS_DATA_REPRESENTATION_XCDR2};
  EXPECT_EQ(Policies(CheckQosCompatibility(xcdr2, only1)), V{"data representation"});
  EXPECT_EQ(Policies(CheckQosCompatibility(xcdr2, QosSummary{})), V{"data representation"}) << "XCDR1 by default";
  EXPECT_TRUE(CheckQosCompatibility(xcdr2, both).empty());
  EXPECT_TRUE(CheckQosCompatibility(only1, both).empty());
  EXPECT_TRUE(CheckQosCompatibility(both, only1).empty()) << "the writer uses its first, XCDR1";
}

TEST(BuiltinQosRulesTest, EveryMismatchIsReportedInOrder) {
  QosSummary w, r;
  r.reliability = ReliabilityKind::kReliable;
  r.durability = DurabilityKind::kTransientLocal;
  r.deadline_ns = 10 * kMs;
  w.ownership = OwnershipKind::kExclusive;
  EXPECT_EQ(Policies(CheckQosCompatibility(w, r)), (V{"reliability", "durability", "deadline", "ownership"}));
}

// ---- the project's profiles ---------------------------------------------------

QosSummary Profile(QosProfile p, bool writer, QosParams params = {}) {
  Qos q = MakeQos(p, params);
  return SummarizeQos(q.get(), writer);
}

TEST(BuiltinQosSummaryTest, ProfilesReadBack) {
  const QosSummary stream = Profile(QosProfile::kStream, true, QosParams{256});
  EXPECT_EQ(stream.reliability, ReliabilityKind::kReliable);
  EXPECT_EQ(stream.durability, DurabilityKind::kVolatile);
  EXPECT_EQ(stream.history, HistoryKind::kKeepLast);
  EXPECT_EQ(stream.depth, 256);
  EXPECT_EQ(stream.deadline_ns, kInfiniteNs);
  EXPECT_EQ(DescribeQosShort(stream), "reliable, volatile, keep-last 256");

  const QosSummary latest = Profile(QosProfile::kStreamLatest, true, QosParams{2});  // the realtime image's
  EXPECT_EQ(latest.reliability, ReliabilityKind::kBestEffort) << "set explicitly, not the writer default";
  EXPECT_EQ(DescribeQosShort(latest), "best-effort, volatile, keep-last 2");

  QosParams command;
  command.deadline_s = 0.05;
  const QosSummary cmd = Profile(QosProfile::kCommand, true, command);
  EXPECT_EQ(cmd.deadline_ns, 50 * kMs);
  EXPECT_EQ(DescribeQosShort(cmd), "reliable, volatile, keep-last 1, deadline 50 ms");

  const QosSummary status = Profile(QosProfile::kStatus, true);
  EXPECT_EQ(status.durability, DurabilityKind::kTransientLocal);
  EXPECT_EQ(status.liveliness, LivelinessKind::kAutomatic);
  EXPECT_EQ(status.lease_ns, 3 * kS);
  EXPECT_EQ(DescribeQosShort(status), "reliable, transient-local, keep-last 1, liveliness automatic 3 s");
  EXPECT_NE(DescribeQosFull(status).find("liveliness automatic 3 s"), std::string::npos) << DescribeQosFull(status);
  EXPECT_NE(DescribeQosFull(status).find("ownership shared"), std::string::npos);
}

TEST(BuiltinQosSummaryTest, MissingQosGivesTheKindsDefaults) {
  EXPECT_EQ(SummarizeQos(nullptr, true).reliability, ReliabilityKind::kReliable);
  EXPECT_EQ(SummarizeQos(nullptr, false).reliability, ReliabilityKind::kBestEffort);
  EXPECT_EQ(DescribeQosShort(SummarizeQos(nullptr, false)), "best-effort, volatile, keep-last 1");
}

TEST(BuiltinQosSummaryTest, ProfilePairsAsTheGraphUsesThem) {
  // Same profile both ends: every port of the graph matches itself.
  for (QosProfile p : {QosProfile::kStream, QosProfile::kStreamLatest, QosProfile::kState, QosProfile::kLatched,
                       QosProfile::kCommand, QosProfile::kStatus})
    EXPECT_TRUE(CheckQosCompatibility(Profile(p, true), Profile(p, false)).empty()) << QosProfileName(p);
  // A lockstep (reliable) reader of a realtime (best-effort) image writer gets nothing.
  EXPECT_EQ(Policies(CheckQosCompatibility(Profile(QosProfile::kStreamLatest, true), Profile(QosProfile::kStream, false))),
            V{"reliability"});
  EXPECT_EQ(Policies(CheckQosCompatibility(Profile(QosProfile::kState, true), Profile(QosProfile::kLatched, false))),
            V{"durability"});
  QosParams slow, fast;
  slow.deadline_s = 0.1;
  fast.deadline_s = 0.05;
  EXPECT_EQ(Policies(CheckQosCompatibility(Profile(QosProfile::kCommand, true, slow),
                                           Profile(QosProfile::kCommand, false, fast))),
            V{"deadline"});
}

TEST(BuiltinQosSummaryTest, TheToolsReaderMatchesEveryProfile) {
  const QosSummary tap = SummarizeTapQos(TapQos{});
  EXPECT_EQ(DescribeQosShort(tap), "best-effort, volatile, keep-last 64");
  TapQos latched;
  latched.reliable = latched.transient_local = true;
  latched.depth = 1;
  QosParams command;
  command.deadline_s = 0.05;
  for (QosProfile p : {QosProfile::kStream, QosProfile::kStreamLatest, QosProfile::kState, QosProfile::kLatched,
                       QosProfile::kCommand, QosProfile::kStatus}) {
    EXPECT_TRUE(CheckQosCompatibility(Profile(p, true, command), tap).empty()) << QosProfileName(p);
  }
  EXPECT_TRUE(CheckQosCompatibility(Profile(QosProfile::kLatched, true), SummarizeTapQos(latched)).empty());
  EXPECT_TRUE(CheckQosCompatibility(Profile(QosProfile::kStatus, true), SummarizeTapQos(latched)).empty());
}

TEST(BuiltinQosSummaryTest, FormatDuration) {
  EXPECT_EQ(FormatDuration(kInfiniteNs), "infinite");
  EXPECT_EQ(FormatDuration(0), "0");
  EXPECT_EQ(FormatDuration(3 * kS), "3 s");
  EXPECT_EQ(FormatDuration(1500 * kMs), "1500 ms");
  EXPECT_EQ(FormatDuration(50 * kMs), "50 ms");
  EXPECT_EQ(FormatDuration(250000), "250 us");
  EXPECT_EQ(FormatDuration(12), "12 ns");
  EXPECT_EQ(FormatDuration(20 * kS + 1), "20 s");
}

// ---- properties -------------------------------------------------------------

TEST(BuiltinPropertiesTest, HostFromNrmcHostElseHostname) {
  EXPECT_EQ(ChooseHostName(nullptr, "vm"), "vm");
  EXPECT_EQ(ChooseHostName("", "vm"), "vm") << "an empty NRMC_HOST is unset";
  EXPECT_EQ(ChooseHostName("h2", "vm"), "h2");
  char host[256] = "";
  ASSERT_EQ(gethostname(host, sizeof(host) - 1), 0);
  setenv("NRMC_HOST", "inventory-host", 1);
  EXPECT_EQ(LocalHostName(), "inventory-host");
  setenv("NRMC_HOST", "", 1);
  EXPECT_EQ(LocalHostName(), host);
  unsetenv("NRMC_HOST");
  EXPECT_EQ(LocalHostName(), host);
}

TEST(BuiltinPropertiesTest, ParticipantFallbacks) {
  ParticipantInfo p;
  EXPECT_EQ(ParticipantHost(p), "?");
  EXPECT_EQ(ParticipantComponent(p), "?");
  EXPECT_EQ(ParticipantPid(p), -1);
  p.properties[kPropertyCycloneProcessName] = "ddsperf";
  EXPECT_EQ(ParticipantComponent(p), "ddsperf");
  p.entity_name = "tool";
  EXPECT_EQ(ParticipantComponent(p), "tool");
  p.properties[kPropertyComponent] = "predictor";
  EXPECT_EQ(ParticipantComponent(p), "predictor");
  p.properties[kPropertyCycloneHostname] = "vm";
  EXPECT_EQ(ParticipantHost(p), "vm");
  p.properties[kPropertyHost] = "";
  EXPECT_EQ(ParticipantHost(p), "vm") << "an empty nrmc.host falls back";
  p.properties[kPropertyHost] = "h1";
  EXPECT_EQ(ParticipantHost(p), "h1");
  for (const auto& [text, pid] : std::vector<std::pair<std::string, int64_t>>{
           {"4242", 4242}, {"", -1}, {"abc", -1}, {"12x", -1}, {"-5", -1}, {"0", -1}, {"99999999999999999999", -1}}) {
    p.properties[kPropertyCyclonePid] = text;
    EXPECT_EQ(ParticipantPid(p), pid) << "'" << text << "'";
  }
}

TEST(BuiltinSnapshotTest, AppliesJoinsUpdatesAndRemovals) {
  DiscoverySnapshot s;
  DiscoveryEvent p;
  p.kind = DiscoveryEvent::Kind::kParticipant;
  p.handle = 7;
  p.participant.handle = 7;
  p.participant.entity_name = "a";
  s.Apply(p);
  DiscoveryEvent w;
  w.kind = DiscoveryEvent::Kind::kWriter;
  w.handle = 70;
  w.endpoint.handle = 70;
  w.endpoint.participant_handle = 7;
  w.endpoint.topic = "t";
  s.Apply(w);
  ASSERT_EQ(s.participants.size(), 1u);
  ASSERT_EQ(s.writers.size(), 1u);
  ASSERT_NE(s.Owner(s.writers.at(70)), nullptr);
  EXPECT_EQ(s.Owner(s.writers.at(70))->entity_name, "a");
  p.participant.entity_name = "b";
  s.Apply(p);
  EXPECT_EQ(s.participants.at(7).entity_name, "b");
  DiscoveryEvent gone;
  gone.kind = DiscoveryEvent::Kind::kParticipant;
  gone.alive = false;
  gone.handle = 7;
  s.Apply(gone);
  EXPECT_TRUE(s.participants.empty());
  EXPECT_EQ(s.Owner(s.writers.at(70)), nullptr);
  gone.kind = DiscoveryEvent::Kind::kWriter;
  gone.handle = 70;
  s.Apply(gone);
  EXPECT_TRUE(s.writers.empty());
}

// ---- real DDS -----------------------------------------------------------------

Participant Make(uint32_t domain, const std::string& name, const char* nrmc_host) {
  if (nrmc_host) {
    setenv("NRMC_HOST", nrmc_host, 1);
  } else {
    unsetenv("NRMC_HOST");
  }
  auto p = Participant::Create(domain, name);
  unsetenv("NRMC_HOST");
  EXPECT_TRUE(p.ok()) << p.status().message();
  return std::move(p).value();
}

const ParticipantInfo* FindByName(const DiscoverySnapshot& s, const std::string& name) {
  for (const auto& [h, p] : s.participants)
    if (p.entity_name == name) return &p;
  return nullptr;
}

TEST(BuiltinDdsTest, SnapshotSeesTwoParticipantsWithTheirProperties) {
  Participant a = Make(kDomainProperties, "builtin-test-a", "hA");
  Participant b = Make(kDomainProperties, "builtin-test-b", "hB");
  Participant tool = Make(kDomainProperties, "builtin-test-tool", nullptr);
  auto reader = DiscoveryReader::Create(tool);
  ASSERT_TRUE(reader.ok()) << reader.status().message();
  auto snapshot = DiscoverFor(tool, &*reader, 0.5);
  ASSERT_TRUE(snapshot.ok()) << snapshot.status().message();

  char host[256] = "";
  ASSERT_EQ(gethostname(host, sizeof(host) - 1), 0);
  const std::string pid = std::to_string(getpid());
  for (const auto& [name, nrmc_host] :
       std::vector<std::pair<std::string, std::string>>{{"builtin-test-a", "hA"}, {"builtin-test-b", "hB"}}) {
    const ParticipantInfo* p = FindByName(*snapshot, name);
    ASSERT_NE(p, nullptr) << name << " not in the snapshot";
    EXPECT_EQ(p->properties.at(kPropertyHost), nrmc_host);
    EXPECT_EQ(p->properties.at(kPropertyComponent), name);
    EXPECT_EQ(p->properties.at(kPropertyCyclonePid), pid);
    EXPECT_EQ(p->properties.at(kPropertyCycloneHostname), host);
    EXPECT_FALSE(p->properties.at(kPropertyCycloneProcessName).empty());
    EXPECT_EQ(ParticipantHost(*p), nrmc_host);
    EXPECT_EQ(ParticipantComponent(*p), name);
    EXPECT_EQ(ParticipantPid(*p), getpid());
    EXPECT_EQ(p->guid.size(), 32u);
  }
  // The tool itself: no NRMC_HOST, so its host is the kernel's.
  const ParticipantInfo* self = FindByName(*snapshot, "builtin-test-tool");
  ASSERT_NE(self, nullptr);
  EXPECT_EQ(self->handle, reader->self_handle());
  EXPECT_EQ(self->guid, reader->self_guid());
  EXPECT_EQ(ParticipantHost(*self), host);
  EXPECT_EQ(snapshot->participants.size(), 3u);
}

TEST(BuiltinDdsTest, SnapshotReadsBackEndpointQos) {
  Participant pub = Make(kDomainEndpointQos, "builtin-test-pub", "h1");
  Participant sub = Make(kDomainEndpointQos, "builtin-test-sub", "h2");
  QosParams command;
  command.deadline_s = 0.05;
  const Port port{"nrmc/test/builtin_twist", QosProfile::kCommand, command};
  auto w = Writer<nrmc_control_Twist>::Create(pub, port);
  ASSERT_TRUE(w.ok()) << w.status().message();
  const Port status{"nrmc/test/builtin_status", QosProfile::kStatus};
  auto r = Reader<nrmc_system_ComponentStatus>::Create(sub, status);
  ASSERT_TRUE(r.ok()) << r.status().message();

  auto reader = DiscoveryReader::Create(sub);
  ASSERT_TRUE(reader.ok());
  auto s = DiscoverFor(sub, &*reader, 0.5);
  ASSERT_TRUE(s.ok()) << s.status().message();
  const EndpointInfo* writer = nullptr;
  for (const auto& [h, e] : s->writers)
    if (e.topic == "nrmc/test/builtin_twist") writer = &e;
  ASSERT_NE(writer, nullptr);
  EXPECT_TRUE(writer->writer);
  EXPECT_EQ(writer->type, "nrmc::control::Twist");
  EXPECT_EQ(DescribeQosShort(writer->qos), "reliable, volatile, keep-last 1, deadline 50 ms");
  ASSERT_NE(s->Owner(*writer), nullptr);
  EXPECT_EQ(s->Owner(*writer)->entity_name, "builtin-test-pub");
  EXPECT_EQ(ParticipantHost(*s->Owner(*writer)), "h1");

  const EndpointInfo* rd = nullptr;
  for (const auto& [h, e] : s->readers)
    if (e.topic == "nrmc/test/builtin_status") rd = &e;
  ASSERT_NE(rd, nullptr);
  EXPECT_FALSE(rd->writer);
  EXPECT_EQ(rd->type, "nrmc::system::ComponentStatus");
  EXPECT_EQ(DescribeQosShort(rd->qos), "reliable, transient-local, keep-last 1, liveliness automatic 3 s");
  EXPECT_EQ(ParticipantHost(*s->Owner(*rd)), "h2");
  EXPECT_EQ(rd->participant_handle, reader->self_handle());

  // The handle of a writer in DCPSPublication is the publication_handle its samples carry.
  auto sr = Reader<nrmc_control_Twist>::Create(sub, port);
  ASSERT_TRUE(sr.ok());
  const dds_time_t end = dds_time() + DDS_SECS(5);
  while (w->Matched() < 1 && dds_time() < end) dds_sleepfor(DDS_MSECS(10));
  nrmc_control_Twist t{};
  t.frame = 7;
  ASSERT_TRUE(w->Write(t).ok());
  uint64_t publication = 0;
  while (publication == 0 && dds_time() < end) {
    auto n = sr->Take([&](const nrmc_control_Twist&, const dds_sample_info_t& info) {
      publication = info.publication_handle;
    });
    ASSERT_TRUE(n.ok());
    if (publication == 0) dds_sleepfor(DDS_MSECS(10));
  }
  EXPECT_EQ(publication, writer->handle);
}

TEST(BuiltinDdsTest, IncompatiblePairIsReportedAndCycloneAgrees) {
  Participant pub = Make(kDomainIncompatible, "builtin-test-be-writer", nullptr);
  Participant sub = Make(kDomainIncompatible, "builtin-test-rel-reader", nullptr);
  // A realtime image writer (best-effort) and a lockstep image reader (reliable).
  auto w = Writer<nrmc_control_Twist>::Create(pub, {"nrmc/test/builtin_image", QosProfile::kStreamLatest});
  auto r = Reader<nrmc_control_Twist>::Create(sub, {"nrmc/test/builtin_image", QosProfile::kStream, QosParams{4}});
  ASSERT_TRUE(w.ok() && r.ok());
  auto reader = DiscoveryReader::Create(pub);
  ASSERT_TRUE(reader.ok());
  auto s = DiscoverFor(pub, &*reader, 0.5);
  ASSERT_TRUE(s.ok());
  ASSERT_EQ(s->writers.size(), 1u);
  ASSERT_EQ(s->readers.size(), 1u) << s->readers.begin()->second.topic;
  const auto problems = CheckQosCompatibility(s->writers.begin()->second.qos, s->readers.begin()->second.qos);
  ASSERT_EQ(Policies(problems), V{"reliability"});
  EXPECT_EQ(Describe(problems[0]), "reliability: writer offers best-effort, reader requests reliable");
  // Cyclone saw the same: the reader counts an incompatible writer, on reliability.
  dds_requested_incompatible_qos_status_t st{};
  ASSERT_EQ(dds_get_requested_incompatible_qos_status(r->get(), &st), DDS_RETCODE_OK);
  EXPECT_GE(st.total_count, 1u);
  EXPECT_EQ(st.last_policy_id, DDS_RELIABILITY_QOS_POLICY_ID);
  EXPECT_EQ(r->Matched(), 0);
}

// One writer/reader pair per case, each on its own topic: our verdict must
// be Cyclone's (matched, or not matched).
struct CycloneCase {
  const char* name;
  std::function<void(dds_qos_t*)> writer, reader;
};

TEST(BuiltinDdsTest, RulesAgreeWithCycloneMatching) {
  auto reliable = [](dds_qos_t* q) { dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100)); };
  auto best_effort = [](dds_qos_t* q) { dds_qset_reliability(q, DDS_RELIABILITY_BEST_EFFORT, 0); };
  auto durability = [](dds_durability_kind_t k) { return [k](dds_qos_t* q) { dds_qset_durability(q, k); }; };
  auto deadline = [](dds_duration_t d) { return [d](dds_qos_t* q) { dds_qset_deadline(q, d); }; };
  auto budget = [](dds_duration_t d) { return [d](dds_qos_t* q) { dds_qset_latency_budget(q, d); }; };
  auto liveliness = [](dds_liveliness_kind_t k, dds_duration_t lease) {
    return [k, lease](dds_qos_t* q) { dds_qset_liveliness(q, k, lease); };
  };
  auto ownership = [](dds_ownership_kind_t k) { return [k](dds_qos_t* q) { dds_qset_ownership(q, k); }; };
  auto order = [](dds_destination_order_kind_t k) { return [k](dds_qos_t* q) { dds_qset_destination_order(q, k); }; };
  auto presentation = [](dds_presentation_access_scope_kind_t s, bool coherent) {
    return [s, coherent](dds_qos_t* q) { dds_qset_presentation(q, s, coherent, false); };
  };
  auto partition = [](const char* p) { return [p](dds_qos_t* q) { dds_qset_partition1(q, p); }; };
  auto representation = [](dds_data_representation_id_t id) {
    return [id](dds_qos_t* q) { dds_qset_data_representation(q, 1, &id); };
  };
  auto none = [](dds_qos_t*) {};
  const std::vector<CycloneCase> cases = {
      {"defaults", none, none},
      {"reliability-be-rel", best_effort, reliable},
      {"reliability-rel-be", reliable, best_effort},
      {"durability-vol-tl", durability(DDS_DURABILITY_VOLATILE), durability(DDS_DURABILITY_TRANSIENT_LOCAL)},
      {"durability-tl-vol", durability(DDS_DURABILITY_TRANSIENT_LOCAL), durability(DDS_DURABILITY_VOLATILE)},
      {"deadline-100-50", deadline(DDS_MSECS(100)), deadline(DDS_MSECS(50))},
      {"deadline-50-100", deadline(DDS_MSECS(50)), deadline(DDS_MSECS(100))},
      {"deadline-inf-50", none, deadline(DDS_MSECS(50))},
      {"budget-10-5", budget(DDS_MSECS(10)), budget(DDS_MSECS(5))},
      {"budget-5-10", budget(DDS_MSECS(5)), budget(DDS_MSECS(10))},
      {"liveliness-auto-manual", liveliness(DDS_LIVELINESS_AUTOMATIC, DDS_INFINITY),
       liveliness(DDS_LIVELINESS_MANUAL_BY_PARTICIPANT, DDS_INFINITY)},
      {"liveliness-topic-auto", liveliness(DDS_LIVELINESS_MANUAL_BY_TOPIC, DDS_SECS(10)),
       liveliness(DDS_LIVELINESS_AUTOMATIC, DDS_INFINITY)},
      {"lease-2-1", liveliness(DDS_LIVELINESS_AUTOMATIC, DDS_SECS(2)), liveliness(DDS_LIVELINESS_AUTOMATIC, DDS_SECS(1))},
      {"lease-1-2", liveliness(DDS_LIVELINESS_AUTOMATIC, DDS_SECS(1)), liveliness(DDS_LIVELINESS_AUTOMATIC, DDS_SECS(2))},
      {"ownership-excl-shared", ownership(DDS_OWNERSHIP_EXCLUSIVE), ownership(DDS_OWNERSHIP_SHARED)},
      {"ownership-shared-excl", ownership(DDS_OWNERSHIP_SHARED), ownership(DDS_OWNERSHIP_EXCLUSIVE)},
      {"order-reception-source", order(DDS_DESTINATIONORDER_BY_RECEPTION_TIMESTAMP),
       order(DDS_DESTINATIONORDER_BY_SOURCE_TIMESTAMP)},
      {"order-source-reception", order(DDS_DESTINATIONORDER_BY_SOURCE_TIMESTAMP),
       order(DDS_DESTINATIONORDER_BY_RECEPTION_TIMESTAMP)},
      {"presentation-instance-topic", presentation(DDS_PRESENTATION_INSTANCE, false),
       presentation(DDS_PRESENTATION_TOPIC, false)},
      {"presentation-topic-instance", presentation(DDS_PRESENTATION_TOPIC, false),
       presentation(DDS_PRESENTATION_INSTANCE, false)},
      {"presentation-coherent", presentation(DDS_PRESENTATION_TOPIC, false), presentation(DDS_PRESENTATION_TOPIC, true)},
      {"partition-a-b", partition("a"), partition("b")},
      {"partition-wild", partition("cam*"), partition("camera")},
      {"representation-2-1", representation(DDS_DATA_REPRESENTATION_XCDR2), representation(DDS_DATA_REPRESENTATION_XCDR1)},
  };
  Participant pub = Make(kDomainCyclone, "builtin-test-cases-pub", nullptr);
  Participant sub = Make(kDomainCyclone, "builtin-test-cases-sub", nullptr);
  struct Pair {
    dds_entity_t writer = 0, reader = 0;
    bool ours = false;  // our rules: compatible
    std::string reasons;
  };
  std::vector<Pair> pairs;
  for (const CycloneCase& c : cases) {
    std::string topic = std::string("nrmc/test/rxo/") + c.name;
    std::replace(topic.begin(), topic.end(), '-', '_');  // DDS topic names: letters, digits, _ and /
    const dds_entity_t tw = dds_create_topic(pub.get(), &nrmc_control_Twist_desc, topic.c_str(), nullptr, nullptr);
    const dds_entity_t tr = dds_create_topic(sub.get(), &nrmc_control_Twist_desc, topic.c_str(), nullptr, nullptr);
    ASSERT_GT(tw, 0);
    ASSERT_GT(tr, 0);
    Qos wq(dds_create_qos()), rq(dds_create_qos());
    c.writer(wq.get());
    c.reader(rq.get());
    Pair p;
    p.writer = dds_create_writer(pub.get(), tw, wq.get(), nullptr);
    p.reader = dds_create_reader(sub.get(), tr, rq.get(), nullptr);
    ASSERT_GT(p.writer, 0) << c.name << ": " << dds_strretcode(p.writer);
    ASSERT_GT(p.reader, 0) << c.name << ": " << dds_strretcode(p.reader);
    const auto problems = CheckQosCompatibility(SummarizeQos(wq.get(), true), SummarizeQos(rq.get(), false));
    p.ours = problems.empty();
    for (const QosMismatch& m : problems) p.reasons += Describe(m) + "; ";
    pairs.push_back(p);
  }
  auto matched = [](const Pair& p) {
    dds_subscription_matched_status_t s{};
    return dds_get_subscription_matched_status(p.reader, &s) == DDS_RETCODE_OK && s.current_count > 0;
  };
  // Wait until every pair our rules call compatible matched, then a while longer for any other match.
  const dds_time_t end = dds_time() + DDS_SECS(5);
  auto all_expected = [&] {
    for (const Pair& p : pairs)
      if (p.ours && !matched(p)) return false;
    return true;
  };
  while (!all_expected() && dds_time() < end) dds_sleepfor(DDS_MSECS(20));
  dds_sleepfor(DDS_MSECS(500));
  int compatible = 0;
  for (size_t i = 0; i < cases.size(); ++i) {
    EXPECT_EQ(matched(pairs[i]), pairs[i].ours) << cases[i].name << " (our reasons: " << pairs[i].reasons << ")";
    compatible += pairs[i].ours;
  }
  EXPECT_GT(compatible, 5);  // the table has both outcomes
  EXPECT_LT(compatible, static_cast<int>(cases.size()) - 5);
}

}  // namespace
}  // namespace nrmc::runtime
