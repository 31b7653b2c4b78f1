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
  last_publish_ns_ = s.stamp_ns;
  return writer_.Write(s);
}

void CountRefusedWriters(WriterAdmission* admission, StatusReporter& status) {
  if (admission == nullptr) return;
  admission->set_sink([&status, topic = admission->topic()](const std::string& warning, bool new_writer) {
    (void)status.Refuse(Refusal::kWriter, topic, warning, new_writer);
  });
}

Result<std::vector<FeatureFrame>> TakeFeatureFrames(Reader<nrmc_vision_Features>& reader, StatusReporter& status,
                                                    int* points, int64_t nrmc_common_Stamps::*stamp) {
  const int64_t now = dds_time();
  return TakeChecked(reader, status, "features", [&](const nrmc_vision_Features& m) -> Result<FeatureFrame> {
    auto f = FromMsg(m, *points);
    if (!f.ok()) return f.status().WithContext("frame " + std::to_string(m.state.frame));
    if (*points <= 0) *points = static_cast<int>(f->px.cols());
    if (stamp != nullptr) f->stamps.*stamp = now;
    return f;
  });
}

}  // namespace nrmc::runtime
