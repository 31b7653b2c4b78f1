#include "monitor/commands.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "monitor/report.h"
#include "monitor/sample_format.h"
#include "monitor/stats.h"
#include "monitor/topic_table.h"
#include "monitor/watch_state.h"
#include "runtime/builtin.h"
#include "runtime/loop.h"
#include "runtime/participant.h"
#include "runtime/status_reporter.h"
#include "runtime/types.h"

namespace nrmc::monitor {

using runtime::DiscoveryReader;
using runtime::Loop;
using runtime::Participant;
using runtime::Received;
using runtime::TapReader;

namespace {

int64_t MonoNow() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

void Print(const std::string& text) {
  std::fputs(text.c_str(), stdout);
  std::fflush(stdout);
}

void PrintLines(const std::vector<std::string>& lines) {
  for (const std::string& l : lines) std::fputs((l + "\n").c_str(), stdout);
  if (!lines.empty()) std::fflush(stdout);
}

// CLOCK_REALTIME in ns, the clock of Loop timers (dds_time()).
int64_t WallNow() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

dds_time_t WallAfter(double seconds) { return WallNow() + static_cast<dds_duration_t>(seconds * 1e9); }

// Calls `tick` every `period_s` on the loop's timer; `end_s` > 0 stops the
// loop that many seconds from now (after a last tick).
class Ticker {
 public:
  Ticker(Loop* loop, double period_s, dds_time_t end, std::shared_ptr<std::function<Status()>> tick)
      : loop_(loop), period_s_(period_s), end_(end), tick_(std::move(tick)) {}
  Status operator()() const {
    NRMC_RETURN_IF_ERROR((*tick_)());
    const dds_time_t now = WallNow();
    if (now >= end_) {
      loop_->Stop();
      return Status::Ok();
    }
    loop_->SetTimer(std::min(end_, now + static_cast<dds_duration_t>(period_s_ * 1e9)), *this);
    return Status::Ok();
  }

 private:
  Loop* loop_;
  double period_s_;
  dds_time_t end_;
  std::shared_ptr<std::function<Status()>> tick_;
};

void Every(Loop* loop, double period_s, double end_s, std::function<Status()> tick) {
  const dds_time_t end = end_s > 0 ? WallAfter(end_s) : DDS_NEVER;
  loop->SetTimer(std::min(end, WallAfter(period_s)),
                 Ticker(loop, period_s, end, std::make_shared<std::function<Status()>>(std::move(tick))));
}

Result<Participant> MonitorParticipant(const Args& args) { return Participant::Create(args.domain, kMonitorName); }

// The last status sample of every status writer, by publication handle.
Status TakeStatuses(runtime::Reader<nrmc_system_ComponentStatus>& r, std::map<uint64_t, StatusInfo>* out) {
  auto taken = r.Take([&](const nrmc_system_ComponentStatus& m, const dds_sample_info_t& info) {
    (*out)[info.publication_handle] = ToStatusInfo(m);
  });
  return taken.ok() ? Status::Ok() : taken.status();
}

// A reader of one of our topics behind a type-independent face.
class Tap {
 public:
  virtual ~Tap() = default;
  virtual dds_entity_t reader() const = 0;
  // Takes every sample: for latency and deadlines.
  struct Seen {
    int64_t source_ns = 0;
    Received received;
    const nrmc_common_Stamps* stamps = nullptr;  // valid during the callback
    FrameTime frame;
  };
  virtual Status Take(const std::function<void(const Seen&)>& f) = 0;
};

template <typename T>
class TapOf final : public Tap {
 public:
  explicit TapOf(TapReader<T> r) : r_(std::move(r)) {}
  dds_entity_t reader() const override { return r_.get(); }
  Status Take(const std::function<void(const Seen&)>& f) override {
    auto taken = r_.Take([&](const T& m, const dds_sample_info_t& info, const Received& rx) {
      f(Seen{info.source_timestamp, rx, StampsOf(m), FrameTimeOf(m)});
    });
    return taken.ok() ? Status::Ok() : taken.status();
  }

 private:
  TapReader<T> r_;
};

Result<std::unique_ptr<Tap>> MakeTap(const Participant& p, const OurTopic& topic, const runtime::TapQos& qos) {
  return WithType(topic.type, [&](auto tag) -> Result<std::unique_ptr<Tap>> {
    using T = typename decltype(tag)::type;
    NRMC_ASSIGN_OR_RETURN(auto r, TapReader<T>::Create(p, topic.name, qos));
    return std::unique_ptr<Tap>(new TapOf<T>(std::move(r)));
  });
}

}  // namespace

// ---- ps, topics -----------------------------------------------------------

Status RunPs(const Args& args) {
  NRMC_ASSIGN_OR_RETURN(Participant p, MonitorParticipant(args));
  NRMC_ASSIGN_OR_RETURN(DiscoveryReader d, DiscoveryReader::Create(p));
  NRMC_ASSIGN_OR_RETURN(auto status, runtime::Reader<nrmc_system_ComponentStatus>::Create(p, runtime::StatusPort()));
  NRMC_ASSIGN_OR_RETURN(runtime::DiscoverySnapshot snapshot, runtime::DiscoverFor(p, &d, args.wait_s));
  std::map<uint64_t, StatusInfo> statuses;
  NRMC_RETURN_IF_ERROR(TakeStatuses(status, &statuses));
  Print(FormatPs(PsRows(snapshot, d.self_handle(), statuses)));
  return Status::Ok();
}

Status RunTopics(const Args& args) {
  NRMC_ASSIGN_OR_RETURN(Participant p, MonitorParticipant(args));
  NRMC_ASSIGN_OR_RETURN(DiscoveryReader d, DiscoveryReader::Create(p));
  NRMC_ASSIGN_OR_RETURN(runtime::DiscoverySnapshot snapshot, runtime::DiscoverFor(p, &d, args.wait_s));
  Print(FormatTopics(snapshot, d.self_handle(), args.verbose));
  return Status::Ok();
}

// ---- hz -------------------------------------------------------------------

Status RunHz(const Args& args) {
  const OurTopic& topic = *FindOurTopic(args.topics.at(0));
  NRMC_ASSIGN_OR_RETURN(Participant p, MonitorParticipant(args));
  NRMC_ASSIGN_OR_RETURN(std::unique_ptr<Tap> tap, MakeTap(p, topic, MonitorQos(topic, false)));
  RateWindow window(args.window_s);
  RateTotal total;
  FrameCoverage frames;
  Loop loop(p);
  NRMC_RETURN_IF_ERROR(loop.Watch(tap->reader(), [&]() -> Status {
    return tap->Take([&](const Tap::Seen& s) {
      if (args.count > 0 && static_cast<int64_t>(total.count()) >= args.count) return;
      window.Add(s.received.mono_ns);
      total.Add(s.received.mono_ns);
      if (s.frame.known) frames.Add(s.frame.frame);
      if (args.count > 0 && static_cast<int64_t>(total.count()) >= args.count) loop.Stop();
    });
  }));
  Every(&loop, 1.0, args.duration_s, [&]() -> Status {
    Print(FormatHzLine(topic.name, window.Stats(MonoNow())) + "\n");
    return Status::Ok();
  });
  NRMC_RETURN_IF_ERROR(loop.Run());
  const RateStats r = total.Stats();
  Print(FormatHzSummary(topic.name, r, &frames) + "\n");
  if (r.samples < 2) return Status::NotFound("hz: fewer than 2 samples on " + std::string(topic.name));
  return Status::Ok();
}

// ---- echo -----------------------------------------------------------------

namespace {

template <typename T>
Status EchoTyped(const Participant& p, const OurTopic& topic, const Args& args) {
  NRMC_ASSIGN_OR_RETURN(auto r, TapReader<T>::Create(p, topic.name, MonitorQos(topic, true)));
  int shown = 0;
  Loop loop(p);
  NRMC_RETURN_IF_ERROR(loop.Watch(r.get(), [&]() -> Status {
    auto taken = r.Take([&](const T& m, const dds_sample_info_t& info, const Received& rx) {
      if (args.count > 0 && shown >= args.count) return;
      ++shown;
      Print(FormatEchoHeader(topic.name, SampleMeta{shown, info.source_timestamp, rx.wall_ns}) + FormatBody(m));
      if (args.count > 0 && shown >= args.count) loop.Stop();
    });
    return taken.ok() ? Status::Ok() : taken.status();
  }));
  if (args.duration_s > 0)
    loop.SetTimer(WallAfter(args.duration_s), [&]() -> Status {
      loop.Stop();
      return Status::Ok();
    });
  NRMC_RETURN_IF_ERROR(loop.Run());
  if (args.count > 0 && shown < args.count && runtime::ShutdownSignal() == 0)
    return Status::NotFound("echo: " + std::to_string(shown) + " of " + std::to_string(args.count) + " samples on " +
                            topic.name + " within " + std::to_string(args.duration_s) + " s");
  return Status::Ok();
}

}  // namespace

Status RunEcho(const Args& args) {
  const OurTopic& topic = *FindOurTopic(args.topics.at(0));
  NRMC_ASSIGN_OR_RETURN(Participant p, MonitorParticipant(args));
  return WithType(topic.type, [&](auto tag) -> Status {
    return EchoTyped<typename decltype(tag)::type>(p, topic, args);
  });
}

// ---- latency --------------------------------------------------------------

Status RunLatency(const Args& args) {
  std::vector<const OurTopic*> topics;
  for (const std::string& t : args.topics) topics.push_back(FindOurTopic(t));
  if (topics.empty()) topics = PeriodicTopics();
  NRMC_ASSIGN_OR_RETURN(Participant p, MonitorParticipant(args));
  struct Collected {
    std::vector<double> source_ms, capture_ms;
    bool has_stamps = false;
  };
  std::vector<std::unique_ptr<Tap>> taps;
  std::vector<Collected> collected(topics.size());
  Loop loop(p);
  for (size_t i = 0; i < topics.size(); ++i) {
    NRMC_ASSIGN_OR_RETURN(std::unique_ptr<Tap> tap, MakeTap(p, *topics[i], MonitorQos(*topics[i], false)));
    Tap* t = tap.get();
    Collected* c = &collected[i];
    NRMC_RETURN_IF_ERROR(loop.Watch(t->reader(), [t, c]() -> Status {
      return t->Take([c](const Tap::Seen& s) {
        c->source_ms.push_back(static_cast<double>(s.received.wall_ns - s.source_ns) * 1e-6);
        if (s.stamps != nullptr) {
          c->has_stamps = true;
          if (s.stamps->capture_ns != 0)
            c->capture_ms.push_back(static_cast<double>(s.received.wall_ns - s.stamps->capture_ns) * 1e-6);
        }
      });
    }));
    taps.push_back(std::move(tap));
  }
  const int64_t start = MonoNow();
  loop.SetTimer(WallAfter(args.duration_s), [&]() -> Status {
    loop.Stop();
    return Status::Ok();
  });
  NRMC_RETURN_IF_ERROR(loop.Run());
  std::vector<LatencyRow> rows;
  size_t total = 0;
  for (size_t i = 0; i < topics.size(); ++i) {
    LatencyRow row;
    row.topic = topics[i]->name;
    row.source_ms = Summarize(collected[i].source_ms);
    row.has_stamps = collected[i].has_stamps;
    row.capture_ms = Summarize(collected[i].capture_ms);
    total += row.source_ms.count;
    rows.push_back(std::move(row));
  }
  Print(FormatLatency(rows, static_cast<double>(MonoNow() - start) * 1e-9));
  if (total == 0) return Status::NotFound("latency: no samples on any topic");
  return Status::Ok();
}

// ---- watch ----------------------------------------------------------------

Status RunWatch(const Args& args) {
  NRMC_ASSIGN_OR_RETURN(Participant p, MonitorParticipant(args));
  NRMC_ASSIGN_OR_RETURN(DiscoveryReader d, DiscoveryReader::Create(p));
  NRMC_ASSIGN_OR_RETURN(auto status, runtime::Reader<nrmc_system_ComponentStatus>::Create(p, runtime::StatusPort()));
  WatchOptions options;
  options.own_host = runtime::LocalHostName();
  options.self_handle = d.self_handle();
  WatchState state(options);
  Loop loop(p);

  auto discovery = [&]() -> Status {
    NRMC_ASSIGN_OR_RETURN(std::vector<runtime::DiscoveryEvent> events, d.Take());
    if (!events.empty()) PrintLines(state.OnDiscovery(events, MonoNow()));
    return Status::Ok();
  };
  NRMC_RETURN_IF_ERROR(loop.Watch(d.participant_reader(), discovery));
  NRMC_RETURN_IF_ERROR(loop.Watch(d.publication_reader(), discovery));
  NRMC_RETURN_IF_ERROR(loop.Watch(d.subscription_reader(), discovery));
  NRMC_RETURN_IF_ERROR(loop.Watch(status.get(), [&]() -> Status {
    NRMC_RETURN_IF_ERROR(discovery());  // the writer of a status sample is known before the sample
    std::vector<std::string> lines;
    auto taken = status.Take([&](const nrmc_system_ComponentStatus& m, const dds_sample_info_t& info) {
      const std::vector<std::string> l = state.OnStatus(ToStatusInfo(m), info.publication_handle, MonoNow());
      lines.insert(lines.end(), l.begin(), l.end());
    });
    PrintLines(lines);
    return taken.ok() ? Status::Ok() : taken.status();
  }));

  // The deadline-watched topics: arrivals only (keep-last 4 keeps a burst).
  std::vector<std::unique_ptr<Tap>> taps;
  runtime::TapQos qos;
  qos.depth = 4;
  std::string watched;
  for (const std::string& name : args.deadline_topics) {
    NRMC_ASSIGN_OR_RETURN(std::unique_ptr<Tap> tap, MakeTap(p, *FindOurTopic(name), qos));
    Tap* t = tap.get();
    NRMC_RETURN_IF_ERROR(loop.Watch(t->reader(), [t, name, &state]() -> Status {
      std::vector<std::string> lines;
      NRMC_RETURN_IF_ERROR(t->Take([&](const Tap::Seen& s) {
        const std::vector<std::string> l = state.OnTopicSample(name, s.frame, s.received.mono_ns);
        lines.insert(lines.end(), l.begin(), l.end());
      }));
      PrintLines(lines);
      return Status::Ok();
    }));
    taps.push_back(std::move(tap));
    watched += (watched.empty() ? "" : ", ") + name;
  }
  Print("nrmc-monitor: watching domain " + std::to_string(args.domain) + " from host " + options.own_host +
        " (deadlines: " + (watched.empty() ? "none" : watched) + ")\n");
  Every(&loop, 0.1, args.duration_s, [&]() -> Status {
    PrintLines(state.OnTick(MonoNow()));
    return Status::Ok();
  });
  return loop.Run();
}

int RunCommand(const Args& args) {
  // Credentials first: a bad file is a usage error, named (docs/design.md, "Security").
  if (args.command != Command::kHelp && !args.security_dir.empty()) {
    if (Status bad = runtime::UseSecurity(args.security_dir, "monitor"); !bad.ok()) {
      std::fprintf(stderr, "nrmc-monitor: %s\n", bad.message().c_str());
      return 2;
    }
  }
  if (args.shared_memory) runtime::UseSharedMemory();
  Status s;
  switch (args.command) {
    case Command::kHelp: Print(Usage()); return 0;
    case Command::kPs: s = RunPs(args); break;
    case Command::kTopics: s = RunTopics(args); break;
    case Command::kHz: s = RunHz(args); break;
    case Command::kEcho: s = RunEcho(args); break;
    case Command::kLatency: s = RunLatency(args); break;
    case Command::kWatch: s = RunWatch(args); break;
  }
  if (s.ok()) return 0;
  std::fprintf(stderr, "nrmc-monitor: %s\n", s.message().c_str());
  return 1;
}

}  // namespace nrmc::monitor
