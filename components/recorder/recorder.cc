#include "recorder/recorder.h"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <memory>
#include <optional>

#include "foxglove/views.h"
#include "recorder/cli.h"
#include "recorder/inspect.h"
#include "recorder/recording.h"
#include "runtime/loop.h"
#include "runtime/participant.h"
#include "runtime/raw_topic.h"

namespace nrmc::recorder {
namespace {

using runtime::RawReader;
using runtime::RawSample;
using runtime::TopicInfo;

constexpr char kUsage[] = R"(usage: nrmc-record --out FILE [--domain N] [--topic NAME]... [--all] [--duration S] [--realtime]
                   [--compression none|zstd] [--no-views]
       nrmc-record inspect [--json] FILE
       nrmc-record recover FILE
       nrmc-record video [--every K] [--fps F] [--window S] [--still PNG] RUN.mcap OUT.mp4

Records the graph's DDS topics to FILE, an MCAP file: one channel per topic
(its IDL type as the omgidl schema), Cyclone's serialized samples unchanged as
cdr messages, in chunks written as they fill and every 200 ms (a killed
recorder loses at most the last 200 ms), plus Foxglove views of the camera
image, the features, the prediction, the camera pose and the residual. Stops
after --duration or on SIGINT/SIGTERM, writes the summary and prints a
summary line.

  --out FILE      the recording (replaced if it exists)
  --domain N      DDS domain id, 0..230 (default 0)
  --security DIR  DDS Security with the credentials of identity "recorder" in DIR
                  (deploy/security-pki.sh; read-only)
  --topic NAME    record this topic (repeatable); default: every topic of the graph
  --all           every topic of the graph (the default without --topic)
  --duration S    stop after S seconds
  --realtime      the graph runs with clock REALTIME: record the best-effort image
                  (and the twist with its deadline) as a realtime run writes them
  --compression C chunks uncompressed (none, the default) or zstd
  --no-views      no Foxglove view channels
  inspect FILE    print what FILE holds: domain, start, time span, per topic type,
                  count, bytes, first/last time, mean rate, the view channels; exit 1
                  if it is unreadable; --json: every sample decoded, one JSON line each
  recover FILE    rebuild the summary of a recording whose recorder was killed
  video RUN OUT   the recording as an MP4: the images with the tracked, predicted and
                  desired features above a strip chart of the residual against the
                  passive residual (`nrmc-record video --help`)

Exit codes: 0 done, 1 failed (I/O, DDS), 2 usage error.
)";

const char* SignalName(int sig) {
  return sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : "signal";
}

int64_t MonotonicNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

recording::SampleState StateOf(runtime::SampleKind k) {
  switch (k) {
    case runtime::SampleKind::kData: return recording::VALID;
    case runtime::SampleKind::kDisposed: return recording::DISPOSED;
    case runtime::SampleKind::kUnregistered: return recording::UNREGISTERED;
  }
  return recording::VALID;
}

class Recorder {
 public:
  Recorder(const RecordOptions& options, const runtime::Participant& participant)
      : options_(options), participant_(participant), loop_(participant) {}

  Status Init() {
    recording::Header header;
    header.set_domain_id(options_.domain);
    header.set_clock(options_.realtime ? "realtime" : "lockstep");
    char host[256] = "";
    gethostname(host, sizeof(host) - 1);
    header.set_host(host);
    header.set_command(options_.command);
    std::vector<const TopicInfo*> topics;
    if (options_.topics.empty()) {
      for (const TopicInfo& t : runtime::KnownTopics()) topics.push_back(&t);
    } else {
      for (const std::string& name : options_.topics) topics.push_back(runtime::FindTopic(name));
    }
    for (const TopicInfo* t : topics) {
      const runtime::Port& port = options_.realtime ? t->realtime : t->lockstep;
      recording::Topic* rt = header.add_topics();
      rt->set_name(t->name);
      rt->set_type_name(t->descriptor->m_typename);
      recording::TopicQos* q = rt->mutable_qos();
      q->set_reader(runtime::DescribeRecorderReaderQos(port));
      q->set_writer_profile(runtime::QosProfileName(port.qos));
      q->set_writer_depth(port.params.depth);
      q->set_writer_deadline_s(port.params.deadline_s);
      q->set_writer(runtime::DescribeQos(port.qos, port.params));
      runtime::Qos qos = runtime::RecorderReaderQos(port);
      NRMC_ASSIGN_OR_RETURN(RawReader r, RawReader::Create(participant_, *t, qos.get()));
      readers_.push_back(std::move(r));
      incompatible_.push_back(0);
      counts_.push_back(0);
    }
    // Nothing is taken before Run, so every sample's reception time is after this start.
    header.set_start_wall_ns(dds_time());
    header.set_start_mono_ns(MonotonicNs());
    start_mono_ns_ = header.start_mono_ns();
    RecordingOptions ro;
    ro.compression = options_.compression;
    NRMC_ASSIGN_OR_RETURN(RecordingWriter w, RecordingWriter::Create(options_.out, std::move(header), ro));
    writer_.emplace(std::move(w));
    if (options_.views)
      for (const foxglove::ViewInfo& v : foxglove::Views()) {
        NRMC_ASSIGN_OR_RETURN(uint16_t channel, writer_->AddView(v.topic, v.schema_name, v.schema_text));
        view_channels_.push_back(channel);
      }
    for (RawReader& r : readers_) NRMC_RETURN_IF_ERROR(loop_.Watch(r.get(), [this] { return TakeAll(); }));
    return Status::Ok();
  }

  int Run() {
    std::printf("nrmc-record: recording %zu topics on domain %u to %s%s\n", readers_.size(), options_.domain,
                options_.out.c_str(), options_.duration_s > 0 ? "" : " (SIGINT/SIGTERM stops)");
    std::fflush(stdout);
    if (options_.duration_s > 0) end_mono_ns_ = start_mono_ns_ + static_cast<int64_t>(options_.duration_s * 1e9);
    ScheduleTick();
    Status st = loop_.Run();
    // What arrived meanwhile still goes into the file.
    if (st.ok()) st = TakeAll();
    std::string reason = stop_reason_;
    if (runtime::ShutdownSignal() != 0) reason = SignalName(runtime::ShutdownSignal());
    if (!st.ok()) reason = "error";
    recording::Trailer trailer;
    trailer.set_end_wall_ns(dds_time());
    trailer.set_end_mono_ns(MonotonicNs());
    trailer.set_samples(writer_->samples());
    trailer.set_reason(reason);
    const Status closed = writer_->Close(trailer);
    if (st.ok()) st = closed;
    int topics_seen = 0;
    for (uint64_t c : counts_) topics_seen += c > 0;
    std::printf("nrmc-record: %s: %llu samples (%llu bytes) on %d of %zu topics in %.3f s; stopped by %s; %s\n",
                options_.out.c_str(), static_cast<unsigned long long>(writer_->samples()),
                static_cast<unsigned long long>(writer_->file_bytes()), topics_seen, readers_.size(),
                (MonotonicNs() - start_mono_ns_) * 1e-9, reason.c_str(),
                closed.ok() ? "closed cleanly" : "NOT closed cleanly");
    std::fflush(stdout);
    if (!st.ok()) {
      std::fprintf(stderr, "nrmc-record: %s\n", st.message().c_str());
      return 1;
    }
    return 0;
  }

 private:
  // Takes every reader (not only the one that woke the loop) and writes the
  // batch in source-timestamp order into the open chunk (written when it
  // fills, and on every tick).
  Status TakeAll() {
    batch_.clear();
    owner_.clear();
    for (size_t i = 0; i < readers_.size(); ++i) {
      NRMC_RETURN_IF_ERROR(readers_[i].Take(&batch_).status());
      owner_.resize(batch_.size(), static_cast<uint32_t>(i));
    }
    order_.resize(batch_.size());
    for (size_t i = 0; i < order_.size(); ++i) order_[i] = i;
    std::stable_sort(order_.begin(), order_.end(), [this](size_t a, size_t b) {
      return batch_[a].source_timestamp_ns < batch_[b].source_timestamp_ns;
    });
    // One reception time for the batch: the messages' log times never go back.
    const int64_t wall = dds_time(), mono = MonotonicNs();
    recording::Sample rec;
    for (size_t i : order_) {
      const RawSample& s = batch_[i];
      rec.Clear();
      rec.set_topic(owner_[i]);
      rec.set_received_mono_ns(mono);
      rec.set_received_wall_ns(wall);
      rec.set_source_ns(s.source_timestamp_ns);
      rec.set_state(StateOf(s.kind));
      rec.set_cdr(s.cdr);
      NRMC_RETURN_IF_ERROR(writer_->Append(rec));
      ++counts_[owner_[i]];
      if (options_.views && s.kind == runtime::SampleKind::kData) NRMC_RETURN_IF_ERROR(View(readers_[owner_[i]].topic(), s, wall));
    }
    return Status::Ok();
  }

  // The Foxglove views of a sample (foxglove/views.h), written beside it. A
  // sample that does not decode gets none (it is recorded as it came).
  Status View(const TopicInfo& topic, const RawSample& s, int64_t wall) {
    if (!foxglove::FeedsViews(topic.name)) return Status::Ok();
    auto d = runtime::DecodeCdr(topic.descriptor, s.cdr);
    if (!d.ok()) return Status::Ok();
    views_.clear();
    converter_.OnSample(topic.name, d->get(), &views_);
    for (const foxglove::ViewMessage& v : views_)
      NRMC_RETURN_IF_ERROR(writer_->AppendView(view_channels_[static_cast<size_t>(v.view)], wall,
                                               v.stamp_ns != 0 ? v.stamp_ns : s.source_timestamp_ns, v.cdr));
    return Status::Ok();
  }

  void ScheduleTick() {
    loop_.SetTimer(dds_time() + DDS_MSECS(200), [this] { return OnTick(); });
  }

  // The open chunk goes to the file (a SIGKILL loses at most one tick), the
  // duration, and writers whose QoS does not match (they are not recorded).
  Status OnTick() {
    NRMC_RETURN_IF_ERROR(writer_->Flush());
    for (size_t i = 0; i < readers_.size(); ++i) {
      const uint32_t n = readers_[i].IncompatibleWriters();
      if (n > incompatible_[i]) {
        incompatible_[i] = n;
        std::fprintf(stderr,
                     "nrmc-record: warning: %s: %u writer(s) offer a QoS that does not match the recorder's reader "
                     "(%s); their samples are not recorded%s\n",
                     readers_[i].topic().name, n,
                     runtime::DescribeRecorderReaderQos(options_.realtime ? readers_[i].topic().realtime
                                                                          : readers_[i].topic().lockstep)
                         .c_str(),
                     options_.realtime ? "" : " (a realtime run? use --realtime)");
      }
    }
    if (end_mono_ns_ > 0 && MonotonicNs() >= end_mono_ns_) {
      stop_reason_ = "duration";
      loop_.Stop();
      return Status::Ok();
    }
    ScheduleTick();
    return Status::Ok();
  }

  const RecordOptions& options_;
  const runtime::Participant& participant_;
  runtime::Loop loop_;
  std::vector<RawReader> readers_;
  std::vector<uint32_t> incompatible_;
  std::vector<uint64_t> counts_;
  std::optional<RecordingWriter> writer_;
  int64_t start_mono_ns_ = 0, end_mono_ns_ = 0;
  std::string stop_reason_ = "the loop ending";
  std::vector<uint16_t> view_channels_;  // per foxglove::ViewId
  foxglove::ViewConverter converter_;
  std::vector<foxglove::ViewMessage> views_;
  std::vector<RawSample> batch_;
  std::vector<uint32_t> owner_;
  std::vector<size_t> order_;
};

}  // namespace

const char* RecordUsage() { return kUsage; }

Result<mcap::Compression> CompressionFlag(const std::string& v) {
  if (v == "zstd") return mcap::Compression::kZstd;
  if (v == "none") return mcap::Compression::kNone;
  return Status::InvalidArgument("--compression " + v + ": expected none or zstd");
}

Result<RecordOptions> ParseRecordArgs(const std::vector<std::string>& args) {
  RecordOptions o;
  bool all = false;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string a = args[i];
    if (a == "--help" || a == "-h") {
      o.help = true;
    } else if (a == "--out") {
      NRMC_ASSIGN_OR_RETURN(o.out, cli::Value(args, &i));
    } else if (a == "--domain") {
      NRMC_ASSIGN_OR_RETURN(const std::string v, cli::Value(args, &i));
      NRMC_ASSIGN_OR_RETURN(o.domain, cli::Domain(v));
    } else if (a == "--topic") {
      NRMC_ASSIGN_OR_RETURN(const std::string v, cli::Value(args, &i));
      NRMC_RETURN_IF_ERROR(cli::AddTopic("--topic", v, &o.topics));
    } else if (a == "--all") {
      all = true;
    } else if (a == "--duration") {
      NRMC_ASSIGN_OR_RETURN(const std::string v, cli::Value(args, &i));
      NRMC_ASSIGN_OR_RETURN(o.duration_s, cli::Seconds("--duration", v));
    } else if (a == "--realtime") {
      o.realtime = true;
    } else if (a == "--security") {
      NRMC_ASSIGN_OR_RETURN(o.security_dir, cli::Value(args, &i));
    } else if (a == "--compression") {
      NRMC_ASSIGN_OR_RETURN(const std::string v, cli::Value(args, &i));
      NRMC_ASSIGN_OR_RETURN(o.compression, CompressionFlag(v));
    } else if (a == "--no-views") {
      o.views = false;
    } else {
      return Status::InvalidArgument("unknown argument '" + a + "'");
    }
  }
  if (o.help) return o;
  if (all && !o.topics.empty()) return Status::InvalidArgument("--all and --topic exclude each other");
  if (o.out.empty()) return Status::InvalidArgument("--out FILE is required");
  return o;
}

int RunRecord(const RecordOptions& options) {
  runtime::BlockShutdownSignals();
  if (Status s = cli::Security(options.security_dir, "recorder"); !s.ok()) {
    std::fprintf(stderr, "nrmc-record: %s\n", s.message().c_str());
    return 2;
  }
  auto participant = runtime::Participant::Create(options.domain, "nrmc-record");
  if (!participant.ok()) {
    std::fprintf(stderr, "nrmc-record: %s\n", participant.status().message().c_str());
    return 1;
  }
  Recorder recorder(options, *participant);
  if (Status s = recorder.Init(); !s.ok()) {
    std::fprintf(stderr, "nrmc-record: %s\n", s.message().c_str());
    return 1;
  }
  return recorder.Run();
}

int RecordMain(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (!args.empty() && (args[0] == "inspect" || args[0] == "recover")) {
    const bool inspect = args[0] == "inspect";
    const bool json = inspect && args.size() == 3 && args[1] == "--json";
    if (args.size() == 2 && (args[1] == "--help" || args[1] == "-h")) {
      std::fputs(kUsage, stdout);
      return 0;
    }
    if (args.size() == 2 || json) {
      const std::string& file = args.back();
      if (inspect) return InspectMain(file, json);
      auto report = mcap::Recover(file);
      if (!report.ok()) {
        std::fprintf(stderr, "nrmc-record recover: %s\n", report.status().message().c_str());
        return 1;
      }
      std::printf("nrmc-record recover: %s\n", report->c_str());
      return 0;
    }
    std::fprintf(stderr, "nrmc-record: %s takes one FILE%s\n%s", args[0].c_str(), inspect ? " (and --json)" : "", kUsage);
    return 2;
  }
  auto options = ParseRecordArgs(args);
  if (!options.ok()) {
    std::fprintf(stderr, "nrmc-record: %s\n%s", options.status().message().c_str(), kUsage);
    return 2;
  }
  if (options->help) {
    std::fputs(kUsage, stdout);
    return 0;
  }
  std::string command = "nrmc-record";
  for (const std::string& a : args) command += " " + a;
  options->command = command;
  return RunRecord(*options);
}

}  // namespace nrmc::recorder
