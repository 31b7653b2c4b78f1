#include "feature_tracker/feature_tracker_node.h"

#include <string>
#include <utility>
#include <vector>

#include "config/config.h"
#include "core/stages/run_config.h"

namespace nrmc::feature_tracker {
namespace {
using runtime::Port;
using runtime::QosParams;
using runtime::QosProfile;
namespace topics = runtime::topics;
}  // namespace

Ports::Ports(const config::FeatureTrackerConfig& c) {
  const bool lockstep = c.run().clock() != config::REALTIME;
  image = lockstep ? Port{topics::kImage, QosProfile::kStream, QosParams{4}}
                   : Port{topics::kImage, QosProfile::kStreamLatest};
  object_model = {topics::kObjectModel, QosProfile::kLatched};
  features = {topics::kFeatures, QosProfile::kStream, QosParams{256}};
  desired = {topics::kDesiredFeatures, QosProfile::kLatched};
}

runtime::NodeInfo Info() {
  config::FeatureTrackerConfig c;
  const Ports p(c);
  return {"feature-tracker",
          "Detects the object's blobs in each image and tracks them with stable ids (image -> features).",
          "FeatureTrackerConfig",
          {{"in", topics::kImage, "nrmc::camera::Image", "lockstep: reliable, keep-last 4; realtime: best-effort, keep-last 1"},
           {"in", topics::kObjectModel, "nrmc::camera::ObjectModel", runtime::DescribeQos(p.object_model.qos)},
           {"out", topics::kFeatures, "nrmc::vision::Features", runtime::DescribeQos(p.features.qos, p.features.params)},
           {"out", topics::kDesiredFeatures, "nrmc::vision::Features",
            runtime::DescribeQos(p.desired.qos) + " (the first cancelling frame = s_d)"},
           {"out", topics::kStatus, "nrmc::system::ComponentStatus", runtime::DescribeQos(QosProfile::kStatus)}}};
}

FeatureTrackerNode::FeatureTrackerNode(const config::FeatureTrackerConfig& config,
                                       const runtime::Participant& participant, TrackerStageOptions options)
    : config_(config), participant_(participant), ports_(config), loop_(participant), stage_(std::move(options)) {}

Result<std::unique_ptr<FeatureTrackerNode>> FeatureTrackerNode::Create(const config::FeatureTrackerConfig& config,
                                                                       const runtime::Participant& participant) {
  // The stage's options through the mapping the in-process driver uses (docs/design.md, "Stages").
  NRMC_ASSIGN_OR_RETURN(SimulationConfig sim, config::ToSimulationConfig(config));
  std::unique_ptr<FeatureTrackerNode> node(new FeatureTrackerNode(config, participant, TrackerOptionsFor(sim)));
  NRMC_RETURN_IF_ERROR(node->Init());
  return node;
}

Status FeatureTrackerNode::Init() {
  NRMC_ASSIGN_OR_RETURN(auto status, runtime::StatusReporter::Create(participant_, "feature-tracker"));
  status_.emplace(std::move(status));
  NRMC_ASSIGN_OR_RETURN(image_r_, runtime::Reader<nrmc_camera_Image>::Create(participant_, ports_.image));
  NRMC_ASSIGN_OR_RETURN(object_r_, runtime::Reader<nrmc_camera_ObjectModel>::Create(participant_, ports_.object_model));
  NRMC_ASSIGN_OR_RETURN(features_w_, runtime::Writer<nrmc_vision_Features>::Create(participant_, ports_.features));
  NRMC_ASSIGN_OR_RETURN(desired_w_, runtime::Writer<nrmc_vision_Features>::Create(participant_, ports_.desired));
  NRMC_RETURN_IF_ERROR(loop_.Watch(object_r_.get(), [this] { return OnObjectModel(); }));
  NRMC_RETURN_IF_ERROR(loop_.Watch(image_r_.get(), [this] { return OnImage(); }));
  return Status::Ok();
}

Status FeatureTrackerNode::OnObjectModel() {
  NRMC_ASSIGN_OR_RETURN(
      std::vector<Eigen::Matrix3Xd> models,
      runtime::TakeChecked(object_r_, *status_, "object model",
                           [](const nrmc_camera_ObjectModel& m) -> Result<Eigen::Matrix3Xd> {
                             const uint32_t n = m.points_w._length;
                             if (n == 0 || n % 3 != 0)
                               return Status::InvalidArgument("length " + std::to_string(n) + " is not 3N");
                             NRMC_ASSIGN_OR_RETURN(Eigen::VectorXd v, runtime::FromSequence(m.points_w, -1, "points_w"));
                             return Eigen::Matrix3Xd(Eigen::Map<const Eigen::Matrix3Xd>(v.data(), 3, n / 3));
                           }));
  if (models.empty()) return Status::Ok();
  auto out = stage_.SetObjectModel(models.back());
  if (!out.ok()) return status_->Drop("object model: " + out.status().message());
  return Emit(std::move(out));
}

Status FeatureTrackerNode::OnImage() {
  const int64_t now = dds_time();
  using Frame = std::pair<nrmc_common_Stamps, TrackerInput>;
  NRMC_ASSIGN_OR_RETURN(
      std::vector<Frame> frames,
      runtime::TakeChecked(image_r_, *status_, "image", [&](const nrmc_camera_Image& m) -> Result<Frame> {
        const std::string where = "frame " + std::to_string(m.state.frame);
        auto camera = runtime::FromMsg(m.state, -1);
        if (!camera.ok()) return camera.status().WithContext(where);
        if (m.width == 0 || m.height == 0 || m.width > 16384 || m.height > 16384)
          return Status::InvalidArgument(where + ": image size " + std::to_string(m.width) + "x" +
                                         std::to_string(m.height));
        if (m.pixels._length != m.width * m.height || m.pixels._buffer == nullptr)
          return Status::InvalidArgument(where + ": " + std::to_string(m.pixels._length) + " bytes for " +
                                         std::to_string(m.width) + "x" + std::to_string(m.height));
        Frame f;
        f.first = m.stamps;
        f.first.tracker_in_ns = now;
        f.second.camera = std::move(camera).value();
        // The loaned buffer is returned after the take: keep a copy.
        f.second.image =
            cv::Mat(static_cast<int>(m.height), static_cast<int>(m.width), CV_8UC1, m.pixels._buffer).clone();
        return f;
      }));
  for (Frame& f : frames) {
    const uint64_t k = f.second.camera.frame;
    // A resend keeps the stamps of the frame's first pass.
    if (out_state_ == std::nullopt || k != out_.state.frame) stamps_[k] = f.first;
    NRMC_RETURN_IF_ERROR(Emit(stage_.Process(std::move(f.second))));
  }
  return Status::Ok();
}

Status FeatureTrackerNode::Emit(Result<std::optional<TrackerOutput>> result) {
  if (!result.ok()) return status_->Drop(result.status().message());  // this frame only
  if (!stage_.Healthy().ok()) {
    // Unworkable (a feature out of view): stop, naming the cause; NodeMain prints it.
    (void)status_->Set(nrmc_system_STATE_FAILED, stage_.Healthy().message());
    return stage_.Healthy();
  }
  if (!result->has_value()) return Status::Ok();  // stale, or waiting for the object model
  const TrackerOutput& out = **result;
  if (out.resend) return Publish();  // the same answer
  const FeatureFrame& f = out.features;
  out_points_.assign(static_cast<size_t>(f.px.cols()), nrmc_vision_Feature{});
  for (Eigen::Index i = 0; i < f.px.cols(); ++i) {
    nrmc_vision_Feature& p = out_points_[static_cast<size_t>(i)];
    p.id = static_cast<int32_t>(i);
    p.u = f.px(0, i);
    p.v = f.px(1, i);
    p.measured = f.measured[static_cast<size_t>(i)];
    p.valid = true;  // all valid: an invalid one failed the run above
  }
  out_state_.emplace(f.camera);
  out_ = nrmc_vision_Features{};
  if (auto s = stamps_.find(f.camera.frame); s != stamps_.end()) out_.stamps = s->second;
  stamps_.clear();
  out_.state = out_state_->msg;
  runtime::Borrow(&out_.points, out_points_);
  NRMC_RETURN_IF_ERROR(Publish());
  // s_d, latched: a servo that restarts mid-run resumes the same target.
  if (out.desired) NRMC_RETURN_IF_ERROR(desired_w_.Write(out_));
  return status_->CountFrame();
}

Status FeatureTrackerNode::Publish() {
  out_.stamps.tracker_out_ns = dds_time();
  return features_w_.Write(out_);
}

Status FeatureTrackerNode::Run() {
  runtime::WhenReady(
      &loop_, [this] { return image_r_.Matched() > 0; },
      [this] { return status_->Set(nrmc_system_STATE_READY, "tracking"); });
  return loop_.Run();
}

}  // namespace nrmc::feature_tracker
