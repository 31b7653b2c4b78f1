#include "core/lk_tracker.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

namespace nrmc {
namespace {

constexpr double kQuality = 0.01, kMinDistancePx = 10;
constexpr int kBlockPx = 5;

Status CheckImage(const cv::Mat& image) {
  if (image.empty() || image.type() != CV_8UC1) return Status::InvalidArgument("image: expected a non-empty mono8 image");
  return Status::Ok();
}

std::vector<cv::Point2f> ToCv(const std::vector<Eigen::Vector2d>& p) {
  std::vector<cv::Point2f> out(p.size());
  for (size_t i = 0; i < p.size(); ++i) out[i] = cv::Point2f(static_cast<float>(p[i].x()), static_cast<float>(p[i].y()));
  return out;
}

Eigen::Vector2d FromCv(const cv::Point2f& p) { return Eigen::Vector2d(p.x, p.y); }

}  // namespace

Result<std::vector<Eigen::Vector2d>> SelectSurfaceFeatures(const cv::Mat& image, int n) {
  NRMC_RETURN_IF_ERROR(CheckImage(image));
  if (n < 1) return Status::InvalidArgument("natural features: n = " + std::to_string(n) + " < 1");
  // The central half of each side: features stay in view while the object moves.
  const int mx = image.cols / 4, my = image.rows / 4;
  if (image.cols < 40 || image.rows < 40) return Status::InvalidArgument("natural features: image too small");
  cv::Mat mask(image.size(), CV_8UC1, cv::Scalar(0));
  mask(cv::Rect(mx, my, image.cols - 2 * mx, image.rows - 2 * my)).setTo(255);
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(image, corners, n, kQuality, kMinDistancePx, mask, kBlockPx, false);
  if (static_cast<int>(corners.size()) < n)
    return Status::FailedPrecondition("natural features: " + std::to_string(corners.size()) + " corners in the image, " +
                                      std::to_string(n) + " wanted (too little texture in view?)");
  std::vector<Eigen::Vector2d> out(corners.size());
  for (size_t i = 0; i < corners.size(); ++i) out[i] = FromCv(corners[i]);
  return out;
}

LkTracker::LkTracker(LkOptions options) : options_(options) {}

Status LkTracker::Initialize(const cv::Mat& image, const std::vector<Eigen::Vector2d>& start_px) {
  NRMC_RETURN_IF_ERROR(CheckImage(image));
  if (options_.window_px < 5 || options_.window_px % 2 == 0 || options_.pyramid_levels < 0 ||
      options_.neighbours < 1 || !(options_.max_fb_error_px > 0) || !(options_.max_flow_deviation_px > 0) ||
      !(options_.reacquire_gate_px > 0) || options_.max_lost_frames < 0)
    return Status::InvalidArgument("tracking.lk: window_px odd >= 5, pyramid_levels >= 0, neighbours >= 1, "
                                   "positive max_fb_error_px, max_flow_deviation_px and reacquire_gate_px");
  if (start_px.empty()) return Status::InvalidArgument("natural features: no points to track");
  for (const Eigen::Vector2d& p : start_px)
    if (!p.allFinite()) return Status::InvalidArgument("natural features: a non-finite start point");
  reference_ = image.clone();
  last_ = reference_;
  reference_px_ = start_px;
  features_.assign(start_px.size(), TrackedFeature{});
  for (size_t i = 0; i < start_px.size(); ++i) {
    features_[i].id = static_cast<int>(i);
    features_[i].px = start_px[i];
    features_[i].measured = true;
    features_[i].valid = true;
  }
  reacquisitions_ = 0;
  return Status::Ok();
}

Eigen::Vector2d LkTracker::NeighbourMotion(int i, const std::vector<Eigen::Vector2d>& where,
                                           const std::vector<Eigen::Vector2d>& from,
                                           const std::vector<Eigen::Vector2d>& to, const std::vector<bool>& ok) const {
  std::vector<std::pair<double, size_t>> near;
  for (size_t j = 0; j < where.size(); ++j)
    if (ok[j] && static_cast<int>(j) != i) near.emplace_back((where[j] - where[static_cast<size_t>(i)]).squaredNorm(), j);
  const size_t k = std::min(near.size(), static_cast<size_t>(options_.neighbours));
  if (k == 0) return Eigen::Vector2d::Zero();
  std::partial_sort(near.begin(), near.begin() + static_cast<std::ptrdiff_t>(k), near.end());
  std::vector<double> dx(k), dy(k);
  for (size_t m = 0; m < k; ++m) {
    const Eigen::Vector2d d = to[near[m].second] - from[near[m].second];
    dx[m] = d.x();
    dy[m] = d.y();
  }
  // The per-axis median (lower median for an even count: deterministic).
  std::nth_element(dx.begin(), dx.begin() + static_cast<std::ptrdiff_t>((k - 1) / 2), dx.end());
  std::nth_element(dy.begin(), dy.begin() + static_cast<std::ptrdiff_t>((k - 1) / 2), dy.end());
  return Eigen::Vector2d(dx[(k - 1) / 2], dy[(k - 1) / 2]);
}

std::vector<bool> LkTracker::CheckedFlow(const cv::Mat& from_image, const cv::Mat& to_image,
                                         const std::vector<Eigen::Vector2d>& from,
                                         std::vector<Eigen::Vector2d>* to) const {
  const cv::Size window(options_.window_px, options_.window_px);
  const cv::TermCriteria stop(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01);
  std::vector<cv::Point2f> p0 = ToCv(from), p1 = ToCv(*to), back = ToCv(from);
  std::vector<uchar> forward_ok, backward_ok;
  std::vector<float> err;
  cv::calcOpticalFlowPyrLK(from_image, to_image, p0, p1, forward_ok, err, window, options_.pyramid_levels, stop,
                           cv::OPTFLOW_USE_INITIAL_FLOW);
  cv::calcOpticalFlowPyrLK(to_image, from_image, p1, back, backward_ok, err, window, options_.pyramid_levels, stop,
                           cv::OPTFLOW_USE_INITIAL_FLOW);
  std::vector<bool> ok(from.size());
  for (size_t a = 0; a < from.size(); ++a) {
    (*to)[a] = FromCv(p1[a]);
    ok[a] = forward_ok[a] && backward_ok[a] && (*to)[a].allFinite() &&
            (FromCv(back[a]) - from[a]).norm() <= options_.max_fb_error_px;
  }
  return ok;
}

Result<std::vector<TrackedFeature>> LkTracker::Update(const cv::Mat& image, const std::vector<Eigen::Vector2d>& ego_px) {
  if (!initialized()) return Status::FailedPrecondition("natural features: not initialised");
  NRMC_RETURN_IF_ERROR(CheckImage(image));
  if (image.size() != reference_.size()) return Status::InvalidArgument("natural features: the image size changed");
  const size_t n = features_.size();
  if (!ego_px.empty() && ego_px.size() != n)
    return Status::InvalidArgument("natural features: " + std::to_string(ego_px.size()) + " ego displacements for " +
                                   std::to_string(n) + " features");
  // Frame to frame: the features measured in the last frame, from where the camera's motion puts them.
  std::vector<size_t> active;
  std::vector<Eigen::Vector2d> from, guess;
  for (size_t i = 0; i < n; ++i)
    if (features_[i].measured) {
      active.push_back(i);
      from.push_back(features_[i].px);
      guess.push_back(features_[i].px + (ego_px.empty() ? Eigen::Vector2d::Zero() : ego_px[i]));
    }
  std::vector<Eigen::Vector2d> now(n, Eigen::Vector2d::Zero()), before(n, Eigen::Vector2d::Zero());
  std::vector<bool> ok(n, false);
  if (!active.empty()) {
    const std::vector<bool> checked = CheckedFlow(last_, image, from, &guess);
    for (size_t a = 0; a < active.size(); ++a) {
      const size_t i = active[a];
      before[i] = from[a];
      now[i] = guess[a];
      ok[i] = checked[a];
    }
  }
  // Outliers: a flow unlike its neighbours' (median) on the surface.
  std::vector<bool> agree = ok;
  for (size_t i = 0; i < n; ++i)
    if (ok[i]) {
      const Eigen::Vector2d median = NeighbourMotion(static_cast<int>(i), before, before, now, ok);
      agree[i] = ((now[i] - before[i]) - median).norm() <= options_.max_flow_deviation_px;
    }
  // Positions of the features tracked now; the others predicted from their
  // neighbours' motion since the reference frame and re-identified there.
  std::vector<size_t> lost;
  for (size_t i = 0; i < n; ++i)
    if (!agree[i]) lost.push_back(i);
  std::vector<Eigen::Vector2d> predicted(n);
  for (size_t i : lost) {
    predicted[i] = reference_px_[i] + NeighbourMotion(static_cast<int>(i), reference_px_, reference_px_, now, agree);
  }
  std::vector<bool> found(n, false);
  if (!lost.empty()) {
    std::vector<Eigen::Vector2d> ref, pred;
    for (size_t i : lost) {
      ref.push_back(reference_px_[i]);
      pred.push_back(predicted[i]);
    }
    const std::vector<bool> checked = CheckedFlow(reference_, image, ref, &pred);
    for (size_t a = 0; a < lost.size(); ++a) {
      const size_t i = lost[a];
      found[i] = checked[a] && (pred[a] - predicted[i]).norm() <= options_.reacquire_gate_px;
      if (found[i]) now[i] = pred[a];
    }
  }
  for (size_t i = 0; i < n; ++i) {
    TrackedFeature& f = features_[i];
    if (agree[i] || found[i]) {
      if (found[i] && f.frames_lost > 0) ++reacquisitions_;
      f.px = now[i];
      f.measured = true;
      f.frames_lost = 0;
    } else {
      f.px = predicted[i];
      f.measured = false;
      ++f.frames_lost;
    }
    f.valid = f.frames_lost <= options_.max_lost_frames;
  }
  last_ = image.clone();
  return features_;
}

}  // namespace nrmc
