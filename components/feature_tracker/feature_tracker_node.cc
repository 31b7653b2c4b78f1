#include "feature_tracker/feature_tracker_node.h"

#include <cstdio>

#include "config/config.h"
#include "core/camera.h"
#include "core/detect.h"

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
                                       const runtime::Participant& participant)
    : config_(config), participant_(participant), ports_(config), loop_(participant),
      options_(TrackerForRate(config::ToCore(config.tracking()), config.run().rate_hz())),
      detect_(config::ToCore(config.detect())), tracker_(options_) {}

Result<std::unique_ptr<FeatureTrackerNode>> FeatureTrackerNode::Create(const config::FeatureTrackerConfig& config,
                                                                       const runtime::Participant& participant) {
  std::unique_ptr<FeatureTrackerNode> node(new FeatureTrackerNode(config, participant));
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
  if (!models.empty()) object_points_ = std::move(models.back());
  if (object_points_.cols() > 0 && pending_) {
    Frame f = std::move(*pending_);
    pending_.reset();
    return Process(std::move(f));
  }
  return Status::Ok();
}

Status FeatureTrackerNode::OnImage() {
  const int64_t now = dds_time();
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
        f.stamps = m.stamps;
        f.stamps.tracker_in_ns = now;
        f.camera = std::move(camera).value();
        // The loaned buffer is returned after the take: keep a copy.
        f.image = cv::Mat(static_cast<int>(m.height), static_cast<int>(m.width), CV_8UC1, m.pixels._buffer).clone();
        return f;
      }));
  for (Frame& f : frames) NRMC_RETURN_IF_ERROR(Process(std::move(f)));
  return Status::Ok();
}

Status FeatureTrackerNode::Process(Frame f) {
  const int64_t k = static_cast<int64_t>(f.camera.frame);
  if (k == last_frame_) return Publish();  // a resend: the same answer
  if (k < last_frame_ && !f.camera.pose_jump) return Status::Ok();  // stale
  if (object_points_.cols() == 0) {
    pending_ = std::move(f);  // the object model is latched and on its way
    return Status::Ok();
  }
  if (f.camera.pose_jump) tracker_ = FeatureTracker(options_);
  const int window = config_.detect().window_px();
  std::vector<Eigen::Vector2d> around;
  if (window > 0 && tracker_.initialized() && !f.camera.pose_jump)
    for (const nrmc_vision_Feature& p : out_points_) around.emplace_back(p.u, p.v);
  auto detections = around.empty() ? DetectBlobs(f.image, detect_) : DetectBlobsNear(f.image, around, window, detect_);
  if (!detections.ok()) return status_->Drop("frame " + std::to_string(k) + ": " + detections.status().message());
  if (!tracker_.initialized()) {
    auto model_px = ProjectPixels(f.camera.intrinsics, f.camera.pose, object_points_);
    if (!model_px.ok()) return status_->Drop("frame " + std::to_string(k) + ": " + model_px.status().message());
    std::vector<Eigen::Vector2d> templ(model_px->cols());
    for (Eigen::Index i = 0; i < model_px->cols(); ++i) templ[i] = model_px->col(i);
    if (Status s = tracker_.Initialize(templ, *detections); !s.ok())
      return status_->Drop("frame " + std::to_string(k) + ": " + s.message());
  }
  auto tracked = tracker_.Update(*detections);
  if (!tracked.ok()) return status_->Drop("frame " + std::to_string(k) + ": " + tracked.status().message());
  if (f.camera.depth.size() != 0 && f.camera.depth.size() != static_cast<Eigen::Index>(tracked->size()))
    return status_->Drop("frame " + std::to_string(k) + ": depth for " + std::to_string(f.camera.depth.size()) +
                         " points, tracking " + std::to_string(tracked->size()));
  out_points_.assign(tracked->size(), nrmc_vision_Feature{});
  for (const TrackedFeature& t : *tracked) {
    nrmc_vision_Feature& p = out_points_[static_cast<size_t>(t.id)];
    p.id = t.id;
    p.u = t.px.x();
    p.v = t.px.y();
    p.measured = t.measured;
    p.valid = t.valid;
  }
  out_state_.emplace(f.camera);
  out_ = nrmc_vision_Features{};
  out_.stamps = f.stamps;
  out_.state = out_state_->msg;
  runtime::Borrow(&out_.points, out_points_);
  last_frame_ = k;
  NRMC_RETURN_IF_ERROR(Publish());
  if (f.camera.phase == nrmc_common_PHASE_CANCELLING && !desired_published_) {
    // s_d, latched: a servo that restarts mid-run resumes the same target.
    NRMC_RETURN_IF_ERROR(desired_w_.Write(out_));
    desired_published_ = true;
  }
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
