// Natural features: Shi-Tomasi corners tracked by pyramidal Lucas-Kanade
// with stable ids (docs/design.md, "Natural features").
//
// SelectSurfaceFeatures picks the N strongest corners of an image (the one
// selection: camera-sim picks the judge's surface points with it on the
// reference frame's image, the tracker its features on the same image, so
// feature i is the partial 3-D model's point i by construction). LkTracker
// follows them frame to frame (cv::calcOpticalFlowPyrLK from the last frame,
// starting from the last position plus the camera's own image motion when
// the caller gives it), keeps a track only when the backward flow returns
// to where it started (forward-backward check) and its flow agrees with the
// local affine flow of its nearest tracked neighbours (outlier rejection on a
// deforming surface, where no single homography holds); a feature that
// fails is predicted from its neighbours' local affine motion since the
// reference frame and re-identified there against its reference appearance (LK from
// the reference image at its reference position, forward-backward checked
// too, accepted within a gate of the prediction), so feature i keeps id i for
// the whole run. A feature unmeasured for longer than max_lost_frames is
// reported invalid (as the blob tracker's). Not thread-safe.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/feature_tracker.h"
#include "core/status.h"

namespace nrmc {

struct LkOptions {
  int window_px = 21;                // LK window side (odd)
  int pyramid_levels = 3;            // levels above the image
  double max_fb_error_px = 0.5;      // forward-backward distance allowed
  double max_flow_deviation_px = 2;  // |flow - neighbours' local flow| allowed per frame
  int neighbours = 6;                // for the local flow and the prediction of a lost feature
  double reacquire_gate_px = 6;      // a re-identified feature lies this close to its prediction
  int max_lost_frames = 10;          // then invalid
};

// The n strongest Shi-Tomasi corners of a mono8 image, strongest first
// in the central half of each side (quality 0.01 of the best, at least 10 px
// apart, 5 px blocks). Deterministic. Errors: bad image, n < 1, fewer than n corners.
Result<std::vector<Eigen::Vector2d>> SelectSurfaceFeatures(const cv::Mat& image, int n);

class LkTracker {
 public:
  explicit LkTracker(LkOptions options = {});

  // Fixes ids: feature i starts at start_px[i] in `image` (mono8; its reference appearance).
  // Errors: bad options or image, no points, non-finite points.
  Status Initialize(const cv::Mat& image, const std::vector<Eigen::Vector2d>& start_px);
  // One frame; one entry per id, ordered by id. `ego_px` (empty, or one per
  // id): the image motion the camera's own motion caused since the last frame.
  // Errors: not initialised, bad image (size as at Initialize), wrong ego size.
  Result<std::vector<TrackedFeature>> Update(const cv::Mat& image, const std::vector<Eigen::Vector2d>& ego_px = {});

  bool initialized() const { return !features_.empty(); }
  int size() const { return static_cast<int>(features_.size()); }
  int reacquisitions() const { return reacquisitions_; }

 private:
  // Feature i's displacement (from -> to) as its nearest `neighbours` among `ok` (by `where`) move:
  // their local affine motion at feature i's `from` (robust: the worst dropped while off the fit),
  // else their per-axis median displacement.
  struct LocalMotion {
    Eigen::Vector2d displacement = Eigen::Vector2d::Zero();
    Eigen::Matrix2d linear = Eigen::Matrix2d::Identity();  // d(to)/d(from); the identity for the median
  };
  LocalMotion NeighbourMotion(int i, const std::vector<Eigen::Vector2d>& where,
                              const std::vector<Eigen::Vector2d>& from, const std::vector<Eigen::Vector2d>& to,
                              const std::vector<bool>& ok) const;

  // LK from `from` in from_image to to_image, starting at *to (the result
  // there); per point: found both ways and back within max_fb_error_px.
  std::vector<bool> CheckedFlow(const cv::Mat& from_image, const cv::Mat& to_image,
                                const std::vector<Eigen::Vector2d>& from, std::vector<Eigen::Vector2d>* to) const;

  // For features ids[a]: LK from the reference patch warped by linear[a]
  // (reference -> now) to `image`, starting at (*at)[a] (the result there);
  // per feature: found both ways and back within max_fb_error_px.
  std::vector<bool> Anchored(const cv::Mat& image, const std::vector<size_t>& ids,
                             const std::vector<Eigen::Matrix2d>& linear, std::vector<Eigen::Vector2d>* at) const;

  LkOptions options_;
  cv::Mat reference_, last_;
  std::vector<Eigen::Vector2d> reference_px_;
  std::vector<TrackedFeature> features_;
  int reacquisitions_ = 0;
};

}  // namespace nrmc
