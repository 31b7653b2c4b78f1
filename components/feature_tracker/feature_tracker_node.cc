#include "feature_tracker/feature_tracker_node.h"

#include <string>
#include <utility>
#include <vector>

#include "config/config.h"
#include "core/stages/run_config.h"

namespace nrmc::feature_tracker {

namespace topics = runtime::topics;

runtime::NodeInfo FeatureTrackerNode::Info() {
  return {"feature-tracker",
          "Detects the object's blobs in each image and tracks them with stable ids (image -> features).",
          "FeatureTrackerConfig",
          {{"in", topics::kImage},
           {"in", topics::kObjectModel},
           {"out", topics::kFeatures},
           {"out", topics::kDesiredFeatures, "(the first cancelling frame = s_d)"},
           {"out", topics::kStatus}}};
}

FeatureTrackerNode::FeatureTrackerNode(const Config& config, const runtime::Participant& participant,
                                       TrackerStageOptions options)
    : Component(participant, "feature-tracker", runtime::RunQosOf(config.run())), stage_(std::move(options)) {}

Result<std::unique_ptr<FeatureTrackerNode>> FeatureTrackerNode::Create(const Config& config,
                                                                       const runtime::Participant& participant) {
  // The stage's options through the mapping the in-process driver uses (docs/design.md, "Stages").
  NRMC_ASSIGN_OR_RETURN(SimulationConfig sim, config::ToSimulationConfig(config));
  return Make<FeatureTrackerNode>(config, participant, TrackerOptionsFor(sim));
}

Status FeatureTrackerNode::Init() {
  SaySkippedAtEnd("images", &image_order_);
  NRMC_RETURN_IF_ERROR(Out(&features_w_, topics::kFeatures));
  NRMC_RETURN_IF_ERROR(Out(&desired_w_, topics::kDesiredFeatures));
  NRMC_RETURN_IF_ERROR(In(&object_r_, topics::kObjectModel, [this] { return OnObjectModel(); }));
  return In(&image_r_, topics::kImage, [this] { return OnImage(); });
}

Status FeatureTrackerNode::OnObjectModel() {
  NRMC_ASSIGN_OR_RETURN(
      std::vector<Eigen::Matrix3Xd> models,
      runtime::TakeChecked(object_r_, status(), "object model",
                           [](const nrmc_camera_ObjectModel& m) -> Result<Eigen::Matrix3Xd> {
                             const uint32_t n = m.points_w._length;
                             if (n == 0 || n % 3 != 0)
                               return Status::InvalidArgument("length " + std::to_string(n) + " is not 3N");
                             NRMC_ASSIGN_OR_RETURN(Eigen::VectorXd v, runtime::FromSequence(m.points_w, -1, "points_w"));
                             return Eigen::Matrix3Xd(Eigen::Map<const Eigen::Matrix3Xd>(v.data(), 3, n / 3));
                           }));
  if (models.empty()) return Status::Ok();
  auto out = stage_.SetObjectModel(models.back());
  if (!out.ok()) return status().Drop("object model: " + out.status().message());
  return Handle(std::move(out));
}

Status FeatureTrackerNode::OnImage() {
  const int64_t now = dds_time();
  using Frame = std::pair<nrmc_common_Stamps, TrackerInput>;
  NRMC_ASSIGN_OR_RETURN(
      std::vector<Frame> frames,
      runtime::TakeChecked(image_r_, status(), "image", [&](const nrmc_camera_Image& m) -> Result<Frame> {
        NRMC_ASSIGN_OR_RETURN(runtime::ImageFrame image, runtime::FromMsg(m));
        Frame f;
        f.first = m.stamps;
        f.first.tracker_in_ns = now;
        f.second.camera = std::move(image.camera);
        f.second.image = std::move(image.image);
        return f;
      }));
  frames = runtime::KeepInOrder(std::move(frames), &image_order_, now, status(), image_r_.topic(), "image",
                                [](const Frame& f) { return f.second.camera.frame; });
  for (Frame& f : frames) {
    const uint64_t k = f.second.camera.frame;
    // A resend keeps the stamps of the frame's first pass.
    if (out_state_ == std::nullopt || k != out_.state.frame) stamps_[k] = f.first;
    NRMC_RETURN_IF_ERROR(Handle(stage_.Process(std::move(f.second))));
  }
  return Status::Ok();
}

Status FeatureTrackerNode::Handle(Result<std::optional<TrackerOutput>> result) {
  if (!result.ok()) return status().Drop(result.status().message());  // this frame only
  if (!stage_.Healthy().ok()) {
    // Unworkable (a feature out of view): stop, naming the cause; NodeMain prints it.
    (void)status().Set(nrmc_system_STATE_FAILED, stage_.Healthy().message());
    return stage_.Healthy();
  }
  if (!result->has_value()) return Status::Ok();  // stale, or waiting for the object model
  const TrackerOutput& out = **result;
  if (out.resend) return Publish(true);  // the same answer
  const FeatureFrame& f = out.features;
  out_points_.assign(static_cast<size_t>(f.px.cols()), nrmc_vision_Feature{});
  for (Eigen::Index i = 0; i < f.px.cols(); ++i) {
    nrmc_vision_Feature& p = out_points_[static_cast<size_t>(i)];
    p.id = static_cast<int32_t>(i);
    p.u = f.px(0, i);
    p.v = f.px(1, i);
    p.measured = f.measured[static_cast<size_t>(i)];
    p.valid = f.valid.empty() || f.valid[static_cast<size_t>(i)];
  }
  out_state_.emplace(f.camera);
  out_ = nrmc_vision_Features{};
  if (auto s = stamps_.find(f.camera.frame); s != stamps_.end()) out_.stamps = s->second;
  stamps_.clear();
  out_.state = out_state_->msg;
  runtime::Borrow(&out_.points, out_points_);
  // s_d, latched: a servo that restarts mid-run resumes the same target.
  if (out.desired) NRMC_RETURN_IF_ERROR(desired_w_.Write(out_));
  return Publish(false);
}

Status FeatureTrackerNode::Publish(bool resend) {
  out_.stamps.tracker_out_ns = dds_time();
  return Emit(features_w_, out_, resend);
}

}  // namespace nrmc::feature_tracker
