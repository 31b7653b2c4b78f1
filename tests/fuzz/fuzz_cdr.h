// Serialized samples as a hostile participant sends them, through Cyclone's
// own receive path: a serdata made from the bytes with the topic's sertype
// (ddsi_serdata_from_ser_iov: encapsulation header, normalisation of byte
// order, bounds, lengths and enum ranges, the key), then the sample
// (ddsi_serdata_to_sample), which the project's checked conversion
// (runtime/messages.h) then takes; the sample is freed with dds_sample_free.
//
// The sertypes are Cyclone's, made by dds_create_topic: Debian's 0.10.2 has
// no public way to get one without a participant, so the harness creates one
// participant in a domain of its own that talks to nobody (no peers, no
// multicast, 127.0.0.1) and takes each topic's sertype from a sample written
// to and taken from its own reader. Its ports are the domain's fixed ones
// (ParticipantIndex auto), which no test's participant sends to: with
// ephemeral ports (ParticipantIndex none) a socket can land on a port of
// another test's domain and receive its traffic in Cyclone's receive threads
// (a heap-corruption CHECK in one of them was seen once while other tests
// ran, and did not come back when the inputs were replayed).
#pragma once

#include <dds/dds.h>
#include <dds/ddsi/ddsi_serdata.h>
#include <dds/ddsi/ddsi_sertype.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "runtime/topic_table.h"

namespace nrmc::fuzz {

// Above every test's domain (tests use 60..229; domain ids go to 230).
inline constexpr dds_domainid_t kFuzzDomain = 230;

inline const char* IsolatedDomainXml() {
  return "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface address=\"127.0.0.1\"/></Interfaces>"
         "<AllowMulticast>false</AllowMulticast></General>"
         "<Discovery><ParticipantIndex>auto</ParticipantIndex><Peers/></Discovery>"
         "<Tracing><Verbosity>none</Verbosity></Tracing></Domain></CycloneDDS>";
}

class CdrTypes {
 public:
  // The one instance (creates the participant on first use; aborts if it cannot).
  static const CdrTypes& Get() {
    static const CdrTypes* types = new CdrTypes();  // never destroyed: its sertypes live in the domain
    return *types;
  }
  // The sertype of table topic `i` (runtime::KnownTopics() order).
  const ddsi_sertype* type(size_t i) const { return types_[i]; }

 private:
  CdrTypes() {
    if (dds_create_domain(kFuzzDomain, IsolatedDomainXml()) < 0) Fail("dds_create_domain");
    const dds_entity_t participant = dds_create_participant(kFuzzDomain, nullptr, nullptr);
    if (participant < 0) Fail("dds_create_participant");
    for (const runtime::TopicInfo& t : runtime::KnownTopics()) {
      const dds_entity_t topic = dds_create_topic(participant, t.descriptor, t.name, nullptr, nullptr);
      const dds_entity_t reader = dds_create_reader(participant, topic, nullptr, nullptr);
      const dds_entity_t writer = dds_create_writer(participant, topic, nullptr, nullptr);
      if (topic < 0 || reader < 0 || writer < 0) Fail(t.name);
      void* sample = dds_alloc(t.descriptor->m_size);  // zeroed: a valid sample of every type
      const dds_return_t written = dds_write(writer, sample);
      dds_sample_free(sample, t.descriptor, DDS_FREE_ALL);
      ddsi_serdata* data = nullptr;
      dds_sample_info_t info;
      if (written < 0 || dds_takecdr(reader, &data, 1, &info, DDS_ANY_STATE) != 1) Fail(t.name);
      types_.push_back(ddsi_sertype_ref(data->type));
      ddsi_serdata_unref(data);
    }
  }
  [[noreturn]] static void Fail(const char* what) {
    std::fprintf(stderr, "fuzz: cannot make the sertypes (%s)\n", what);
    std::abort();
  }
  std::vector<const ddsi_sertype*> types_;
};

// A sample of `descriptor`'s type received as `cdr` (encapsulation header +
// payload), or null when Cyclone refuses the bytes. Owns the sample.
class ReceivedSample {
 public:
  ReceivedSample(const ddsi_sertype* type, const dds_topic_descriptor_t* descriptor, std::string_view cdr)
      : descriptor_(descriptor) {
    // from_ser_iov reads the 4-byte encapsulation header without checking
    // the length (Cyclone's precondition): shorter inputs are not fed.
    if (cdr.size() < 4) return;
    // Nor XCDR2 (representation ids 0x0006..0x000b): Cyclone 0.10.2 checks an
    // XCDR2 sequence or array of 8-byte values against half its length, then
    // byte-swaps and reads all of it, past its buffer (found here; the
    // project's own decoder refuses XCDR2, runtime/raw_topic.h). Inside the
    // uninstrumented library that corrupts the heap and fails the fuzzer at
    // random later; it is Cyclone's to fix, so the harness does not feed it.
    const unsigned id = (unsigned{static_cast<unsigned char>(cdr[0])} << 8) | static_cast<unsigned char>(cdr[1]);
    if (id >= 0x0006 && id <= 0x000b) return;
    ddsrt_iovec_t iov;
    iov.iov_base = const_cast<char*>(cdr.data());
    iov.iov_len = cdr.size();
    ddsi_serdata* data = ddsi_serdata_from_ser_iov(type, SDK_DATA, 1, &iov, cdr.size());
    if (data == nullptr) return;
    sample_ = dds_alloc(descriptor->m_size);
    if (!ddsi_serdata_to_sample(data, sample_, nullptr, nullptr)) {
      dds_sample_free(sample_, descriptor_, DDS_FREE_ALL);
      sample_ = nullptr;
    }
    ddsi_serdata_unref(data);
  }
  ~ReceivedSample() {
    if (sample_ != nullptr) dds_sample_free(sample_, descriptor_, DDS_FREE_ALL);
  }
  ReceivedSample(const ReceivedSample&) = delete;
  ReceivedSample& operator=(const ReceivedSample&) = delete;

  template <typename T>
  const T* as() const { return static_cast<const T*>(sample_); }

 private:
  const dds_topic_descriptor_t* descriptor_;
  void* sample_ = nullptr;
};

}  // namespace nrmc::fuzz
