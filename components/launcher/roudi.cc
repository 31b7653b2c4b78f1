// Shared memory of a launched run (see roudi.h).
#include "launcher/roudi.h"

#include <algorithm>
#include <sstream>

#include "launcher/host_exec.h"
#include "runtime/participant.h"

namespace nrmc::launcher {

namespace {
uint64_t RoundUp(uint64_t n, uint64_t to) { return (n + to - 1) / to * to; }

// The readers of `topic` by the table ("a, b"), each with the port's depth.
uint32_t TableReaders(const runtime::TopicInfo& topic) {
  const std::string list = topic.read_by;
  if (list.empty()) return 0;
  return static_cast<uint32_t>(std::count(list.begin(), list.end(), ',') + 1);
}
}  // namespace

std::vector<MemPool> SharedMemoryPools(const runtime::RunQos& run) {
  std::vector<MemPool> pools = {{1024, 64}};
  for (const runtime::TopicInfo& t : runtime::KnownTopics()) {
    if (!runtime::SharedMemoryTopic(t.name)) continue;
    const Result<runtime::Port> port = runtime::PortFor(t.name, run);
    const uint32_t depth =
        port.ok() ? static_cast<uint32_t>(std::max(1, runtime::HistoryDepth(port->qos, port->params))) : 1;
    MemPool p;
    p.size = RoundUp(t.descriptor->m_size + kChunkOverheadBytes, 1024);
    p.count = TableReaders(t) * 2 * depth + 2 * kToolReaderDepth + kChunksPerWriter;
    pools.push_back(p);
  }
  std::sort(pools.begin(), pools.end(), [](const MemPool& a, const MemPool& b) { return a.size < b.size; });
  return pools;
}

std::string RouDiConfigToml(const std::vector<MemPool>& pools) {
  std::ostringstream out;
  out << "# iceoryx RouDi configuration written by nrmc-launch from the topic table\n"
         "# (docs/design.md, \"Shared memory\"; components/launcher/roudi.h).\n"
         "[general]\nversion = 1\n\n[[segment]]\n";
  for (const MemPool& p : pools) out << "\n[[segment.mempool]]\nsize = " << p.size << "\ncount = " << p.count << "\n";
  return out.str();
}

uint64_t PoolBytes(const std::vector<MemPool>& pools) {
  uint64_t bytes = 0;
  for (const MemPool& p : pools) bytes += p.size * p.count;
  return bytes;
}

Result<std::vector<std::string>> RouDiArgv(const std::string& toml_path) {
  Result<std::string> exe = FindTool("iox-roudi");
  if (!exe.ok())
    return Status::NotFound("shared memory: no iox-roudi on PATH (Debian package iceoryx; deploy/install.sh installs it)");
  return std::vector<std::string>{*exe, "-c", toml_path, "-l", "warning"};
}

Status CheckNoForeignRouDi() {
  if (!runtime::ProbeRouDi().ok()) return Status::Ok();
  return Status::FailedPrecondition(
      std::string("shared memory: an iceoryx RouDi this launcher did not start already runs on this machine (") +
      runtime::kRouDiSocket +
      " answers); it is left alone: a run on it would use its memory pools, not the run's, and its stop would stop "
      "this run's processes. Stop it (its owner's), or run without shared memory");
}

}  // namespace nrmc::launcher
