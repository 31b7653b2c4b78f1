// Recordings (recorder/recording.h on storage/record_io.h) as nrmc-replay and
// `nrmc-record inspect` read them: the header, every record to the end (a
// torn tail, a corrupt record), the summary and its report, and each valid
// sample of a known topic decoded as RawWriter::Write does before writing it
// (runtime::DecodeCdr). Input: fuzz_input.h's mode byte, then the file's
// bytes or its records' payloads.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_input.h"
#include "recorder/inspect.h"
#include "recorder/recording.h"
#include "runtime/raw_topic.h"
#include "runtime/topic_table.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static nrmc::fuzz::InputFile file;
  static const bool quiet = (nrmc::fuzz::QuietProtobuf(), true);
  (void)quiet;
  const std::string& path = nrmc::fuzz::WriteRecordInput(&file, nrmc::recorder::kRecordingFormat, data, size);
  auto summary = nrmc::recorder::Summarize(path);
  if (summary.ok()) (void)nrmc::recorder::FormatSummary(*summary);
  auto reader = nrmc::recorder::RecordingReader::Open(path);
  if (!reader.ok()) return 0;
  nrmc::recording::Sample sample;
  for (int n = 0; n < 10000; ++n) {
    auto more = reader->Next(&sample);
    if (!more.ok() || !*more) break;
    if (sample.state() != nrmc::recording::VALID) continue;
    const auto& topic = reader->header().topics(static_cast<int>(sample.topic()));
    const nrmc::runtime::TopicInfo* known = nrmc::runtime::FindTopic(topic.name());
    if (known == nullptr || topic.type_name() != known->type_name()) continue;
    (void)nrmc::runtime::DecodeCdr(known->descriptor, sample.cdr());
  }
  (void)reader->truncated();
  (void)reader->warning();
  return 0;
}
