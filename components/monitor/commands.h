// The subcommands of nrmc-monitor over DDS (through runtime: the built-in
// readers, tap readers, a Loop per command). Each prints to stdout and
// returns OK, or an error: a failing DDS call, or no data where the command
// needed some (hz without two samples, echo short of --count, latency
// without any sample). SIGINT/SIGTERM end a command early (Loop), with OK.
#pragma once

#include "core/status.h"
#include "monitor/args.h"

namespace nrmc::monitor {

// The participant name (and nrmc.component) of the monitor.
inline constexpr const char* kMonitorName = "nrmc-monitor";

Status RunPs(const Args& args);
Status RunTopics(const Args& args);
Status RunHz(const Args& args);
Status RunEcho(const Args& args);
Status RunLatency(const Args& args);
Status RunWatch(const Args& args);

// The subcommand of `args` (kHelp: the usage). Returns the exit code: 0, or 1 after printing the error.
int RunCommand(const Args& args);

}  // namespace nrmc::monitor
