// Every topic's samples as a hostile participant can send them (fuzz_cdr.h:
// Cyclone's deserializer with the topic's sertype), then the project's
// checked conversion the receiving nodes apply (runtime/messages.h). The
// first byte picks the topic (runtime::KnownTopics(), modulo their number);
// the rest is the serialized sample (encapsulation header + payload).
// Topics whose receivers check inline (twist, image size, update reply,
// status) get Cyclone's checks and the conversions they share.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string_view>

#include "fuzz_cdr.h"
#include "runtime/messages.h"
#include "runtime/raw_topic.h"
#include "runtime/topic_table.h"

namespace {

namespace rt = nrmc::runtime;
namespace topics = nrmc::runtime::topics;

void Check(std::string_view topic, const nrmc::fuzz::ReceivedSample& s) {
  if (topic == topics::kImage) {
    (void)rt::FromMsg(*s.as<nrmc_camera_Image>());  // feature-tracker
  } else if (topic == topics::kCameraState) {
    (void)rt::FromMsg(*s.as<nrmc_common_CameraState>(), -1);
  } else if (topic == topics::kGroundTruth) {
    const auto& g = *s.as<nrmc_camera_GroundTruth>();  // servo-controller (oracle)
    (void)rt::FeedforwardFromMsg(g.oracle_feedforward, g.oracle_lead, -1, "oracle_feedforward");
    (void)rt::FeedforwardFromMsg(g.oracle_feedforward, g.oracle_lead, 8, "oracle_feedforward");
    (void)rt::FromSequence(g.reference_px, -1, "reference_px");
  } else if (topic == topics::kObjectModel) {
    (void)rt::FromSequence(s.as<nrmc_camera_ObjectModel>()->points_w, -1, "points_w");  // feature-tracker
  } else if (topic == topics::kFeatures || topic == topics::kDesiredFeatures) {
    (void)rt::FromMsg(*s.as<nrmc_vision_Features>(), 0);  // learner, predictor, servo: the first frame sets N
    (void)rt::FromMsg(*s.as<nrmc_vision_Features>(), 4);  // ... then N is known
  } else if (topic == topics::kModel) {
    (void)rt::FromModelMsg(*s.as<nrmc_model_AppearanceModel>());  // predictor, camera-sim
  } else if (topic == topics::kUpdateRequest) {
    (void)rt::FromMsg(*s.as<nrmc_model_UpdateRequest>());  // manifold-learner (update_request_fuzz: the update)
  } else if (topic == topics::kPrediction) {
    const auto& p = *s.as<nrmc_control_Prediction>();  // servo-controller, camera-sim (judge)
    (void)rt::FeedforwardFromMsg(p.feedforward, p.object_lead, -1, "prediction feedforward");
    (void)rt::FeedforwardFromMsg(p.feedforward, p.object_lead, 8, "prediction feedforward");
    (void)rt::FromSequence(p.predicted_reference, 8, "predicted_reference");
  } else if (topic == topics::kTwist) {
    (void)rt::TwistModeName(s.as<nrmc_control_Twist>()->mode);  // camera-sim
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const auto& table = rt::KnownTopics();
  const size_t i = data[0] % table.size();
  const std::string_view cdr(reinterpret_cast<const char*>(data) + 1, size - 1);
  const nrmc::fuzz::ReceivedSample sample(nrmc::fuzz::CdrTypes::Get().type(i), table[i].descriptor, cdr);
  if (sample.as<void>() != nullptr) Check(table[i].name, sample);
  (void)rt::DecodeCdr(table[i].descriptor, cdr);  // nrmc-replay's check of a recorded sample
  return 0;
}
