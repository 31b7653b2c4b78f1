// What the components that drive a run share (camera-sim, video-source: the
// run source, config::RunSource; docs/design.md, "Run phases" and "Metric"),
// one piece for both: the start gate, the model's timeout, and the end -- the
// summary printed and written, the DONE camera state that tells the graph the
// run is over, and what the component's loop ends with.
#pragma once

#include <functional>
#include <string>

#include "core/json.h"
#include "core/status.h"
#include "runtime/endpoint.h"
#include "runtime/loop.h"
#include "runtime/messages.h"
#include "runtime/status_reporter.h"

namespace nrmc::runtime {

// The start gate: once `graph_ready` holds (polled, WhenReady), `start` on
// `start_timer` settle_s later (start_settle_s).
void StartWhenGraphReady(Loop* loop, Loop::Timer* start_timer, std::function<bool()> graph_ready, double settle_s,
                         Loop::Handler start);

// The error of a run whose model did not come within model_timeout_s of the learning's end.
Status NoModelWithin(double model_timeout_s);

// `text` on stdout; with a summary_path, `json` there and `text` beside it
// (the path's .json replaced by .txt). Errors: the JSON file cannot be written.
Status WriteRunSummary(const std::string& summary_path, const JsonObject& json, const std::string& text);

// A DONE camera state for `last` (its frame, t, pose and K kept), then the
// status STOPPING with `detail`.
Status AnnounceRunDone(CameraFrame last, Writer<nrmc_common_CameraState>& state_w, StatusReporter& status,
                       const std::string& detail);

// What the run source's Run() returns once its loop has ended: the loop's
// error; Ok when the run was summarised; else a stop before the run ended,
// naming the signal and its sender when one stopped it (said on stdout as
// "<who>: ...": a stop that is not the launcher's, docs/design.md "Supervision").
Status RunSourceLoopEnd(Status loop_status, bool summarized, const std::string& who);

}  // namespace nrmc::runtime
