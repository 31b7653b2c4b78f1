// Serialized samples of the project's topics, for tools that do not know
// (or care about) the types: nrmc-record takes them as CDR bytes, nrmc-replay
// writes them back.
//
// The topics, their IDL types and QoS are runtime/topic_table.h's.
//
// Bytes are "raw" as on the wire: the 4-byte encapsulation header (XCDR
// representation id, options) followed by the payload, exactly what
// ddsi_serdata_to_ser gives for a received sample. RawReader takes such bytes
// with dds_takecdr. RawWriter writes them without knowing the C type: Debian's
// Cyclone 0.10.2 has no public way to get a writer's sertype (so no
// dds_writecdr of a serdata built from the bytes), so the bytes are checked
// and byte-swapped by dds_stream_normalize_data (bounds, lengths, enum
// ranges: malformed bytes are an error, never a crash), decoded into a sample
// with the descriptor's ops and written with dds_write. Cyclone serializes
// that sample again into the same bytes (tests/runtime/raw_topic_test.cc
// checks it for every type). Not thread-safe per object.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include <dds/dds.h>

#include "core/status.h"
#include "runtime/endpoint.h"
#include "runtime/entity.h"
#include "runtime/participant.h"
#include "runtime/qos.h"
#include "runtime/topic_table.h"

namespace nrmc::runtime {

// The QoS of a reader that receives everything a writer with `writer`'s
// port sends and loses nothing a tool must see: the writer's reliability
// (a reliable reader would not match a best-effort writer), its durability
// (transient-local only where the writer offers it, else no match), and
// keep-all history (the recorder never drops a sample it received). Deadline
// and liveliness stay at the defaults, which match any writer.
Qos RecorderReaderQos(const Port& writer);
// "reliable, keep-all, transient-local" for RecorderReaderQos(writer).
std::string DescribeRecorderReaderQos(const Port& writer);

// How a received sample relates to its instance.
enum class SampleKind {
  kData,          // valid data
  kDisposed,      // dispose (key only)
  kUnregistered,  // unregister / no writers (key only)
};

// A sample taken as bytes, with its sample info.
struct RawSample {
  std::string cdr;  // encapsulation header + payload (key only unless kind == kData)
  SampleKind kind = SampleKind::kData;
  int64_t source_timestamp_ns = 0;  // the writer's dds_time() when it wrote
  uint64_t publication_handle = 0;  // the writer, as this reader knows it
  bool has_writer_guid = false;
  std::array<uint8_t, 16> writer_guid{};  // the writer's GUID (network-wide), when still known
  int64_t received_mono_ns = 0;           // CLOCK_MONOTONIC when taken
  int64_t received_wall_ns = 0;           // dds_time() when taken
};

class RawReader {
 public:
  RawReader() = default;
  // A reader of `topic` with `qos` (e.g. RecorderReaderQos(topic.lockstep)).
  // Errors: a failing dds_* call, naming the topic.
  static Result<RawReader> Create(const Participant& p, const TopicInfo& topic, const dds_qos_t* qos);
  // Takes every available sample (valid or not) and appends it to *out, in
  // reception order. Returns the number taken. Errors: dds_takecdr failed.
  Result<int> Take(std::vector<RawSample>* out);
  // Writers currently matched.
  int Matched() const;
  // Writers seen whose QoS did not match this reader's (e.g. best-effort
  // writer, reliable reader): they are not recorded; a tool warns about them.
  uint32_t IncompatibleWriters() const;
  dds_entity_t get() const { return reader_.get(); }
  const TopicInfo& topic() const { return *topic_; }

 private:
  RawReader(const TopicInfo* t, Entity topic, Entity reader)
      : topic_(t), topic_entity_(std::move(topic)), reader_(std::move(reader)) {}
  bool WriterGuid(uint64_t handle, std::array<uint8_t, 16>* guid);
  const TopicInfo* topic_ = nullptr;
  Entity topic_entity_, reader_;
  std::map<uint64_t, std::array<uint8_t, 16>> guids_;  // publication handle -> GUID (a writer may be gone later)
};

class RawWriter {
 public:
  RawWriter() = default;
  // How the writer's history is kept.
  enum class History {
    kPort,     // as the port says (keep-last depth): the graph's writers
    kKeepAll,  // keep every sample until all readers acknowledged it: dds_write
               // blocks (up to the port's max blocking time, 1 s) while a reliable
               // reader lags, so nothing is dropped on the writer's side. History
               // is not a matching policy: the same readers match.
  };
  // A writer of `topic` with the QoS of `port` (normally topic.lockstep or
  // the port a recording names), speaking for `as_component` (its user_data
  // identity, runtime/writer_identity.h; empty: the participant's name).
  // Errors: a failing dds_* call, naming the topic.
  static Result<RawWriter> Create(const Participant& p, const TopicInfo& topic, const Port& port,
                                  History history = History::kPort, const std::string& as_component = "");
  // Writes one serialized sample. Errors: InvalidArgument when the bytes are
  // not a sample of this topic's type (reason given: header, bounds, ...;
  // nothing is written), FailedPrecondition when a keep-all writer stayed
  // blocked for its max blocking time (a reader lags; the sample was not
  // written, try again), Internal when dds_write fails otherwise.
  Status Write(std::string_view cdr);
  // Waits until every matched reliable reader acknowledged everything written
  // (dds_wait_for_acks). Error: timeout, naming the topic.
  Status WaitForAcks(double timeout_s);
  // Readers currently matched.
  int Matched() const;
  bool reliable() const { return reliable_; }
  // The keep-last depth (0: keep-all): writing more than this many samples
  // before the readers acknowledge them drops the oldest from the history.
  int depth() const { return depth_; }
  dds_entity_t get() const { return writer_.get(); }
  const TopicInfo& topic() const { return *topic_; }

 private:
  RawWriter(const TopicInfo* t, Entity topic, Entity writer, bool reliable, int depth)
      : topic_(t), topic_entity_(std::move(topic)), writer_(std::move(writer)), reliable_(reliable), depth_(depth) {}
  const TopicInfo* topic_ = nullptr;
  Entity topic_entity_, writer_;
  bool reliable_ = true;
  int depth_ = 1;
};

// Owns a sample of a descriptor's C type (allocated and freed with the
// descriptor: dds_sample_free frees the sequences and strings too).
class DecodedSample {
 public:
  explicit DecodedSample(const dds_topic_descriptor_t* descriptor);
  ~DecodedSample();
  DecodedSample(DecodedSample&& o) noexcept;
  DecodedSample& operator=(DecodedSample&&) = delete;
  DecodedSample(const DecodedSample&) = delete;
  DecodedSample& operator=(const DecodedSample&) = delete;
  void* get() const { return sample_; }
  template <typename T>
  T* as() const { return static_cast<T*>(sample_); }
  const dds_topic_descriptor_t* descriptor() const { return descriptor_; }

 private:
  const dds_topic_descriptor_t* descriptor_;
  void* sample_;
};

// Checks serialized bytes (header + payload, any byte order, XCDR1 as Cyclone
// writes these types) and decodes them into a sample of `descriptor`'s type.
// Errors (InvalidArgument): too short, unknown representation, XCDR2 (Cyclone
// 0.10.2 mis-checks its sequences of 8-byte values), bytes that do not hold a
// valid sample.
Result<DecodedSample> DecodeCdr(const dds_topic_descriptor_t* descriptor, std::string_view cdr);
enum class CdrByteOrder { kNative, kBig, kLittle };
// Serializes a sample as Cyclone writes it (XCDR1, 4-byte encapsulation
// header, payload padded to 4 bytes), by default in this host's byte order
// as Cyclone does; kBig/kLittle for tools and tests of the other order.
std::string EncodeCdr(const dds_topic_descriptor_t* descriptor, const void* sample,
                      CdrByteOrder order = CdrByteOrder::kNative);

}  // namespace nrmc::runtime
