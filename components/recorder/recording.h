// Recording files of DDS samples (idl/recording.proto) on top of the framed
// record files of storage/record_io.h (format "nrmc.recording"): a Header
// record, one Sample record per received sample, a Trailer when the recorder
// closed cleanly.
//
// Crash behaviour is record_io's: every record is one write() with no
// user-space buffer, so a recorder killed at any moment loses at most the
// record it was writing; the reader reports such a torn tail as a warning
// (truncated(), warning() names the file and offset) and reads everything
// before it. A damaged record inside the file (CRC mismatch, a record that
// is not a recording record, a sample naming no topic of the header) is an
// error naming the file and offset.
// Thread-compatible (one object per thread).
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "core/status.h"
#include "recording.pb.h"
#include "storage/record_io.h"

namespace nrmc::recorder {

inline constexpr char kRecordingFormat[] = "nrmc.recording";  // record_io format name
inline constexpr uint32_t kRecordingFormatVersion = 1;        // Header.format_version

class RecordingWriter {
 public:
  // Creates (replaces) `path` and writes `header` (format_version is set here).
  // Errors: I/O, naming the path.
  static Result<RecordingWriter> Create(const std::string& path, recording::Header header);
  // Appends one sample record with a single write(). Errors: I/O, a sample
  // whose topic index is not in the header.
  Status Append(const recording::Sample& sample);
  // Appends the trailer and closes the file. Further Appends fail.
  Status Close(const recording::Trailer& trailer);

  const std::string& path() const { return writer_.path(); }
  const recording::Header& header() const { return header_; }
  uint64_t samples() const { return samples_; }
  uint64_t file_bytes() const { return writer_.size(); }

 private:
  RecordingWriter(RecordWriter w, recording::Header h) : writer_(std::move(w)), header_(std::move(h)) {}
  RecordWriter writer_;
  recording::Header header_;
  std::string buffer_;  // the serialized record (reused)
  uint64_t samples_ = 0;
};

class RecordingReader {
 public:
  // Opens `path` and reads its header record. Errors naming the path: not a
  // record file or not a recording (record_io), no header record, an
  // unsupported format_version, a header without topics' names or types.
  static Result<RecordingReader> Open(const std::string& path);

  // The next sample: true with *sample (and the record's file offset in
  // *offset if not null); false at the end (after the trailer, at a clean
  // end of file, or at a torn last record: see truncated()). Errors, naming
  // the path and the record's offset: CRC mismatch and other damage (see the
  // file comment). After false or an error, further calls repeat it.
  Result<bool> Next(recording::Sample* sample, uint64_t* offset = nullptr);

  const recording::Header& header() const { return header_; }
  // The trailer, once Next has returned false after reading it.
  const std::optional<recording::Trailer>& trailer() const { return trailer_; }
  // Whether reading ended at a torn last record (a killed recorder).
  bool truncated() const { return reader_.truncated(); }
  // "PATH: truncated record at offset N (M bytes of K)" when truncated().
  const std::string& warning() const { return reader_.warning(); }
  const std::string& path() const { return reader_.path(); }

 private:
  RecordingReader(RecordReader r, recording::Header h) : reader_(std::move(r)), header_(std::move(h)) {}
  RecordReader reader_;
  recording::Header header_;
  std::optional<recording::Trailer> trailer_;
  std::string payload_;
  Status failed_;
  bool done_ = false;
};

}  // namespace nrmc::recorder
