#include "recorder/recording.h"

#include <utility>

namespace nrmc::recorder {

Result<RecordingWriter> RecordingWriter::Create(const std::string& path, recording::Header header) {
  header.set_format_version(kRecordingFormatVersion);
  NRMC_ASSIGN_OR_RETURN(RecordWriter w, RecordWriter::Create(path, kRecordingFormat, CreateMode::kTruncate));
  recording::Record record;
  *record.mutable_header() = header;
  std::string bytes;
  if (!record.SerializeToString(&bytes)) return Status::Internal(path + ": cannot serialize the recording header");
  NRMC_RETURN_IF_ERROR(w.Append(bytes));
  return RecordingWriter(std::move(w), std::move(header));
}

Status RecordingWriter::Append(const recording::Sample& sample) {
  if (sample.topic() >= static_cast<uint32_t>(header_.topics_size()))
    return Status::InvalidArgument(path() + ": sample of topic index " + std::to_string(sample.topic()) + ", the header has " +
                                   std::to_string(header_.topics_size()) + " topics");
  recording::Record record;
  *record.mutable_sample() = sample;
  buffer_.clear();
  if (!record.SerializeToString(&buffer_)) return Status::Internal(path() + ": cannot serialize a sample record");
  NRMC_RETURN_IF_ERROR(writer_.Append(buffer_));
  ++samples_;
  return Status::Ok();
}

Status RecordingWriter::Close(const recording::Trailer& trailer) {
  recording::Record record;
  *record.mutable_trailer() = trailer;
  buffer_.clear();
  if (!record.SerializeToString(&buffer_)) return Status::Internal(path() + ": cannot serialize the trailer");
  Status appended = writer_.Append(buffer_);
  Status closed = writer_.Close();
  NRMC_RETURN_IF_ERROR(appended);
  return closed;
}

Result<RecordingReader> RecordingReader::Open(const std::string& path) {
  NRMC_ASSIGN_OR_RETURN(RecordReader r, RecordReader::Open(path, kRecordingFormat));
  const uint64_t at = r.offset();
  std::string payload;
  NRMC_ASSIGN_OR_RETURN(bool got, r.Next(&payload));
  if (!got)
    return Status::InvalidArgument(path + ": no recording header" +
                                   (r.truncated() ? " (" + r.warning() + ")" : std::string(" (empty recording)")));
  recording::Record record;
  if (!record.ParseFromString(payload) || !record.has_header())
    return Status::InvalidArgument(path + ": the record at offset " + std::to_string(at) + " is not a recording header");
  const recording::Header& h = record.header();
  if (h.format_version() != kRecordingFormatVersion)
    return Status::InvalidArgument(path + ": unsupported recording format version " + std::to_string(h.format_version()) +
                                   " (this reader knows " + std::to_string(kRecordingFormatVersion) + ")");
  for (int i = 0; i < h.topics_size(); ++i)
    if (h.topics(i).name().empty() || h.topics(i).type_name().empty())
      return Status::InvalidArgument(path + ": header topic #" + std::to_string(i) + " has no name or type");
  return RecordingReader(std::move(r), h);
}

Result<bool> RecordingReader::Next(recording::Sample* sample, uint64_t* offset) {
  if (!failed_.ok()) return failed_;
  if (done_) return false;
  const auto fail = [&](Status st) -> Result<bool> {
    failed_ = std::move(st);
    return failed_;
  };
  const uint64_t at = reader_.offset();
  auto got = reader_.Next(&payload_);
  if (!got.ok()) return fail(got.status());
  if (!*got) {
    done_ = true;
    return false;
  }
  const std::string where = path() + ": record at offset " + std::to_string(at);
  recording::Record record;
  if (!record.ParseFromString(payload_)) return fail(Status::InvalidArgument(where + " is not a recording record"));
  switch (record.kind_case()) {
    case recording::Record::kSample:
      if (record.sample().topic() >= static_cast<uint32_t>(header_.topics_size()))
        return fail(Status::InvalidArgument(where + " names topic index " + std::to_string(record.sample().topic()) +
                                            "; the header has " + std::to_string(header_.topics_size()) + " topics"));
      *sample = std::move(*record.mutable_sample());
      if (offset != nullptr) *offset = at;
      return true;
    case recording::Record::kTrailer: {
      trailer_ = std::move(*record.mutable_trailer());
      // Nothing may follow the trailer: read on to check (a torn tail still warns).
      std::string rest;
      auto more = reader_.Next(&rest);
      if (!more.ok()) return fail(more.status());
      if (*more) return fail(Status::InvalidArgument(path() + ": a record follows the trailer at offset " + std::to_string(at)));
      done_ = true;
      return false;
    }
    case recording::Record::kHeader:
      return fail(Status::InvalidArgument(where + " is a second header"));
    case recording::Record::KIND_NOT_SET:
      break;
  }
  return fail(Status::InvalidArgument(where + " holds neither a sample nor a trailer"));
}

}  // namespace nrmc::recorder
