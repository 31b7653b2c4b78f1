// Typed writers and readers over the idlc-generated C types.
//
// A type becomes usable by NRMC_DDS_TYPE(T) (runtime/types.h registers the
// project's types). Writer<T>/Reader<T> own their topic and endpoint; reads
// use loans (no copy) and hand the caller only valid samples. A port is a
// topic name plus a QoS profile, declared once per node (see each node's
// ports) so both ends name the same thing. Every writer carries its
// identity in user_data; a reader given a WriterAdmission (MakeReader) hands
// on only its admitted writers' samples (runtime/writer_identity.h). Not
// thread-safe per object.
#pragma once

#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <utility>

#include <dds/dds.h>
#include <dds/ddsc/dds_loan_api.h>

#include "core/status.h"
#include "runtime/dds_error.h"
#include "runtime/entity.h"
#include "runtime/participant.h"
#include "runtime/qos.h"
#include "runtime/writer_identity.h"

namespace nrmc::runtime {

template <typename T>
struct TypeSupport;  // specialised by NRMC_DDS_TYPE

#define NRMC_DDS_TYPE(T)                                                            \
  template <>                                                                       \
  struct nrmc::runtime::TypeSupport<T> {                                            \
    static const dds_topic_descriptor_t* descriptor() { return &T##_desc; }         \
  }

// One end of a topic as a node declares it.
struct Port {
  const char* topic;
  QosProfile qos;
  QosParams params = {};
};

// Whether `topic` may travel over shared memory: the topic table's image
// only (runtime/topic_table.cc); every other endpoint is kept off it
// (KeepOffSharedMemory; docs/design.md, "Shared memory").
bool SharedMemoryTopic(std::string_view topic);

namespace internal {
// The QoS an endpoint of `topic` is created with: `qos`, kept off shared
// memory unless the topic may use it.
inline Qos EndpointQos(const dds_qos_t* qos, std::string_view topic) {
  Qos q(dds_create_qos());
  if (qos != nullptr) dds_copy_qos(q.get(), qos);
  if (!SharedMemoryTopic(topic)) KeepOffSharedMemory(q.get());
  return q;
}
template <typename T>
Result<Entity> MakeTopic(const Participant& p, const std::string& name) {
  const dds_entity_t t = dds_create_topic(p.get(), TypeSupport<T>::descriptor(), name.c_str(), nullptr, nullptr);
  if (t < 0) return DdsCheck(t, ("dds_create_topic(" + name + ")").c_str());
  return Entity(t);
}
}  // namespace internal

template <typename T>
class Writer {
 public:
  Writer() = default;
  // The writer speaks for `as_component` (its user_data identity; empty: the
  // participant's name, which is the component's in a node).
  static Result<Writer> Create(const Participant& p, const Port& port, const std::string& as_component = "") {
    NRMC_ASSIGN_OR_RETURN(Entity topic, internal::MakeTopic<T>(p, port.topic));
    Qos qos = MakeQos(port.qos, port.params);
    SetWriterIdentity(qos.get(), as_component.empty() ? p.name() : as_component);
    const dds_entity_t w =
        dds_create_writer(p.get(), topic.get(), internal::EndpointQos(qos.get(), port.topic).get(), nullptr);
    if (w < 0) return DdsCheck(w, (std::string("dds_create_writer(") + port.topic + ")").c_str());
    return Writer(std::move(topic), Entity(w), port.topic);
  }
  // A sample to fill and then Write (once): over shared memory a loan of an
  // iceoryx chunk (Cyclone writes it without a copy or serialisation; only a
  // fixed-size type has loans), else a buffer of this writer's, reused
  // (docs/design.md, "Shared memory"). Its contents are undefined: set every
  // field. Errors name the topic (no chunk left in the memory pool: a reader
  // that holds its samples, or a pool too small).
  Result<T*> Loan() {
    if (dds_is_loan_available(writer_.get())) {
      void* sample = nullptr;
      const dds_return_t rc = dds_loan_sample(writer_.get(), &sample);
      if (rc < 0) return DdsCheck(rc, ("dds_loan_sample(" + topic_name_ + ")").c_str());
      return static_cast<T*>(sample);
    }
    if (!own_) own_ = std::make_shared<T>();
    return own_.get();
  }
  // Gives back a Loan() that will not be written.
  void Release(T* sample) {
    if (sample == own_.get()) return;
    void* p = sample;
    (void)dds_return_loan(writer_.get(), &p, 1);
  }
  // Whether this writer publishes through shared memory (an iceoryx publisher).
  bool SharedMemory() const { return dds_is_shared_memory_available(writer_.get()); }
  // Publishes one sample (a Loan() hands its chunk over). Errors name the topic.
  Status Write(const T& sample) {
    const dds_return_t rc = dds_write(writer_.get(), &sample);
    return rc < 0 ? DdsCheck(rc, ("dds_write(" + topic_name_ + ")").c_str()) : Status::Ok();
  }
  // Readers currently matched.
  int Matched() const {
    dds_publication_matched_status_t s{};
    return dds_get_publication_matched_status(writer_.get(), &s) < 0 ? 0 : static_cast<int>(s.current_count);
  }
  dds_entity_t get() const { return writer_.get(); }
  const std::string& topic() const { return topic_name_; }

 private:
  Writer(Entity topic, Entity writer, std::string name)
      : topic_(std::move(topic)), writer_(std::move(writer)), topic_name_(std::move(name)) {}
  Entity topic_, writer_;
  std::string topic_name_;
  std::shared_ptr<T> own_;  // Loan()'s buffer without shared memory (shared: Writer is copied by value)
};

template <typename T>
class Reader {
 public:
  Reader() = default;
  static Result<Reader> Create(const Participant& p, const Port& port) {
    return Create(p, port.topic, MakeQos(port.qos, port.params));
  }
  // With a QoS of the caller's (the tools' readers, runtime/builtin.h's TapReader).
  static Result<Reader> Create(const Participant& p, const std::string& topic_name, const Qos& qos) {
    NRMC_ASSIGN_OR_RETURN(Entity topic, internal::MakeTopic<T>(p, topic_name));
    const dds_entity_t r =
        dds_create_reader(p.get(), topic.get(), internal::EndpointQos(qos.get(), topic_name).get(), nullptr);
    if (r < 0) return DdsCheck(r, ("dds_create_reader(" + topic_name + ")").c_str());
    Reader reader(std::move(topic), Entity(r), topic_name);
    dds_history_kind_t kind = DDS_HISTORY_KEEP_LAST;
    int32_t depth = 1;
    if (dds_qget_history(qos.get(), &kind, &depth) && kind == DDS_HISTORY_KEEP_LAST && depth > 0)
      reader.max_large_per_take_ = depth;
    return reader;
  }
  // From now on, only the samples of writers `admission` admits are handed on.
  void AdmitOnly(std::shared_ptr<WriterAdmission> admission) { admission_ = std::move(admission); }
  WriterAdmission* admission() const { return admission_.get(); }
  // Takes everything available and calls f(const T&, const dds_sample_info_t&)
  // for each valid sample of an admitted writer, in order. Returns their number.
  // Large samples (the image): at most the history's depth per call, so the
  // take ends even when samples come as fast as it takes them (the reader's
  // read condition wakes the loop again for the rest).
  template <typename F>
  Result<int> Take(F&& f) {
    if constexpr (sizeof(T) > kLargeSampleBytes) {
      return TakeIntoOwnSample(f);
    }
    constexpr int kBatch = 16;
    int valid = 0;
    for (;;) {
      void* samples[kBatch] = {nullptr};
      dds_sample_info_t infos[kBatch];
      const dds_return_t n = dds_take(reader_.get(), samples, infos, kBatch, kBatch);
      if (n < 0) return DdsCheck(n, ("dds_take(" + topic_name_ + ")").c_str());
      if (n == 0) break;
      for (int i = 0; i < n; ++i) {
        if (!infos[i].valid_data) continue;
        if (admission_ && !admission_->Admit(reader_.get(), infos[i])) continue;
        ++valid;
        f(*static_cast<const T*>(samples[i]), infos[i]);
      }
      dds_return_loan(reader_.get(), samples, n);
      if (n < kBatch) break;
    }
    return valid;
  }
  // Writers currently matched.
  int Matched() const {
    dds_subscription_matched_status_t s{};
    return dds_get_subscription_matched_status(reader_.get(), &s) < 0 ? 0 : static_cast<int>(s.current_count);
  }
  // Requested deadlines missed so far (deadline QoS).
  uint32_t DeadlinesMissed() const {
    dds_requested_deadline_missed_status_t s{};
    return dds_get_requested_deadline_missed_status(reader_.get(), &s) < 0 ? 0 : s.total_count;
  }
  dds_entity_t get() const { return reader_.get(); }
  const std::string& topic() const { return topic_name_; }

  // Samples larger than this (the camera image, ~315 kB) are taken one at a
  // time into a sample of the reader's own instead of Cyclone's loan:
  // Cyclone 0.10.2's dds_return_loan zeroes the reader's whole loan buffer
  // (batch size x sizeof(T)) on every return, 5 MB per take for the image in
  // batches of 16: ~0.2 ms of the tracker's 0.24 ms per frame (perf, 1 kHz).
  static constexpr size_t kLargeSampleBytes = 64 * 1024;

 private:
  Reader(Entity topic, Entity reader, std::string name)
      : topic_(std::move(topic)), reader_(std::move(reader)), topic_name_(std::move(name)) {}
  template <typename F>
  Result<int> TakeIntoOwnSample(F& f) {
    if (!own_) {
      // dds_alloc zeroes; freed with its contents (none for a fixed-size type).
      own_ = std::shared_ptr<T>(static_cast<T*>(dds_alloc(sizeof(T))),
                                [](T* s) { dds_sample_free(s, TypeSupport<T>::descriptor(), DDS_FREE_ALL); });
    }
    // Bounded: taking "until none is left" never returned when one take (a
    // 307 kB copy, the pages of a fresh shared-memory chunk) cost a frame
    // period: the tracker at 1 kHz took images for seconds, all stamped with
    // one time, and refused them as ahead of the clock (docs/design.md,
    // "Real-time scheduling").
    int valid = 0;
    for (int taken = 0; taken < max_large_per_take_; ++taken) {
      void* sample = own_.get();
      dds_sample_info_t info;
      const dds_return_t n = dds_take(reader_.get(), &sample, &info, 1, 1);
      if (n < 0) return DdsCheck(n, ("dds_take(" + topic_name_ + ")").c_str());
      if (n == 0) break;
      if (!info.valid_data) continue;
      if (admission_ && !admission_->Admit(reader_.get(), info)) continue;
      ++valid;
      f(*static_cast<const T*>(sample), info);
    }
    return valid;
  }
  Entity topic_, reader_;
  std::string topic_name_;
  std::shared_ptr<WriterAdmission> admission_;
  std::shared_ptr<T> own_;  // TakeIntoOwnSample's sample (shared: Reader is copied by value)
  int max_large_per_take_ = std::numeric_limits<int>::max();  // keep-last: its depth
};

}  // namespace nrmc::runtime
