// What the harnesses share: the fuzzer's bytes as a file (the parsers under
// test take paths, as the processes do) and the framed form of record files.
#pragma once

#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include <google/protobuf/stubs/logging.h>

#include "storage/record_io.h"

namespace nrmc::fuzz {

// An in-memory regular file (memfd) reached by a path: no disk, and the
// readers see a regular file as they would on disk (ReadConfigFile refuses
// FIFOs and devices). One per process.
class InputFile {
 public:
  InputFile() : fd_(memfd_create("nrmc-fuzz-input", 0)), path_("/proc/self/fd/" + std::to_string(fd_)) {
    if (fd_ < 0) std::abort();
  }
  // Replaces the file's contents; returns its path.
  const std::string& Write(std::string_view bytes) {
    if (ftruncate(fd_, 0) != 0) std::abort();
    size_t done = 0;
    while (done < bytes.size()) {
      const ssize_t n = pwrite(fd_, bytes.data() + done, bytes.size() - done, static_cast<off_t>(done));
      if (n <= 0) std::abort();
      done += static_cast<size_t>(n);
    }
    return path_;
  }
  const std::string& path() const { return path_; }

 private:
  int fd_;
  std::string path_;
};

// The harnesses of record files take either the file's bytes (mode byte
// even: framing, CRCs and torn tails are fuzzed) or payloads separated by
// kRecordSeparator that the harness frames with RecordWriter (mode byte odd:
// the CRCs are right, so the fuzzer reaches the records' contents).
inline constexpr std::string_view kRecordSeparator = "\xffREC";

inline std::vector<std::string_view> SplitRecords(std::string_view bytes) {
  std::vector<std::string_view> out;
  for (;;) {
    const size_t at = bytes.find(kRecordSeparator);
    out.push_back(bytes.substr(0, at));
    if (at == std::string_view::npos) return out;
    bytes.remove_prefix(at + kRecordSeparator.size());
  }
}

inline std::string JoinRecords(const std::vector<std::string>& payloads) {
  std::string out;
  for (size_t i = 0; i < payloads.size(); ++i) {
    if (i > 0) out += kRecordSeparator;
    out += payloads[i];
  }
  return out;
}

// Writes the fuzzer's input as a record file of `format` into `file`;
// returns its path. data[0] is the mode byte (see above).
inline const std::string& WriteRecordInput(InputFile* file, std::string_view format, const uint8_t* data,
                                           size_t size) {
  if (size == 0) return file->Write({});
  const std::string_view rest(reinterpret_cast<const char*>(data) + 1, size - 1);
  if ((data[0] & 1) == 0) return file->Write(rest);
  auto writer = RecordWriter::Create(file->path(), format);
  if (!writer.ok()) std::abort();
  for (std::string_view payload : SplitRecords(rest))
    if (!writer->Append(payload).ok()) std::abort();
  if (!writer->Close().ok()) std::abort();
  return file->path();
}

// Silences protobuf's own log lines (an invalid UTF-8 string field is logged
// on every parse and parsed anyway): they would flood the fuzzer's output.
inline void QuietProtobuf() { google::protobuf::SetLogHandler(nullptr); }

}  // namespace nrmc::fuzz
