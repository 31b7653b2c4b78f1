#include "core/lk_tracker.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include <Eigen/LU>
#include <Eigen/QR>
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

LkTracker::LocalMotion LkTracker::NeighbourMotion(int i, const std::vector<Eigen::Vector2d>& where,
                                                 const std::vector<Eigen::Vector2d>& from,
                                                 const std::vector<Eigen::Vector2d>& to,
                                                 const std::vector<bool>& ok) const {
  std::vector<std::pair<double, size_t>> near;
  for (size_t j = 0; j < where.size(); ++j)
    if (ok[j] && static_cast<int>(j) != i) near.emplace_back((where[j] - where[static_cast<size_t>(i)]).squaredNorm(), j);
  const size_t k = std::min(near.size(), static_cast<size_t>(options_.neighbours));
  if (k == 0) return {};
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
  const Eigen::Vector2d median(dx[(k - 1) / 2], dy[(k - 1) / 2]);
  // The local affine motion of the neighbours (from -> to, centred on feature
  // i's `from`): of the exact fits through every three neighbours, the one
  // that most neighbours follow within max_flow_deviation_px (ties: the
  // first), refitted by least squares on those (at least four): a
  // translation alone misses the surface's local scaling and rotation by
  // (change) x (distance to the neighbours), several px for the throbbing's
  // scale noise or the sway's rotation (docs/design.md, "Natural features").
  // Fewer than four neighbours follow any fit, or all on a line: the median
  // displacement.
  const Eigen::Vector2d origin = from[static_cast<size_t>(i)];
  Eigen::MatrixXd a(k, 3), b(k, 2);
  for (size_t m = 0; m < k; ++m) {
    const Eigen::Vector2d f = from[near[m].second] - origin;
    a.row(static_cast<Eigen::Index>(m)) << 1.0, f.x(), f.y();
    b.row(static_cast<Eigen::Index>(m)) = (to[near[m].second] - origin).transpose();
  }
  const double tolerance2 = options_.max_flow_deviation_px * options_.max_flow_deviation_px;
  std::vector<Eigen::Index> best;
  for (Eigen::Index p = 0; p < static_cast<Eigen::Index>(k); ++p)
    for (Eigen::Index q = p + 1; q < static_cast<Eigen::Index>(k); ++q)
      for (Eigen::Index r = q + 1; r < static_cast<Eigen::Index>(k); ++r) {
        Eigen::Matrix3d a3;
        a3 << a.row(p), a.row(q), a.row(r);
        Eigen::Matrix<double, 3, 2> b3;
        b3 << b.row(p), b.row(q), b.row(r);
        const Eigen::FullPivLU<Eigen::Matrix3d> lu(a3);
        if (lu.rank() < 3) continue;
        const Eigen::MatrixXd residual = a * lu.solve(b3) - b;
        std::vector<Eigen::Index> follow;
        for (Eigen::Index m = 0; m < residual.rows(); ++m)
          if (residual.row(m).squaredNorm() <= tolerance2) follow.push_back(m);
        if (follow.size() > best.size()) best = std::move(follow);
      }
  if (best.size() >= 4) {
    Eigen::MatrixXd a_in(best.size(), 3), b_in(best.size(), 2);
    for (size_t m = 0; m < best.size(); ++m) {
      a_in.row(static_cast<Eigen::Index>(m)) = a.row(best[m]);
      b_in.row(static_cast<Eigen::Index>(m)) = b.row(best[m]);
    }
    const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a_in);
    if (qr.rank() == 3) {
      const Eigen::MatrixXd x = qr.solve(b_in);  // 3 x 2: row 0 the image of feature i's `from`
      LocalMotion m;
      m.displacement = Eigen::Vector2d(x(0, 0), x(0, 1));
      m.linear << x(1, 0), x(2, 0), x(1, 1), x(2, 1);  // d(to)/d(from)
      return m;
    }
  }
  LocalMotion m;
  m.displacement = median;
  return m;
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

std::vector<bool> LkTracker::Anchored(const cv::Mat& image, const std::vector<size_t>& ids,
                                      const std::vector<Eigen::Matrix2d>& linear, std::vector<Eigen::Vector2d>* at) const {
  // Each feature's reference patch, warped by its local linear motion since
  // the reference frame, as a tile of a mosaic the image's size (LK wants
  // two images of one size); LK from the tile's centre to the image, starting
  // at *at, forward-backward checked. The patch is the reference appearance,
  // so no error accumulates from frame to frame (docs/design.md, "Natural features").
  const int side = 3 * options_.window_px;
  const int cols = image.cols / side, rows = image.rows / side;
  const size_t per_mosaic = static_cast<size_t>(std::max(1, cols * rows));
  const cv::Size window(options_.window_px, options_.window_px);
  const cv::TermCriteria stop(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01);
  const int levels = std::min(1, options_.pyramid_levels);
  std::vector<bool> ok(ids.size(), false);
  cv::Mat mosaic(image.size(), CV_8UC1);
  for (size_t first = 0; first < ids.size(); first += per_mosaic) {
    const size_t count = std::min(per_mosaic, ids.size() - first);
    mosaic.setTo(0);
    std::vector<cv::Point2f> centre(count), found(count), back(count);
    for (size_t m = 0; m < count; ++m) {
      const size_t a = first + m;
      const cv::Rect tile(static_cast<int>(m % static_cast<size_t>(cols)) * side,
                          static_cast<int>(m / static_cast<size_t>(cols)) * side, side, side);
      const Eigen::Matrix2d inv = linear[a].inverse();
      const Eigen::Vector2d c(0.5 * (side - 1), 0.5 * (side - 1));
      const Eigen::Vector2d offset = reference_px_[ids[a]] - inv * c;
      const cv::Matx23d to_reference(inv(0, 0), inv(0, 1), offset.x(), inv(1, 0), inv(1, 1), offset.y());
      cv::Mat patch = mosaic(tile);
      cv::warpAffine(reference_, patch, to_reference, tile.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                     cv::BORDER_REPLICATE);
      centre[m] = cv::Point2f(static_cast<float>(tile.x + c.x()), static_cast<float>(tile.y + c.y()));
      found[m] = cv::Point2f(static_cast<float>((*at)[a].x()), static_cast<float>((*at)[a].y()));
      back[m] = centre[m];
    }
    std::vector<uchar> forward_ok, backward_ok;
    std::vector<float> err;
    cv::calcOpticalFlowPyrLK(mosaic, image, centre, found, forward_ok, err, window, levels, stop,
                             cv::OPTFLOW_USE_INITIAL_FLOW);
    cv::calcOpticalFlowPyrLK(image, mosaic, found, back, backward_ok, err, window, levels, stop,
                             cv::OPTFLOW_USE_INITIAL_FLOW);
    for (size_t m = 0; m < count; ++m) {
      const Eigen::Vector2d p = FromCv(found[m]);
      ok[first + m] = forward_ok[m] && backward_ok[m] && p.allFinite() &&
                      (FromCv(back[m]) - FromCv(centre[m])).norm() <= options_.max_fb_error_px;
      if (ok[first + m]) (*at)[first + m] = p;
    }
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
  // Outliers: a flow unlike its neighbours' (their local motion) on the surface.
  std::vector<bool> agree = ok;
  for (size_t i = 0; i < n; ++i)
    if (ok[i]) {
      const Eigen::Vector2d local = NeighbourMotion(static_cast<int>(i), before, before, now, ok).displacement;
      agree[i] = ((now[i] - before[i]) - local).norm() <= options_.max_flow_deviation_px;
    }
  // Every feature against its reference appearance, warped by its
  // neighbours' local motion since the reference frame: the tracked ones
  // from where LK took them (the frame-to-frame flow's small errors do not
  // add up), the others from their neighbours' prediction (re-identified).
  std::vector<Eigen::Vector2d> predicted(n), at(n);
  std::vector<Eigen::Matrix2d> linear(n);
  std::vector<size_t> all(n);
  for (size_t i = 0; i < n; ++i) {
    all[i] = i;
    const LocalMotion m = NeighbourMotion(static_cast<int>(i), reference_px_, reference_px_, now, agree);
    predicted[i] = agree[i] ? now[i] : reference_px_[i] + m.displacement;
    linear[i] = m.linear;
    at[i] = predicted[i];
  }
  const std::vector<bool> anchored = Anchored(image, all, linear, &at);
  std::vector<bool> found(n, false);
  for (size_t i = 0; i < n; ++i) {
    const bool near = anchored[i] && (at[i] - predicted[i]).norm() <= options_.reacquire_gate_px;
    if (near) now[i] = at[i];
    found[i] = !agree[i] && near;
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
