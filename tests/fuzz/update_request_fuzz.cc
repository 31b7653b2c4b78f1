// Update requests (nrmc/model/update_request) as a hostile participant can
// send them to the manifold-learner, through the learner's whole handling
// (manifold_learner_node.cc, HandleUpdate): Cyclone's deserializer
// (fuzz_cdr.h), the stage's cheap checks, the checked conversion
// (runtime::FromMsg), the update of a learned model (LearnerStage::Update),
// and the commit's checks: the new version as the store saves it (the
// model store's field checks, FromProto) and as the model topic carries it
// (runtime::FromModelMsg). Input: the serialized request (encapsulation
// header + payload).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz_cdr.h"
#include "fuzz_learner.h"
#include "model_store.pb.h"
#include "runtime/messages.h"
#include "runtime/topic_table.h"
#include "storage/model_store.h"

namespace {

size_t UpdateRequestTopic() {
  const auto& table = nrmc::runtime::KnownTopics();
  for (size_t i = 0; i < table.size(); ++i)
    if (std::string_view(table[i].name) == nrmc::runtime::topics::kUpdateRequest) return i;
  std::abort();
}

// The node's StoreAndPublish, without the disk and the writer.
nrmc::Status Commit(const nrmc::ModelVersion& v, double dt) {
  NRMC_RETURN_IF_ERROR(nrmc::FromProto(nrmc::ToProto(nrmc::fuzz::Stored(v, dt)), "update").status());
  const nrmc::runtime::ModelMsg msg(v.model, v.version, v.learned_frames, dt, v.reference_pose);
  (void)nrmc::runtime::FromModelMsg(msg.msg());
  return nrmc::Status::Ok();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const nrmc::fuzz::LearnedRun learned = nrmc::fuzz::Learn();
  static const size_t topic = UpdateRequestTopic();
  const nrmc::fuzz::ReceivedSample sample(nrmc::fuzz::CdrTypes::Get().type(topic),
                                          nrmc::runtime::KnownTopics()[topic].descriptor,
                                          {reinterpret_cast<const char*>(data), size});
  const auto* req = sample.as<nrmc_model_UpdateRequest>();
  if (req == nullptr) return 0;
  nrmc::LearnerStage stage = *learned.stage;  // every input starts from version 1
  if (!stage.CheckUpdate(req->dim, req->times._length).ok()) return 0;
  auto frames = nrmc::runtime::FromMsg(*req);
  if (!frames.ok()) return 0;
  const nrmc::UpdateBatch batch{.base_version = frames->base_version,
                                .appearances = std::move(frames->appearances),
                                .times = std::move(frames->times),
                                .error_px = frames->error_px,
                                .who = "fuzz"};
  const double dt = 1.0 / learned.sim.frame_rate_hz;
  (void)stage.Update(batch, [dt](const nrmc::ModelVersion& v) { return Commit(v, dt); });
  return 0;
}
