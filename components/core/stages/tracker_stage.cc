#include "core/stages/tracker_stage.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "core/camera.h"

namespace nrmc {
namespace {
std::string Where(uint64_t k) { return "frame " + std::to_string(k); }

// Each feature's image displacement that the camera's own motion from the
// last frame's pose to this one causes (eq. 2 with the last frame's depths;
// docs/design.md, "Feature tracking"). Empty without depths or on a mapping
// failure: the tracker then predicts from the features' motion alone.
std::vector<Eigen::Vector2d> EgoDisplacement(const FeatureFrame& last, const CameraFrame& now) {
  const Eigen::Index n = last.px.cols();
  if (last.camera.depth.size() != n || last.camera.pose.isApprox(now.pose, 0)) return {};
  auto xy = MapView(last.Normalized(), last.camera.depth, last.camera.pose, now.pose);
  if (!xy.ok()) return {};
  const Eigen::Matrix2Xd px = NormalizedToPixels(now.intrinsics, *xy);
  std::vector<Eigen::Vector2d> ego(static_cast<size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) ego[static_cast<size_t>(i)] = px.col(i) - last.px.col(i);
  return ego;
}
}  // namespace

TrackerStage::TrackerStage(TrackerStageOptions options) : options_(std::move(options)) {
  // The gates are tuned for 100 Hz; keep the widened ones for every re-registration.
  options_.tracking = TrackerForRate(options_.tracking, options_.rate_hz);
  tracker_ = FeatureTracker(options_.tracking);
  options_.lk.max_lost_frames = options_.tracking.max_lost_frames;
  lk_ = LkTracker(options_.lk);
}

Result<std::optional<TrackerOutput>> TrackerStage::SetObjectModel(const Eigen::Matrix3Xd& points_w) {
  if (points_w.cols() == 0) return Status::InvalidArgument("object model: no points");
  if (!points_w.allFinite()) return Status::InvalidArgument("object model: non-finite point");
  object_points_ = points_w;
  if (!pending_) return std::optional<TrackerOutput>();
  TrackerInput in = std::move(*pending_);
  pending_.reset();
  return Process(std::move(in));
}

Result<std::optional<TrackerOutput>> TrackerStage::Process(TrackerInput in) {
  const int64_t k = static_cast<int64_t>(in.camera.frame);
  if (k == last_frame_ && last_) {
    // A lockstep resend: the same answer; s_d was given with the original.
    TrackerOutput again = *last_;
    again.resend = true;
    again.desired = false;
    return std::optional<TrackerOutput>(std::move(again));
  }
  if (k < last_frame_ && !in.camera.pose_jump) return std::optional<TrackerOutput>();  // stale
  if (!has_object_model()) {
    // The object model is latched and on its way; the caller's image may not outlive this call.
    in.image = in.image.clone();
    pending_ = std::move(in);
    return std::optional<TrackerOutput>();
  }
  return Track(std::move(in));
}

Result<std::optional<TrackerOutput>> TrackerStage::Track(TrackerInput in) {
  if (options_.mode == TrackingMode::kLk) return TrackNatural(std::move(in));
  const uint64_t k = in.camera.frame;
  // A jump forgets the old registration even if this frame fails: the next
  // frame re-registers (the ids cannot be carried across the jump).
  if (in.camera.pose_jump) tracker_ = FeatureTracker(options_.tracking);

  // Frames since the last one tracked: a realtime tracker that fell behind
  // skipped some (docs/design.md, "Clocks"); the tracker predicts across them.
  const int frames = tracker_.initialized() && last_frame_ >= 0 && static_cast<int64_t>(k) > last_frame_
                         ? static_cast<int>(std::min<int64_t>(static_cast<int64_t>(k) - last_frame_, 1 << 20))
                         : 1;
  // The camera's motion since the last frame, when the registration carries over.
  std::vector<Eigen::Vector2d> ego;
  if (tracker_.initialized() && last_ && last_->features.px.cols() == tracker_.size())
    ego = EgoDisplacement(last_->features, in.camera);
  // Windows around where each feature is predicted, grown as its gate grows
  // beyond gate_px (lost or skipped frames), so the window never hides what
  // the gate admits.
  std::vector<Eigen::Vector2d> around;
  std::vector<int> half;
  if (options_.window_px > 0 && tracker_.initialized()) {
    auto regions = tracker_.SearchRegions(ego, frames);
    if (!regions.ok()) return regions.status().WithContext(Where(k));
    for (const FeatureTracker::SearchRegion& r : *regions) {
      around.push_back(r.center_px);
      half.push_back(options_.window_px +
                     static_cast<int>(std::ceil(std::max(0.0, r.gate_px - options_.tracking.gate_px))));
    }
  }
  auto detections = around.empty() ? DetectBlobs(in.image, options_.detect)
                                   : DetectBlobsNear(in.image, around, half, options_.detect);
  if (!detections.ok()) return detections.status().WithContext(Where(k));

  // Every check comes before the tracker changes, so a failing frame leaves it as it was.
  std::vector<Eigen::Vector2d> templ;
  if (!tracker_.initialized()) {
    // Ids come from the partial 3-D model: its projection with the believed camera.
    auto model_px = ProjectPixels(in.camera.intrinsics, in.camera.pose, object_points_);
    if (!model_px.ok()) return model_px.status().WithContext(Where(k));
    templ.resize(static_cast<size_t>(model_px->cols()));
    for (Eigen::Index i = 0; i < model_px->cols(); ++i) templ[static_cast<size_t>(i)] = model_px->col(i);
  }
  const Eigen::Index n = tracker_.initialized() ? tracker_.size() : static_cast<Eigen::Index>(templ.size());
  if (in.camera.depth.size() != 0 && in.camera.depth.size() != n)
    return Status::InvalidArgument(Where(k) + ": depth for " + std::to_string(in.camera.depth.size()) +
                                   " points, tracking " + std::to_string(n));
  if (!tracker_.initialized()) NRMC_RETURN_IF_ERROR(tracker_.Initialize(templ, *detections).WithContext(Where(k)));
  auto tracked = tracker_.Update(*detections, ego, frames);
  if (!tracked.ok()) return tracked.status().WithContext(Where(k));
  return Publish(std::move(in), *tracked);
}

Result<std::optional<TrackerOutput>> TrackerStage::TrackNatural(TrackerInput in) {
  const uint64_t k = in.camera.frame;
  // The registration carries over a camera jump: the camera's own motion
  // (eq. 2 with the last depths) says where each feature went.
  std::vector<Eigen::Vector2d> ego;
  if (lk_.initialized() && last_ && last_->features.px.cols() == lk_.size())
    ego = EgoDisplacement(last_->features, in.camera);
  const Eigen::Index n = lk_.initialized() ? lk_.size() : object_points_.cols();
  if (in.camera.depth.size() != 0 && in.camera.depth.size() != n)
    return Status::InvalidArgument(Where(k) + ": depth for " + std::to_string(in.camera.depth.size()) +
                                   " points, tracking " + std::to_string(n));
  if (!lk_.initialized()) {
    // Feature i is the model's point i: the same selection camera-sim made on
    // this image. A feature far from the model's projection means the two did
    // not see the same surface (docs/design.md, "Natural features").
    auto chosen = SelectSurfaceFeatures(in.image, static_cast<int>(n));
    if (!chosen.ok()) return chosen.status().WithContext(Where(k));
    auto model_px = ProjectPixels(in.camera.intrinsics, in.camera.pose, object_points_);
    if (!model_px.ok()) return model_px.status().WithContext(Where(k));
    for (Eigen::Index i = 0; i < n; ++i) {
      const double d = ((*chosen)[static_cast<size_t>(i)] - model_px->col(i)).norm();
      if (!(d <= options_.tracking.init_gate_px))
        return Status::FailedPrecondition(Where(k) + ": natural feature " + std::to_string(i) + " is " +
                                          std::to_string(d) + " px from the model's point " + std::to_string(i) +
                                          " (more than init_gate_px): does camera-sim render TEXTURED?");
    }
    NRMC_RETURN_IF_ERROR(lk_.Initialize(in.image, *chosen).WithContext(Where(k)));
  }
  auto tracked = lk_.Update(in.image, ego);
  if (!tracked.ok()) return tracked.status().WithContext(Where(k));
  return Publish(std::move(in), *tracked);
}

std::optional<TrackerOutput> TrackerStage::Publish(TrackerInput in, const std::vector<TrackedFeature>& tracked) {
  const uint64_t k = in.camera.frame;
  TrackerOutput out;
  FeatureFrame& f = out.features;
  f.px.resize(2, static_cast<Eigen::Index>(tracked.size()));
  f.measured.assign(tracked.size(), false);
  f.valid.assign(tracked.size(), true);
  const TrackedFeature* lost = nullptr;
  for (const TrackedFeature& t : tracked) {
    f.px.col(t.id) = t.px;
    f.measured[static_cast<size_t>(t.id)] = t.measured;
    if (!t.measured) ++f.unmeasured;
    if (!t.valid) {
      f.valid[static_cast<size_t>(t.id)] = false;
      f.all_valid = false;
      if (lost == nullptr) lost = &t;
    }
  }
  // Lost for good while the camera holds still at the reference pose: the
  // configured motion leaves the view, and no model can be learned; the run
  // cannot go on (docs/design.md, "Failing fast"). While cancelling a loss
  // can be transient (a stopped camera, an occlusion): the feature is
  // reported invalid, the servo holds, and the tracker may re-acquire it.
  if (lost != nullptr && health_.ok() && in.camera.phase != RunPhase::kCancelling)
    health_ = Status::FailedPrecondition(Where(k) + ": feature " + std::to_string(lost->id) + " lost for " +
                                         std::to_string(lost->frames_lost) +
                                         " frames (out of the image or occluded?)");
  if (in.camera.phase == RunPhase::kCancelling && !desired_given_) {
    out.desired = true;
    desired_given_ = true;
  }
  f.camera = std::move(in.camera);
  last_frame_ = static_cast<int64_t>(k);
  last_ = out;
  return out;
}

}  // namespace nrmc
