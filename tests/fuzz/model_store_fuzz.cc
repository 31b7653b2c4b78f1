// Model-store files (storage/model_store.h) as a restarted manifold-learner
// reads them: the framing (storage/record_io.h), the one record, the
// PersistedModel protobuf and every field check (FromProto); an accepted
// model must be one Save takes and the receivers of the model topic accept.
// Input: fuzz_input.h's mode byte, then the file's bytes or its records'
// payloads.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

#include "fuzz_input.h"
#include "model_store.pb.h"
#include "runtime/messages.h"
#include "storage/model_store.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static nrmc::fuzz::InputFile file;
  static const bool quiet = (nrmc::fuzz::QuietProtobuf(), true);
  (void)quiet;
  const std::string& path = nrmc::fuzz::WriteRecordInput(&file, nrmc::kModelFileFormat, data, size);
  auto model = nrmc::ReadModelFile(path, std::nullopt);
  if (!model.ok()) return 0;
  // Loading and saving check the same: what loads converts back and loads again.
  if (!nrmc::FromProto(nrmc::ToProto(*model), "again").ok()) __builtin_trap();
  // The learner publishes what it restored.
  const nrmc::runtime::ModelMsg msg(model->model, model->version, model->learned_frames, model->dt,
                                    model->reference_pose);
  (void)nrmc::runtime::FromModelMsg(msg.msg());
  return 0;
}
