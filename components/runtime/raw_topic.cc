#include "runtime/raw_topic.h"

#include <chrono>
#include <cstdio>
#include <cstring>

#include <dds/ddsi/ddsi_cdrstream.h>
#include <dds/ddsi/ddsi_serdata.h>

#include "config.pb.h"
#include "runtime/dds_error.h"
#include "runtime/status_reporter.h"
#include "runtime/types.h"

namespace nrmc::runtime {
namespace {

int64_t MonotonicNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

Result<Entity> MakeRawTopic(const Participant& p, const TopicInfo& t) {
  const dds_entity_t topic = dds_create_topic(p.get(), t.descriptor, t.name, nullptr, nullptr);
  if (topic < 0) return DdsCheck(topic, (std::string("dds_create_topic(") + t.name + ")").c_str());
  return Entity(topic);
}

constexpr bool kHostLittleEndian = DDSRT_ENDIAN == DDSRT_LITTLE_ENDIAN;

}  // namespace

Qos RecorderReaderQos(const Port& writer) {
  Qos q(dds_create_qos());
  dds_qset_reliability(q.get(), IsReliable(writer) ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT,
                       DDS_SECS(1));
  dds_qset_durability(q.get(), IsTransientLocal(writer) ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
  dds_qset_history(q.get(), DDS_HISTORY_KEEP_ALL, 0);
  return q;
}

std::string DescribeRecorderReaderQos(const Port& writer) {
  return std::string(IsReliable(writer) ? "reliable" : "best-effort") + ", keep-all" +
         (IsTransientLocal(writer) ? ", transient-local" : "");
}

// ------------------------------------------------------------------ RawReader

Result<RawReader> RawReader::Create(const Participant& p, const TopicInfo& topic, const dds_qos_t* qos) {
  NRMC_ASSIGN_OR_RETURN(Entity t, MakeRawTopic(p, topic));
  const dds_entity_t r = dds_create_reader(p.get(), t.get(), internal::EndpointQos(qos, topic.name).get(), nullptr);
  if (r < 0) return DdsCheck(r, (std::string("dds_create_reader(") + topic.name + ")").c_str());
  return RawReader(&topic, std::move(t), Entity(r));
}

bool RawReader::WriterGuid(uint64_t handle, std::array<uint8_t, 16>* guid) {
  if (auto it = guids_.find(handle); it != guids_.end()) {
    *guid = it->second;
    return true;
  }
  dds_builtintopic_endpoint_t* ep = dds_get_matched_publication_data(reader_.get(), handle);
  if (ep == nullptr) return false;  // the writer is gone already (unmatched)
  std::memcpy(guid->data(), ep->key.v, guid->size());
  dds_builtintopic_free_endpoint(ep);
  guids_[handle] = *guid;
  return true;
}

Result<int> RawReader::Take(std::vector<RawSample>* out) {
  constexpr uint32_t kBatch = 32;
  int taken = 0;
  for (;;) {
    ddsi_serdata* data[kBatch] = {nullptr};
    dds_sample_info_t infos[kBatch];
    const dds_return_t n = dds_takecdr(reader_.get(), data, kBatch, infos, DDS_ANY_STATE);
    if (n < 0) return DdsCheck(n, (std::string("dds_takecdr(") + topic_->name + ")").c_str());
    const int64_t mono = MonotonicNs(), wall = dds_time();
    for (int i = 0; i < n; ++i) {
      RawSample s;
      const uint32_t size = ddsi_serdata_size(data[i]);
      s.cdr.resize(size);
      ddsi_serdata_to_ser(data[i], 0, size, s.cdr.data());
      ddsi_serdata_unref(data[i]);
      const dds_sample_info_t& info = infos[i];
      s.kind = info.valid_data ? SampleKind::kData
               : info.instance_state == DDS_IST_NOT_ALIVE_DISPOSED ? SampleKind::kDisposed
                                                                   : SampleKind::kUnregistered;
      s.source_timestamp_ns = info.source_timestamp;
      s.publication_handle = info.publication_handle;
      s.has_writer_guid = WriterGuid(info.publication_handle, &s.writer_guid);
      s.received_mono_ns = mono;
      s.received_wall_ns = wall;
      out->push_back(std::move(s));
      ++taken;
    }
    if (n < static_cast<dds_return_t>(kBatch)) break;
  }
  return taken;
}

int RawReader::Matched() const {
  dds_subscription_matched_status_t s{};
  return dds_get_subscription_matched_status(reader_.get(), &s) < 0 ? 0 : static_cast<int>(s.current_count);
}

uint32_t RawReader::IncompatibleWriters() const {
  dds_requested_incompatible_qos_status_t s{};
  // Getting the status resets only its *_change fields, not the total.
  return dds_get_requested_incompatible_qos_status(reader_.get(), &s) < 0 ? 0 : s.total_count;
}

// ------------------------------------------------------------------ RawWriter

Result<RawWriter> RawWriter::Create(const Participant& p, const TopicInfo& topic, const Port& port,
                                    History history, const std::string& as_component) {
  NRMC_ASSIGN_OR_RETURN(Entity t, MakeRawTopic(p, topic));
  Qos qos = MakeQos(port.qos, port.params);
  SetWriterIdentity(qos.get(), as_component.empty() ? p.name() : as_component);
  if (history == History::kKeepAll) dds_qset_history(qos.get(), DDS_HISTORY_KEEP_ALL, 0);
  const dds_entity_t w = dds_create_writer(p.get(), t.get(), internal::EndpointQos(qos.get(), topic.name).get(), nullptr);
  if (w < 0) return DdsCheck(w, (std::string("dds_create_writer(") + topic.name + ")").c_str());
  const int depth = history == History::kKeepAll ? 0 : HistoryDepth(port.qos, port.params);
  return RawWriter(&topic, std::move(t), Entity(w), IsReliable(port), depth);
}

Status RawWriter::Write(std::string_view cdr) {
  auto sample = DecodeCdr(topic_->descriptor, cdr);
  if (!sample.ok()) return sample.status().WithContext(topic_->name);
  const dds_return_t rc = dds_write(writer_.get(), sample->get());
  if (rc == DDS_RETCODE_TIMEOUT)
    return Status::FailedPrecondition(std::string(topic_->name) +
                                      ": dds_write blocked for the max blocking time (a reader does not keep up)");
  return rc < 0 ? DdsCheck(rc, (std::string("dds_write(") + topic_->name + ")").c_str()) : Status::Ok();
}

Status RawWriter::WaitForAcks(double timeout_s) {
  const dds_return_t rc = dds_wait_for_acks(writer_.get(), static_cast<dds_duration_t>(timeout_s * 1e9));
  if (rc == DDS_RETCODE_TIMEOUT)
    return Status::FailedPrecondition(std::string(topic_->name) + ": the matched readers did not acknowledge within " +
                                      std::to_string(timeout_s) + " s");
  return DdsCheck(rc, (std::string("dds_wait_for_acks(") + topic_->name + ")").c_str());
}


int RawWriter::Matched() const {
  dds_publication_matched_status_t s{};
  return dds_get_publication_matched_status(writer_.get(), &s) < 0 ? 0 : static_cast<int>(s.current_count);
}

// -------------------------------------------------------------- DecodedSample

DecodedSample::DecodedSample(const dds_topic_descriptor_t* descriptor)
    : descriptor_(descriptor), sample_(dds_alloc(descriptor->m_size)) {}  // dds_alloc zeroes

DecodedSample::~DecodedSample() {
  if (sample_ != nullptr) dds_sample_free(sample_, descriptor_, DDS_FREE_ALL);
}

DecodedSample::DecodedSample(DecodedSample&& o) noexcept
    : descriptor_(o.descriptor_), sample_(std::exchange(o.sample_, nullptr)) {}

Result<DecodedSample> DecodeCdr(const dds_topic_descriptor_t* descriptor, std::string_view cdr) {
  const std::string type = descriptor->m_typename;
  if (cdr.size() < 4)
    return Status::InvalidArgument("serialized " + type + " of " + std::to_string(cdr.size()) +
                                   " bytes is shorter than its 4-byte encapsulation header");
  // Encapsulation header: representation id (big-endian u16), options (u16;
  // the low 2 bits count the padding Cyclone appends to reach a multiple of 4).
  const unsigned id = (unsigned{static_cast<unsigned char>(cdr[0])} << 8) | static_cast<unsigned char>(cdr[1]);
  const uint32_t xcdr = 1;
  switch (id) {
    case 0x0000: case 0x0001:  // CDR_BE, CDR_LE
    case 0x0002: case 0x0003:  // PL_CDR_BE, PL_CDR_LE
      break;
    case 0x0006: case 0x0007:  // CDR2_BE, CDR2_LE
    case 0x0008: case 0x0009:  // D_CDR2_BE, D_CDR2_LE
    case 0x000a: case 0x000b:  // PL_CDR2_BE, PL_CDR2_LE
      // Refused: Cyclone 0.10.2's normaliser checks an XCDR2 sequence or array
      // of 8-byte values against half its length, then byte-swaps and reads
      // all of it (past the buffer; found by tests/fuzz/cdr_fuzz). Cyclone
      // writes these types as XCDR1, so recordings hold XCDR1.
      return Status::InvalidArgument("serialized " + type +
                                     ": XCDR2 representation (only XCDR1, as Cyclone writes these types, is read)");
    default: {
      char hex[8];
      std::snprintf(hex, sizeof(hex), "0x%04x", id);
      return Status::InvalidArgument("serialized " + type + ": unknown representation id " + hex);
    }
  }
  const bool little = (id & 1) != 0;
  const size_t pad = static_cast<unsigned char>(cdr[3]) & 3u;
  const size_t payload = cdr.size() - 4;
  if (pad > payload || payload - pad > 0xffffffffu)
    return Status::InvalidArgument("serialized " + type + ": bad padding or size");
  const uint32_t size = static_cast<uint32_t>(payload - pad);
  // Normalising swaps in place and the stream reads assume alignment: an aligned copy.
  std::vector<uint64_t> buffer((size + 7) / 8 + 1, 0);
  char* data = reinterpret_cast<char*>(buffer.data());
  std::memcpy(data, cdr.data() + 4, size);
  uint32_t off = 0;
  if (dds_stream_normalize_data(data, &off, size, little != kHostLittleEndian, xcdr, descriptor->m_ops) == nullptr)
    return Status::InvalidArgument("serialized " + type + " (" + std::to_string(cdr.size()) +
                                   " bytes) does not hold a valid sample (a length, bound or enum value is out of range)");
  DecodedSample sample(descriptor);
  if (sample.get() == nullptr) return Status::Internal("dds_alloc(" + type + ") failed");
  dds_istream_t is;
  dds_istream_init(&is, size, data, xcdr);
  dds_stream_read(&is, static_cast<char*>(sample.get()), descriptor->m_ops);
  dds_istream_fini(&is);
  return sample;
}

std::string EncodeCdr(const dds_topic_descriptor_t* descriptor, const void* sample, CdrByteOrder order) {
  const bool big = order == CdrByteOrder::kBig || (order == CdrByteOrder::kNative && !kHostLittleEndian);
  // The BE and LE streams share dds_ostream_t as their first member.
  dds_ostreamBE_t be;
  dds_ostreamLE_t le;
  dds_ostream_t* os;
  if (big) {
    dds_ostreamBE_init(&be, 0, 1);
    dds_stream_writeBE(&be, static_cast<const char*>(sample), descriptor->m_ops);
    os = &be.x;
  } else {
    dds_ostreamLE_init(&le, 0, 1);
    dds_stream_writeLE(&le, static_cast<const char*>(sample), descriptor->m_ops);
    os = &le.x;
  }
  const uint32_t pad = (4 - os->m_index % 4) % 4;
  std::string out(4 + os->m_index + pad, '\0');
  out[1] = big ? 0x00 : 0x01;  // CDR_BE / CDR_LE
  out[3] = static_cast<char>(pad);
  if (os->m_index > 0) std::memcpy(out.data() + 4, os->m_buffer, os->m_index);
  if (big)
    dds_ostreamBE_fini(&be);
  else
    dds_ostreamLE_fini(&le);
  return out;
}

}  // namespace nrmc::runtime
