// Framed record files: a small header naming the format, then length- and
// CRC-framed records. Used for the persisted model (model_store.h, format
// "nrmc.model") and for DDS recordings ("nrmc.recording").
//
// Layout (all integers little-endian):
//   file header: "NRMCREC1" | u32 L | format name (L bytes, 1..255) |
//                u32 version (kRecordFileVersion) | u32 masked CRC-32C of the preceding header bytes
//   record:      u32 payload length | u32 masked CRC-32C of the payload | payload
// Crash behaviour: each Append is a single write() of the whole record, so a
// writer killed at any moment (SIGKILL) leaves the records already appended
// intact plus at most one partial record at the end. The reader reports such
// a torn tail as a warning (truncated()), not an error, and reads everything
// before it; OpenForAppend cuts it off before appending. Damage inside the
// file (CRC mismatch, absurd length) is an error naming the path and offset.
// A corrupted length field that points past the end of the file cannot be told
// apart from a torn tail and is reported as truncated.
// Durability across power loss needs Sync(); Append alone only survives
// process death.
//
// Thread-compatible: one RecordWriter or RecordReader per thread; distinct
// objects may be used concurrently. Several writers on one file are not
// coordinated (records would interleave whole but unordered).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>

#include "core/status.h"

namespace nrmc {

inline constexpr char kRecordFileMagic[] = "NRMCREC1";  // 8 bytes on disk, no NUL
inline constexpr uint32_t kRecordFileVersion = 1;
// Longest payload accepted by the writer and believed by the reader; a larger
// length field is corruption, not a record (and must not drive an allocation).
inline constexpr uint32_t kMaxRecordBytes = uint32_t{1} << 30;  // 1 GiB
inline constexpr size_t kMaxFormatNameBytes = 255;
inline constexpr size_t kRecordHeaderBytes = 8;  // length + CRC in front of each payload

enum class CreateMode {
  kTruncate,   // O_CREAT | O_TRUNC: replace whatever is there
  kExclusive,  // O_CREAT | O_EXCL: fail if the path exists
};

class RecordWriter {
 public:
  // Creates `path` and writes the file header for `format`. Errors: empty or
  // over-long format name, the file exists (kExclusive), I/O; each names the path.
  static Result<RecordWriter> Create(const std::string& path, std::string_view format,
                                     CreateMode mode = CreateMode::kTruncate);
  // Opens an existing record file of `format` for appending. Reads it through
  // first: a torn last record (a killed writer) is cut off so new records
  // follow the last whole one (see truncated_bytes()); a corrupt file is an error.
  static Result<RecordWriter> OpenForAppend(const std::string& path, std::string_view format);

  RecordWriter(RecordWriter&& other) noexcept;
  RecordWriter& operator=(RecordWriter&& other) noexcept;
  RecordWriter(const RecordWriter&) = delete;
  RecordWriter& operator=(const RecordWriter&) = delete;
  ~RecordWriter();  // closes without syncing; errors are lost (call Close to see them)

  // Appends one record with a single write() (writev of framing + payload).
  // Errors: payload > kMaxRecordBytes, closed writer, I/O. After an I/O error
  // the partial record is cut off if possible and the writer refuses further appends.
  Status Append(std::string_view payload);
  // fsync: the records appended so far survive power loss. (There is no
  // user-space buffer, so there is nothing to flush before it.)
  Status Sync();
  // Closes the file (no sync). Further calls to Append fail; Close again is Ok.
  Status Close();

  const std::string& path() const { return path_; }
  // Bytes in the file after the last successful Append (the next record's offset).
  uint64_t size() const { return size_; }
  // Bytes of a torn tail removed by OpenForAppend (0 otherwise).
  uint64_t truncated_bytes() const { return truncated_bytes_; }

 private:
  RecordWriter(std::string path, int fd, uint64_t size) : path_(std::move(path)), fd_(fd), size_(size) {}
  std::string path_;
  int fd_ = -1;
  uint64_t size_ = 0;
  uint64_t truncated_bytes_ = 0;
  Status failed_;  // sticky: set when a write failed half-way
};

class RecordReader {
 public:
  // Opens `path` and checks its header. Errors naming the path: missing file
  // (NotFound), wrong magic, truncated or corrupt header, unsupported
  // version, a format other than `expected_format`.
  static Result<RecordReader> Open(const std::string& path, std::string_view expected_format);

  RecordReader(RecordReader&& other) noexcept;
  RecordReader& operator=(RecordReader&& other) noexcept;
  RecordReader(const RecordReader&) = delete;
  RecordReader& operator=(const RecordReader&) = delete;
  ~RecordReader();

  // Reads the next record into *payload: true with a record, false at the end
  // (clean, or a torn last record: see truncated()). Errors, naming path and
  // offset: CRC mismatch, length > kMaxRecordBytes, I/O. After false or an
  // error, further calls repeat that outcome.
  Result<bool> Next(std::string* payload);

  // Whether reading ended at an incomplete last record (a killed writer).
  bool truncated() const { return truncated_; }
  // "path: truncated record at offset N (M bytes of K)" when truncated(), else empty.
  const std::string& warning() const { return warning_; }
  // Offset just past the last whole record read (where a torn tail starts).
  uint64_t offset() const { return offset_; }
  const std::string& path() const { return path_; }
  const std::string& format() const { return format_; }

 private:
  RecordReader(std::string path, int fd) : path_(std::move(path)), fd_(fd) {}
  // Reads up to n bytes (fewer only at end of file) through the buffer.
  Result<size_t> ReadFull(char* dst, size_t n);
  Result<size_t> ReadInto(std::string* out, size_t n);  // appends, growing as data arrive
  Status ReadHeader(std::string_view expected_format);
  Result<bool> Truncated(uint64_t have, uint64_t want);

  std::string path_;
  int fd_ = -1;
  std::string format_;
  uint64_t offset_ = 0;
  bool done_ = false, truncated_ = false;
  Status failed_;
  std::string warning_;
  std::string buffer_;  // read-ahead
  size_t buffer_pos_ = 0;
};

}  // namespace nrmc
