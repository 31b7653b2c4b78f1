// Shared memory of a launched run (docs/design.md, "Shared memory"): the
// iceoryx daemon (RouDi) nrmc-launch starts on a host before any component
// and stops after all of them, with memory pools computed from the topic
// table. Thread-compatible (pure functions but for the socket probe).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/status.h"
#include "runtime/topic_table.h"

namespace nrmc::launcher {

// One iceoryx memory pool: `count` chunks of `size` bytes.
struct MemPool {
  uint64_t size = 0;
  uint32_t count = 0;
};

// What a chunk holds besides the sample: iceoryx 2.0's chunk header (40 B)
// and Cyclone 0.10.2's user header (iceoryx_header_t, 48 B), with their
// alignment: 1 KiB covers both with room.
inline constexpr uint64_t kChunkOverheadBytes = 1024;
// Loans a writer may hold at once (Cyclone 0.10.2's MAX_PUB_LOANS) plus the
// chunk in flight while it is published.
inline constexpr uint32_t kChunksPerWriter = 8 + 1;
// A tool's reader of the image (nrmc-monitor --shared-memory: keep-last 64).
inline constexpr uint32_t kToolReaderDepth = 64;

// The pools of a run: for every topic that goes over shared memory
// (runtime::SharedMemoryTopic), chunks of its sample size plus
// kChunkOverheadBytes (rounded up to 1 KiB), as many as every reader can
// hold (history plus the iceoryx subscriber queue, each the reader's depth:
// each table reader, and one tool reader of kToolReaderDepth) plus
// kChunksPerWriter for the writer; and a small pool of 1 KiB chunks.
std::vector<MemPool> SharedMemoryPools(const runtime::RunQos& run);
// RouDi's configuration (TOML, iceoryx 2.0: [general] version 1, one
// [[segment]] with its [[segment.mempool]]s).
std::string RouDiConfigToml(const std::vector<MemPool>& pools);
// How many bytes of shared memory the pools take.
uint64_t PoolBytes(const std::vector<MemPool>& pools);

// The RouDi line that says it accepts clients (the components start after it).
inline constexpr const char* kRouDiReadyLine = "RouDi is ready for clients";
// How long RouDi may take to say so.
inline constexpr double kRouDiReadyTimeoutS = 10;
// How long after the last component exited RouDi is stopped: it removes a
// process that died without unregistering (every SIGTERMed component) once
// its keep-alive timeout (1.5 s in iceoryx 2.0) has passed; stopped before,
// it tries to stop that process itself, fails (no such process) and aborts.
inline constexpr double kRouDiStopDelayS = 2.5;

// The command line of RouDi with the configuration `toml_path`: iox-roudi
// (found on PATH; error naming the package) -c <toml_path>.
Result<std::vector<std::string>> RouDiArgv(const std::string& toml_path);

// OK when no RouDi runs on this machine; else the error says that one runs
// which this launcher did not start, and that it is left alone.
Status CheckNoForeignRouDi();

}  // namespace nrmc::launcher
