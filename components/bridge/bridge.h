// nrmc-bridge: serves a running graph's DDS topics, and the Foxglove views of
// them, over the Foxglove WebSocket protocol (foxglove.websocket.v1), so the
// Foxglove app connects to a live run (docs/design.md, "Live bridge").
//
// - Listens on 127.0.0.1:8765 by default (--listen HOST:PORT; port 0: a free
//   one, printed). Each client gets serverInfo and one advertise of every
//   channel (bridge/channels.h).
// - Costs nothing nobody asks for: the DDS reader of a topic exists only while
//   some client subscribes to its channel or to a view made from it
//   (foxglove::ViewSources), and is deleted when the last such subscription
//   ends; without an image subscriber there is no image reader, and no image
//   crosses to this process. Readers are a tool's (runtime::TapQos):
//   best-effort and volatile (they never hold a writer back and match the
//   lockstep and the realtime writers alike), reliable and transient-local for
//   the latched topics (late joiners get the last sample).
// - Never blocks the DDS side: a reader's listener takes its samples (Cyclone's
//   bytes) and posts them to the server thread; there each subscription gets
//   them in its own queue, bounded (--queue N messages): when full, its oldest
//   is dropped and counted. Frames are handed to the socket only while fewer
//   than kInFlightBytes wait in websocketpp's write buffer, the smallest
//   waiting frame first: a slow link carries every twist and as many images
//   as it can.
// - Client messages are checked (bridge/session.h): anything malformed gets a
//   status message; a client that goes away mid-stream is cleaned up (its
//   subscriptions released, its queues freed).
// - "nrmc-bridge: readers: ..." on stderr whenever the set of readers or
//   clients changes, and every second with --stats (clients, samples taken
//   from DDS, messages sent, dropped); "nrmc-bridge: client N gone: ..." with
//   that client's counts when it leaves.
// - SIGINT/SIGTERM: closes every connection (going away) and exits 0.
// Two threads of its own: the main thread's runtime::Loop waits for the signal;
// the server thread runs the sockets and every piece of bridge state.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/status.h"

namespace nrmc::bridge {

struct BridgeOptions {
  uint32_t domain = 0;
  std::string security_dir;  // --security DIR: DDS Security as identity "bridge" (read-only)
  std::string host = "127.0.0.1";
  uint16_t port = 8765;
  size_t queue = 16;  // --queue N: messages kept per subscription before its oldest is dropped
  bool stats = false;
  bool help = false;
};

// Clients served at once: each may hold up to a queue per channel (images
// among them); a handshake beyond is refused (HTTP 503).
inline constexpr size_t kMaxClients = 32;
// Bytes a client may have waiting in websocketpp's write buffer before its
// queue waits (a few 640 x 480 images).
inline constexpr size_t kInFlightBytes = 1 << 20;

const char* BridgeUsage();
// Parses the arguments after argv[0]. Errors are usage errors (exit 2).
Result<BridgeOptions> ParseBridgeArgs(const std::vector<std::string>& args);
// Serves until SIGINT/SIGTERM; returns the exit code (0, 1 failed, 2 setup).
int RunBridge(const BridgeOptions& options);
// main() of nrmc-bridge.
int BridgeMain(int argc, char** argv);

}  // namespace nrmc::bridge
