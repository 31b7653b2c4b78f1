#include "runtime/status_reporter.h"

#include <unistd.h>

#include <cstdio>

namespace nrmc::runtime {

Port StatusPort() { return FindTopic(topics::kStatus)->lockstep; }

Result<StatusReporter> StatusReporter::Create(const Participant& participant, const std::string& component) {
  NRMC_ASSIGN_OR_RETURN(auto w, Writer<nrmc_system_ComponentStatus>::Create(participant, StatusPort()));
  StatusReporter r(std::move(w), component);
  NRMC_RETURN_IF_ERROR(r.Publish());
  return r;
}

StatusReporter::StatusReporter(Writer<nrmc_system_ComponentStatus> w, std::string component)
    : writer_(std::move(w)), component_(std::move(component)) {
  char host[256] = "";
  gethostname(host, sizeof(host) - 1);
  host_ = host;
}

Status StatusReporter::Set(nrmc_system_ComponentState state, const std::string& detail, double progress) {
  state_ = state;
  detail_ = detail;
  progress_ = progress;
  return Publish();
}

Status StatusReporter::CountFrame() {
  ++frames_;
  if (dds_time() - last_publish_ns_ < DDS_MSECS(500)) return Status::Ok();
  return Publish();
}

const char* StateName(nrmc_system_ComponentState state) {
  switch (state) {
    case nrmc_system_STATE_STARTING: return "STARTING";
    case nrmc_system_STATE_READY: return "READY";
    case nrmc_system_STATE_RUNNING: return "RUNNING";
    case nrmc_system_STATE_DEGRADED: return "DEGRADED";
    case nrmc_system_STATE_STOPPING: return "STOPPING";
    case nrmc_system_STATE_FAILED: return "FAILED";
  }
  return "?";
}

const char* RefusalName(Refusal r) {
  switch (r) {
    case Refusal::kMalformed: return "malformed";
    case Refusal::kWriter: return "writer";
    case Refusal::kFrame: return "frame";
    case Refusal::kEnvelope: return "envelope";
    case Refusal::kOther: return "other";
  }
  return "?";
}

Status StatusReporter::Refuse(Refusal reason, const std::string& topic, const std::string& warning, bool always_log) {
  ++dropped_;
  ++refusals_[{reason, topic}];
  last_warning_ = warning;
  if (always_log || dropped_ <= 10 || dropped_ % 100 == 0)
    std::fprintf(stderr, "warning: dropped sample #%llu: %s\n", static_cast<unsigned long long>(dropped_),
                 warning.c_str());
  return Publish();
}

Status StatusReporter::Publish() {
  nrmc_system_ComponentStatus s{};
  s.component = const_cast<char*>(component_.c_str());
  s.pid = static_cast<int32_t>(getpid());
  s.host = const_cast<char*>(host_.c_str());
  s.state = state_;
  s.detail = const_cast<char*>(detail_.c_str());
  s.progress = progress_;
  s.frames = frames_;
  s.dropped = dropped_;
  s.last_warning = const_cast<char*>(last_warning_.c_str());
  s.stamp_ns = dds_time();
  std::vector<nrmc_system_RefusalCount> refused;
  refused.reserve(refusals_.size());
  for (const auto& [key, count] : refusals_)
    refused.push_back({const_cast<char*>(RefusalName(key.first)), const_cast<char*>(key.second.c_str()), count});
  Borrow(&s.refused, refused);
  last_publish_ns_ = s.stamp_ns;
  return writer_.Write(s);
}

namespace {
std::string RefusalKey(const std::string& reason, const std::string& topic) {
  return topic.empty() ? reason : topic + " " + reason;
}
}  // namespace

ComponentDrops DropsOf(const nrmc_system_ComponentStatus& s) {
  ComponentDrops d;
  d.component = s.component != nullptr ? s.component : "?";
  d.dropped = s.dropped;
  for (uint32_t i = 0; i < s.refused._length && s.refused._buffer != nullptr; ++i) {
    const nrmc_system_RefusalCount& r = s.refused._buffer[i];
    d.refused[RefusalKey(r.reason != nullptr ? r.reason : "?", r.topic != nullptr ? r.topic : "")] += r.count;
  }
  return d;
}

ComponentDrops DropsOf(const StatusReporter& r) {
  ComponentDrops d;
  d.component = r.component();
  d.dropped = r.dropped();
  for (const auto& [key, count] : r.refusals()) d.refused[RefusalKey(RefusalName(key.first), key.second)] += count;
  return d;
}

void AddDropsToSummary(const std::vector<ComponentDrops>& drops, JsonObject* json, std::string* text) {
  uint64_t total = 0;
  JsonObject by;
  std::string who;
  for (const ComponentDrops& d : drops) {
    total += d.dropped;
    JsonObject c;
    c.Add("dropped", static_cast<double>(d.dropped));
    JsonObject refused;
    std::string what;
    for (const auto& [key, count] : d.refused) {
      refused.Add(key, static_cast<double>(count));
      what += (what.empty() ? "" : ", ") + key + " " + std::to_string(count);
    }
    c.Add("refused", refused);
    by.Add(d.component, c);
    if (d.dropped > 0) who += "    " + d.component + ": " + std::to_string(d.dropped) + " (" + what + ")\n";
  }
  json->Add("dropped_samples", static_cast<double>(total));
  json->Add("dropped_by_component", by);
  *text += "  dropped samples: " + std::to_string(total) + (total > 0 ? " (every component's, from its status)\n" + who : "\n");
}

void CountRefusedWriters(WriterAdmission* admission, StatusReporter& status) {
  if (admission == nullptr) return;
  admission->set_sink([&status, topic = admission->topic()](const std::string& warning, bool new_writer) {
    (void)status.Refuse(Refusal::kWriter, topic, warning, new_writer);
  });
}

Result<std::vector<FeatureFrame>> TakeFeatureFrames(Reader<nrmc_vision_Features>& reader, StatusReporter& status,
                                                    int* points, int64_t nrmc_common_Stamps::*stamp,
                                                    FrameOrder* order) {
  const int64_t now = dds_time();
  NRMC_ASSIGN_OR_RETURN(
      std::vector<FeatureFrame> frames,
      TakeChecked(reader, status, "features", [&](const nrmc_vision_Features& m) -> Result<FeatureFrame> {
        auto f = FromMsg(m, *points);
        if (!f.ok()) return f.status().WithContext("frame " + std::to_string(m.state.frame));
        if (*points <= 0) *points = static_cast<int>(f->px.cols());
        if (stamp != nullptr) f->stamps.*stamp = now;
        return f;
      }));
  if (order == nullptr) return frames;
  return KeepInOrder(std::move(frames), order, now, status, reader.topic(), "features",
                     [](const FeatureFrame& f) { return f.camera.frame; });
}

}  // namespace nrmc::runtime
