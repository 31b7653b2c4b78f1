#include "core/stages/camera_world.h"

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/lk_tracker.h"
#include "core/random.h"

namespace nrmc {
namespace {

constexpr int kSurfaceOccluderRadiusPx = 16;  // the LK window (21 px) and a margin

}  // namespace

CameraWorld::CameraWorld(const WorldOptions& options)
    : options_(options),
      true_k_(options.camera),
      dt_(1.0 / options.rate_hz),
      horizon_s_(StageHorizon(options.horizon_s, options.delay_frames, options.rate_hz)),
      learn_frames_(std::lround(options.learn_seconds * options.rate_hz)),
      cancel_frames_(std::lround(options.cancel_seconds * options.rate_hz)),
      T_(options.reference_pose),
      T_start_(options.reference_pose) {}

Result<std::unique_ptr<CameraWorld>> CameraWorld::Make(const WorldOptions& o) {
  if (!(std::isfinite(o.rate_hz) && o.rate_hz > 0))
    return Status::InvalidArgument("rate_hz = " + std::to_string(o.rate_hz) + " must be > 0");
  if (!(o.learn_seconds > 0) || !(o.cancel_seconds > 0))
    return Status::InvalidArgument("learn_seconds and cancel_seconds must be > 0");
  if (o.delay_frames < 0) return Status::InvalidArgument("delay_frames = " + std::to_string(o.delay_frames) + " < 0");
  std::unique_ptr<CameraWorld> w(new CameraWorld(o));
  if (o.render.mode == RenderOptions::Mode::kTextured) {
    // The object's points are the surface's points under the natural features
    // the tracker will choose on the reference frame (the same selection on
    // the same image: docs/design.md, "Natural features").
    NRMC_ASSIGN_OR_RETURN(w->surface_, SurfaceRenderer::Make(o.render, o.object, o.motion, o.camera));
    auto first = w->surface_->Render(o.reference_pose, 0, Mix64(o.seed) ^ Mix64(0));
    if (!first.ok()) return first.status().WithContext("reference frame");
    auto chosen = SelectSurfaceFeatures(*first, o.object.num_points);
    if (!chosen.ok()) return chosen.status().WithContext("reference frame");
    NRMC_ASSIGN_OR_RETURN(Eigen::Matrix3Xd rest, w->surface_->RestPointsAt(o.reference_pose, 0, *chosen));
    NRMC_ASSIGN_OR_RETURN(w->motion_, MakeMotionOn(o.motion, o.object, std::move(rest), o.object.center_w));
  } else {
    NRMC_ASSIGN_OR_RETURN(w->motion_, MakeMotion(o.motion, o.object));
  }
  // The K the controller and the predictor believe; its own seed so image noise does not move it.
  w->calibrated_k_ = PerturbedIntrinsics(o.camera, o.intrinsics_error, o.seed ^ 0x6b65ull);
  w->mean_shape_ = MeanShape(*w->motion_, 0, o.learn_seconds);
  NRMC_ASSIGN_OR_RETURN(DepthEstimator depth, DepthEstimator::Make(o.depth, w->mean_shape_));
  w->depth_.emplace(std::move(depth));
  w->in_flight_.assign(static_cast<size_t>(o.delay_frames), Vector6d::Zero());
  w->judge_ = std::make_unique<Judge>(w->motion_.get(), o.camera, o.reference_pose, o.rate_hz, o.settle_seconds,
                                      o.late_window_s, o.motion.change);
  return w;
}

RunPhase CameraWorld::PhaseOf(int64_t k) const {
  if (first_cancel_ >= 0 && k >= first_cancel_ + cancel_frames_) return RunPhase::kDone;
  if (first_cancel_ >= 0 && k >= first_cancel_) return RunPhase::kCancelling;
  return k < learn_frames_ ? RunPhase::kLearning : RunPhase::kWaiting;
}

bool CameraWorld::Occluded(int point, double t) const {
  for (const Occlusion& o : options_.occlusions)
    if (o.point == point && t >= o.at_s && t < o.at_s + o.duration_s) return true;
  return false;
}

Result<WorldFrame> CameraWorld::Render() {
  const double t = k_ * dt_;
  const RunPhase phase = PhaseOf(k_);
  auto where = [this] { return "frame " + std::to_string(k_); };  // only built on an error
  const Eigen::Matrix3Xd p_w = motion_->Points(t);
  auto px_true = ProjectPixels(true_k_, T_, p_w);
  if (!px_true.ok()) return px_true.status().WithContext(where());
  WorldFrame f;
  // Noise keyed by the frame: a resend renders the same image.
  const uint64_t noise_seed = Mix64(options_.seed) ^ Mix64(k_);
  if (surface_) {
    auto image = surface_->Render(T_, t, noise_seed);
    if (!image.ok()) return image.status().WithContext(where());
    f.image = std::move(image).value();
    // An occluder in front of the surface: a disc of the background's gray
    // over the point's true projection, wider than the LK window, so the
    // feature is not seen through it (docs/design.md, "Motion models").
    for (Eigen::Index i = 0; i < px_true->cols(); ++i)
      if (Occluded(static_cast<int>(i), t))
        cv::circle(f.image, cv::Point2d(px_true->col(i).x(), px_true->col(i).y()), kSurfaceOccluderRadiusPx,
                   cv::Scalar(options_.render.background), cv::FILLED, cv::LINE_AA);
  } else {
    std::vector<Eigen::Vector2d> centres;
    centres.reserve(px_true->cols());
    for (Eigen::Index i = 0; i < px_true->cols(); ++i)
      if (!Occluded(static_cast<int>(i), t)) centres.push_back(px_true->col(i));
    NRMC_ASSIGN_OR_RETURN(f.image, RenderBlobs(centres, options_.render, noise_seed));
  }
  auto depth = depth_->Depths(T_, p_w, static_cast<uint64_t>(k_));
  if (!depth.ok()) return depth.status().WithContext(where());

  CameraFrame& c = f.camera;
  c.frame = static_cast<uint64_t>(k_);
  c.t = t;
  c.phase = phase;
  c.pose_jump = k_ == first_cancel_ && !options_.working_pose.isApprox(options_.reference_pose, 1e-12);
  c.cancel_start = first_cancel_;
  c.pose = T_;
  c.intrinsics = calibrated_k_;
  c.depth = std::move(depth).value();
  f.first_render = k_ != last_rendered_;

  if (phase == RunPhase::kCancelling) {
    // s_d: the true projections at the first cancelling frame (from T_start: the
    // same numbers as that frame's render, also when it was never rendered);
    // passive: the camera left there.
    if (f.first_render && k_ - first_cancel_ == static_cast<int64_t>(cancel_poses_.size()) &&
        (k_ - first_cancel_) * dt_ < options_.settle_seconds && cancel_poses_.size() < kMaxReferencePoses)
      cancel_poses_.push_back(T_);
    if (px_desired_true_.cols() == 0) {
      auto desired = ProjectPixels(true_k_, T_start_, motion_->Points(first_cancel_ * dt_));
      if (!desired.ok()) return desired.status().WithContext(where());
      px_desired_true_ = std::move(desired).value();
    }
    auto px_passive = ProjectPixels(true_k_, T_start_, p_w);
    if (!px_passive.ok()) return px_passive.status().WithContext(where());
    f.residual_px = RmsDistance(*px_true, px_desired_true_);
    f.passive_px = RmsDistance(*px_passive, px_desired_true_);
    if (f.first_render) judge_->AddFrame(k_, first_cancel_, cancel_frames_, f.residual_px, f.passive_px);
    if (options_.oracle) {
      // The exact object feed-forward over the interval the twist acts on, ending at t + h;
      // the lead: the object's motion until that interval begins (a delay).
      const double t1 = t + horizon_s_, t0 = t1 - dt_;
      if (t0 > t + 0.5 * dt_) f.oracle_lead = TrueFeatureVelocity(*motion_, T_, t, t0, dt_) * (t0 - t);
      f.oracle_feedforward = TrueFeatureVelocity(*motion_, T_, t0, t1, dt_);
    }
  }
  f.true_px = std::move(px_true).value();
  last_rendered_ = k_;
  return f;
}

CameraWorld::Step CameraWorld::Advance(const Vector6d& twist, bool have_model) {
  if (PhaseOf(k_) == RunPhase::kCancelling) {
    // An actuation delay: the twist acts delay_frames frames later (zeros first, see Make).
    in_flight_.push_back(twist);
    applied_ = in_flight_.front();
    in_flight_.pop_front();
    T_ = IntegrateTwist(T_, applied_, dt_);
  }
  ++k_;
  if (first_cancel_ >= 0) return k_ >= first_cancel_ + cancel_frames_ ? Step::kDone : Step::kFrame;
  if (k_ < learn_frames_) return Step::kFrame;
  if (!have_model) return Step::kWaitForModel;
  BeginCancelling();
  return Step::kFrame;
}

void CameraWorld::StartCancelling() {
  if (first_cancel_ < 0 && k_ >= learn_frames_) BeginCancelling();  // only from WAITING
}

void CameraWorld::BeginCancelling() {
  first_cancel_ = reference_frame_ = k_;
  T_ = options_.working_pose;
  T_start_ = T_;
}

Status CameraWorld::UseReferenceFrame(int64_t frame) {
  if (frame == reference_frame_) return Status::Ok();
  const int64_t last = first_cancel_ + static_cast<int64_t>(cancel_poses_.size()) - 1;
  if (first_cancel_ < 0 || frame < first_cancel_ || frame > last)
    return Status::InvalidArgument("frame " + std::to_string(frame) + " is not a cancelling frame rendered before the " +
                                   "metric window" +
                                   (first_cancel_ < 0 || last < first_cancel_
                                        ? std::string(" (none yet)")
                                        : " (frames " + std::to_string(first_cancel_) + ".." + std::to_string(last) + ")"));
  if (judge_->metric_frames() > 0)
    return Status::FailedPrecondition("frame " + std::to_string(frame) +
                                      ": the metric window (after settle_seconds) has begun; s_d stays frame " +
                                      std::to_string(reference_frame_));
  const Pose& pose = cancel_poses_[static_cast<size_t>(frame - first_cancel_)];
  NRMC_ASSIGN_OR_RETURN(Eigen::Matrix2Xd desired, ProjectPixels(true_k_, pose, motion_->Points(frame * dt_)));
  px_desired_true_ = std::move(desired);
  T_start_ = pose;
  reference_frame_ = frame;
  return Status::Ok();
}

}  // namespace nrmc
