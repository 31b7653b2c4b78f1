#include "runtime/run_source.h"

#include <cstdio>
#include <fstream>
#include <utility>

#include "runtime/topic_table.h"

namespace nrmc::runtime {

void StartWhenGraphReady(Loop* loop, Loop::Timer* start_timer, std::function<bool()> graph_ready, double settle_s,
                         Loop::Handler start) {
  WhenReady(loop, std::move(graph_ready), [start_timer, settle_s, start = std::move(start)] {
    start_timer->Set(dds_time() + static_cast<dds_duration_t>(settle_s * 1e9), start);
    return Status::Ok();
  });
}

Status NoModelWithin(double model_timeout_s) {
  return Status::FailedPrecondition("no model on " + std::string(topics::kModel) + " after " +
                                    std::to_string(model_timeout_s) + " s (model_timeout_s)");
}

Status WriteRunSummary(const std::string& summary_path, const JsonObject& json, const std::string& text) {
  std::fputs(text.c_str(), stdout);
  std::fflush(stdout);
  if (summary_path.empty()) return Status::Ok();
  std::string txt_path = summary_path;
  const size_t dot = txt_path.rfind(".json");
  txt_path = (dot != std::string::npos ? txt_path.substr(0, dot) : txt_path) + ".txt";
  std::ofstream(summary_path) << json.ToString() << "\n";
  std::ofstream(txt_path) << text;
  if (!std::ifstream(summary_path)) return Status::Io("cannot write the summary to " + summary_path);
  return Status::Ok();
}

Status AnnounceRunDone(CameraFrame last, Writer<nrmc_common_CameraState>& state_w, StatusReporter& status,
                       const std::string& detail) {
  last.phase = RunPhase::kDone;
  const CameraStateMsg state(last);
  NRMC_RETURN_IF_ERROR(state_w.Write(state.msg));
  return status.Set(nrmc_system_STATE_STOPPING, detail);
}

Status RunSourceLoopEnd(Status loop_status, bool summarized, const std::string& who) {
  NRMC_RETURN_IF_ERROR(loop_status);
  if (summarized) return Status::Ok();
  if (ShutdownSignal() != 0) {
    // Named: a stop that is not the launcher's (iox-roudi ends its clients on SIGTERM).
    const std::string why = "stopped by " + ShutdownSignalDescription() + " before the run ended";
    std::printf("%s: %s\n", who.c_str(), why.c_str());
    std::fflush(stdout);
    return Status::FailedPrecondition(why);
  }
  return Status::FailedPrecondition("stopped before the run ended");
}

}  // namespace nrmc::runtime
