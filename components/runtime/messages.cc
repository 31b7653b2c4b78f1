#include "runtime/messages.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include <Eigen/Dense>

namespace nrmc::runtime {

std::vector<double> ToVector(const Eigen::VectorXd& v) { return std::vector<double>(v.data(), v.data() + v.size()); }

Result<Eigen::VectorXd> FromSequence(const dds_sequence_double& s, int expected_length, const char* field) {
  if (expected_length >= 0 && s._length != static_cast<uint32_t>(expected_length))
    return Status::InvalidArgument(std::string(field) + ": length " + std::to_string(s._length) + ", expected " +
                                   std::to_string(expected_length));
  if (s._length > 0 && s._buffer == nullptr) return Status::InvalidArgument(std::string(field) + ": no buffer");
  Eigen::VectorXd v(s._length);
  for (uint32_t i = 0; i < s._length; ++i) {
    if (!std::isfinite(s._buffer[i]))
      return Status::InvalidArgument(std::string(field) + "[" + std::to_string(i) + "] is not finite");
    v[i] = s._buffer[i];
  }
  return v;
}

nrmc_common_Pose ToMsg(const Pose& T) {
  nrmc_common_Pose m{};
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) m.rotation[3 * r + c] = T.linear()(r, c);
    m.translation[r] = T.translation()[r];
  }
  return m;
}

Result<Pose> FromMsg(const nrmc_common_Pose& m) {
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) R(r, c) = m.rotation[3 * r + c];
    t[r] = m.translation[r];
  }
  if (!R.allFinite() || !t.allFinite()) return Status::InvalidArgument("pose: non-finite entry");
  if (!(R.transpose() * R).isApprox(Eigen::Matrix3d::Identity(), 1e-6) || R.determinant() < 0)
    return Status::InvalidArgument("pose: rotation is not a rotation matrix");
  Pose T = Pose::Identity();
  T.linear() = R;
  T.translation() = t;
  return T;
}

nrmc_common_Intrinsics ToMsg(const Intrinsics& k) { return {k.fx, k.fy, k.cx, k.cy, k.width, k.height}; }

Result<Intrinsics> FromMsg(const nrmc_common_Intrinsics& m) {
  Intrinsics k;
  k.fx = m.fx;
  k.fy = m.fy;
  k.cx = m.cx;
  k.cy = m.cy;
  k.width = m.width;
  k.height = m.height;
  NRMC_RETURN_IF_ERROR(k.Validate().WithContext("intrinsics"));
  return k;
}

namespace {
// One set of checks for both camera states (common::CameraState and the
// image's ImageState differ only in how the depths are stored).
template <typename StateMsg>
Result<CameraFrame> CameraFromMsg(const StateMsg& m, const dds_sequence_double& depth, int points) {
  CameraFrame f;
  f.frame = m.frame;
  f.t = m.t;
  if (!std::isfinite(m.t)) return Status::InvalidArgument("camera state: t is not finite");
  // Read as an integer: loading an out-of-range value as the enum is undefined.
  int32_t phase = 0;
  static_assert(sizeof(m.phase) == sizeof(phase));
  std::memcpy(&phase, &m.phase, sizeof(phase));
  if (phase < nrmc_common_PHASE_LEARNING || phase > nrmc_common_PHASE_DONE)
    return Status::InvalidArgument("camera state: unknown phase " + std::to_string(phase));
  f.phase = static_cast<RunPhase>(phase);
  f.pose_jump = m.pose_jump;
  f.cancel_start = m.cancel_start;
  NRMC_ASSIGN_OR_RETURN(f.pose, FromMsg(m.pose));
  NRMC_ASSIGN_OR_RETURN(f.intrinsics, FromMsg(m.intrinsics));
  NRMC_ASSIGN_OR_RETURN(f.depth, FromSequence(depth, points, "camera state depth"));
  for (Eigen::Index i = 0; i < f.depth.size(); ++i)
    if (!(f.depth[i] > 0)) return Status::InvalidArgument("camera state depth[" + std::to_string(i) + "] <= 0");
  return f;
}

// The common fields of both camera states.
template <typename StateMsg>
void CameraToMsg(const CameraFrame& f, StateMsg* msg) {
  msg->frame = f.frame;
  msg->t = f.t;
  msg->phase = static_cast<nrmc_common_RunPhase>(f.phase);
  msg->pose_jump = f.pose_jump;
  msg->cancel_start = f.cancel_start;
  msg->pose = ToMsg(f.pose);
  msg->intrinsics = ToMsg(f.intrinsics);
}

constexpr uint32_t kImageMaxPixels = nrmc_camera_IMAGE_MAX_PIXELS;
constexpr uint32_t kImageMaxPoints = nrmc_camera_IMAGE_MAX_POINTS;
static_assert(sizeof(nrmc_camera_Image{}.pixels) == kImageMaxPixels);
static_assert(sizeof(nrmc_camera_ImageState{}.depth) == kImageMaxPoints * sizeof(double));
}  // namespace

Result<CameraFrame> FromMsg(const nrmc_common_CameraState& m, int points) {
  return CameraFromMsg(m, m.depth, points);
}

Result<CameraFrame> FromMsg(const nrmc_camera_ImageState& m, int points) {
  if (m.depth_count > kImageMaxPoints)
    return Status::InvalidArgument("camera state: depth_count " + std::to_string(m.depth_count) + " is more than " +
                                   std::to_string(kImageMaxPoints) + " (IMAGE_MAX_POINTS)");
  dds_sequence_double depth{};
  depth._length = depth._maximum = m.depth_count;
  depth._buffer = const_cast<double*>(m.depth);
  return CameraFromMsg(m, depth, points);
}

Status ToImageState(const nrmc_common_CameraState& m, nrmc_camera_ImageState* out) {
  if (m.depth._length > kImageMaxPoints || (m.depth._length > 0 && m.depth._buffer == nullptr))
    return Status::InvalidArgument("camera state: " + std::to_string(m.depth._length) + " depths (at most " +
                                   std::to_string(kImageMaxPoints) + ")");
  *out = nrmc_camera_ImageState{};
  out->frame = m.frame;
  out->t = m.t;
  out->phase = m.phase;
  out->pose_jump = m.pose_jump;
  out->cancel_start = m.cancel_start;
  out->pose = m.pose;
  out->intrinsics = m.intrinsics;
  out->depth_count = m.depth._length;
  std::copy(m.depth._buffer, m.depth._buffer + m.depth._length, out->depth);
  return Status::Ok();
}

Status CheckImageCapacity(int width, int height, int points, const std::string& width_field,
                          const std::string& points_field) {
  const int64_t pixels = static_cast<int64_t>(width) * height;
  if (width <= 0 || height <= 0 || pixels > kImageMaxPixels)
    return Status::InvalidArgument(width_field + ": " + std::to_string(width) + " x " + std::to_string(height) + " = " +
                                   std::to_string(pixels) + " pixels; the image type carries 1 to " +
                                   std::to_string(kImageMaxPixels) +
                                   " (IMAGE_MAX_PIXELS, idl/camera.idl; docs/design.md, \"Shared memory\")");
  if (points < 0 || static_cast<uint32_t>(points) > kImageMaxPoints)
    return Status::InvalidArgument(points_field + ": " + std::to_string(points) +
                                   " points; the image type carries the depths of at most " +
                                   std::to_string(kImageMaxPoints) +
                                   " (IMAGE_MAX_POINTS, idl/camera.idl; docs/design.md, \"Shared memory\")");
  return Status::Ok();
}

Status FillImage(const CameraFrame& camera, const cv::Mat& image, nrmc_camera_Image* out) {
  if (image.type() != CV_8UC1 || !image.isContinuous())
    return Status::InvalidArgument("image: not a continuous mono8 image");
  NRMC_RETURN_IF_ERROR(CheckImageCapacity(image.cols, image.rows, static_cast<int>(camera.depth.size()), "image size",
                                          "camera state depth"));
  out->camera_id = 0;
  out->stamps = nrmc_common_Stamps{};
  CameraToMsg(camera, &out->state);
  const size_t n = static_cast<size_t>(camera.depth.size());
  out->state.depth_count = static_cast<uint32_t>(n);
  std::copy(camera.depth.data(), camera.depth.data() + n, out->state.depth);
  std::fill(out->state.depth + n, out->state.depth + kImageMaxPoints, 0.0);
  out->width = static_cast<uint32_t>(image.cols);
  out->height = static_cast<uint32_t>(image.rows);
  const size_t bytes = image.total();
  std::memcpy(out->pixels, image.data, bytes);
  std::memset(out->pixels + bytes, 0, kImageMaxPixels - bytes);
  return Status::Ok();
}

Result<ImageFrame> FromMsg(const nrmc_camera_Image& m) {
  const std::string where = "frame " + std::to_string(m.state.frame);
  auto camera = FromMsg(m.state, -1);
  if (!camera.ok()) return camera.status().WithContext(where);
  if (m.width == 0 || m.height == 0 || static_cast<uint64_t>(m.width) * m.height > kImageMaxPixels)
    return Status::InvalidArgument(where + ": image size " + std::to_string(m.width) + "x" + std::to_string(m.height) +
                                   " (at most " + std::to_string(kImageMaxPixels) + " pixels)");
  ImageFrame f;
  f.camera = std::move(camera).value();
  // The sample is returned to DDS after the take: keep a copy.
  f.image = cv::Mat(static_cast<int>(m.height), static_cast<int>(m.width), CV_8UC1, const_cast<uint8_t*>(m.pixels)).clone();
  return f;
}

CameraStateMsg::CameraStateMsg(const CameraFrame& f) : depth(ToVector(f.depth)) {
  CameraToMsg(f, &msg);
  Borrow(&msg.depth, depth);
}

Result<FeatureFrame> FromMsg(const nrmc_vision_Features& m, int expected_points) {
  const uint32_t n = m.points._length;
  if (n == 0 || m.points._buffer == nullptr) return Status::InvalidArgument("features: empty");
  if (expected_points > 0 && n != static_cast<uint32_t>(expected_points))
    return Status::InvalidArgument("features: " + std::to_string(n) + " points, expected " +
                                   std::to_string(expected_points));
  FeatureFrame f;
  f.stamps = m.stamps;
  NRMC_ASSIGN_OR_RETURN(f.camera, FromMsg(m.state, static_cast<int>(n)));
  f.px.resize(2, n);
  f.measured.resize(n);
  f.valid.resize(n);
  for (uint32_t i = 0; i < n; ++i) {
    const nrmc_vision_Feature& p = m.points._buffer[i];
    if (p.id != static_cast<int32_t>(i))
      return Status::InvalidArgument("features: point " + std::to_string(i) + " has id " + std::to_string(p.id));
    if (!std::isfinite(p.u) || !std::isfinite(p.v))
      return Status::InvalidArgument("features: point " + std::to_string(i) + " is not finite");
    f.px(0, i) = p.u;
    f.px(1, i) = p.v;
    f.measured[i] = p.measured;
    if (!p.measured) ++f.unmeasured;
    f.valid[i] = p.valid;
    if (!p.valid) f.all_valid = false;
  }
  return f;
}

ModelMsg::ModelMsg(const AppearanceModel& model, uint32_t version, uint64_t learned_frames, double dt,
                   const Pose& reference_pose)
    : mean_(ToVector(model.subspace.mean)),
      basis_(model.subspace.basis.data(), model.subspace.basis.data() + model.subspace.basis.size()),
      eigenvalues_(ToVector(model.subspace.eigenvalues)),
      control_(model.manifold.control_points().data(),
               model.manifold.control_points().data() + model.manifold.control_points().size()) {
  if (model.torus) {
    const Eigen::MatrixXd& c = model.torus->control_points();
    torus_.assign(c.data(), c.data() + c.size());
    msg_.torus_knots_fast = model.torus->knots_fast();
    msg_.torus_knots_slow = model.torus->knots_slow();
    msg_.torus_period_fast_s = model.torus->period_fast();
    msg_.torus_period_slow_s = model.torus->period_slow();
    msg_.torus_fit_rms = model.torus->fit_rms();
  }
  Borrow(&msg_.torus_control_points, torus_);
  msg_.model_id = 0;
  msg_.version = version;
  msg_.created_ns = dds_time();
  msg_.learned_frames = learned_frames;
  msg_.dt = dt;
  msg_.dim = model.subspace.dim();
  msg_.k = model.subspace.k();
  msg_.theta = model.subspace.theta;
  Borrow(&msg_.mean, mean_);
  Borrow(&msg_.basis, basis_);
  Borrow(&msg_.eigenvalues, eigenvalues_);
  msg_.knots = model.manifold.knots();
  Borrow(&msg_.control_points, control_);
  msg_.period_s = model.manifold.period();
  msg_.fit_rms = model.manifold.fit_rms();
  msg_.reference_pose = ToMsg(reference_pose);
}

UpdateRequestMsg::UpdateRequestMsg(const Eigen::MatrixXd& appearances, const Eigen::VectorXd& times,
                                   uint32_t base_version, double error_px, std::string reason)
    : appearances_(appearances.data(), appearances.data() + appearances.size()),
      times_(ToVector(times)),
      reason_(std::move(reason)) {
  msg_.base_version = base_version;
  msg_.dim = static_cast<int32_t>(appearances.rows());
  Borrow(&msg_.appearances, appearances_);
  Borrow(&msg_.times, times_);
  msg_.error_px = error_px;
  msg_.reason = reason_.data();
}

Result<UpdateRequestFrames> FromMsg(const nrmc_model_UpdateRequest& m) {
  if (m.dim < 6 || m.dim > kMaxModelDim || m.dim % 2 != 0)
    return Status::InvalidArgument("update request: dim " + std::to_string(m.dim) + " is not an even number in [6, " +
                                   std::to_string(kMaxModelDim) + "]");
  const uint64_t frames = m.times._length;
  if (frames == 0) return Status::InvalidArgument("update request: no frames");
  if (static_cast<uint64_t>(m.dim) * frames != m.appearances._length)
    return Status::InvalidArgument("update request: " + std::to_string(m.appearances._length) +
                                   " appearance values for dim " + std::to_string(m.dim) + " x " +
                                   std::to_string(frames) + " frames");
  UpdateRequestFrames out;
  out.base_version = m.base_version;
  if (!(std::isfinite(m.error_px) && m.error_px >= 0))
    return Status::InvalidArgument("update request: error_px = " + std::to_string(m.error_px) +
                                   " is not finite and >= 0");
  out.error_px = m.error_px;
  NRMC_ASSIGN_OR_RETURN(out.times, FromSequence(m.times, -1, "update request: times"));
  for (uint64_t j = 1; j < frames; ++j)
    if (!(out.times(j) > out.times(j - 1)))
      return Status::InvalidArgument("update request: times[" + std::to_string(j) + "] = " +
                                     std::to_string(out.times(j)) + " is not after times[" + std::to_string(j - 1) + "]");
  NRMC_ASSIGN_OR_RETURN(Eigen::VectorXd a, FromSequence(m.appearances, -1, "update request: appearances"));
  out.appearances = Eigen::Map<const Eigen::MatrixXd>(a.data(), m.dim, static_cast<Eigen::Index>(frames));
  return out;
}

Status CheckUpdateReply(const nrmc_model_UpdateReply& r, uint32_t base_version) {
  if (!r.ok) {
    if (r.error == nullptr || r.error[0] == '\0') return Status::InvalidArgument("update reply: not ok and no error");
    return Status::Ok();
  }
  if (r.version <= base_version)
    return Status::InvalidArgument("update reply: version " + std::to_string(r.version) +
                                   " is not above the request's base v" + std::to_string(base_version));
  if (r.k < 1) return Status::InvalidArgument("update reply: k " + std::to_string(r.k) + " is not >= 1");
  if (!(std::isfinite(r.period_s) && r.period_s > 0))
    return Status::InvalidArgument("update reply: period_s = " + std::to_string(r.period_s) + " is not finite and > 0");
  if (!std::isfinite(r.elapsed_ms)) return Status::InvalidArgument("update reply: elapsed_ms is not finite");
  return Status::Ok();
}

Result<AppearanceModel> FromMsg(const nrmc_model_AppearanceModel& m) {
  const std::string what = "model v" + std::to_string(m.version);
  // The pose as it is; whether it is a rotation is the model check's.
  ModelHeader header{m.learned_frames, m.dt, Pose::Identity()};
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) header.reference_pose.linear()(r, c) = m.reference_pose.rotation[3 * r + c];
    header.reference_pose.translation()[r] = m.reference_pose.translation[r];
  }
  // Sizes first (core/appearance_model.h, the store's check too): nothing of a
  // hostile size is copied.
  NRMC_RETURN_IF_ERROR(CheckModelHeader({m.dim, m.k, m.knots, m.eigenvalues._length, m.theta, m.period_s, m.fit_rms,
                                         m.torus_knots_fast, m.torus_knots_slow, m.torus_period_fast_s,
                                         m.torus_period_slow_s, m.torus_fit_rms},
                                        header, what));
  const int64_t basis_len = int64_t{m.dim} * m.k, control_len = int64_t{m.k} * m.knots;
  Subspace subspace;
  NRMC_ASSIGN_OR_RETURN(subspace.mean, FromSequence(m.mean, m.dim, "model mean"));
  NRMC_ASSIGN_OR_RETURN(Eigen::VectorXd basis, FromSequence(m.basis, static_cast<int>(basis_len), "model basis"));
  NRMC_ASSIGN_OR_RETURN(subspace.eigenvalues, FromSequence(m.eigenvalues, -1, "model eigenvalues"));
  NRMC_ASSIGN_OR_RETURN(Eigen::VectorXd control, FromSequence(m.control_points, static_cast<int>(control_len), "model control points"));
  subspace.basis = Eigen::Map<const Eigen::MatrixXd>(basis.data(), m.dim, m.k);
  subspace.theta = m.theta;
  auto manifold = Manifold::FromControlPoints(Eigen::Map<const Eigen::MatrixXd>(control.data(), m.k, m.knots),
                                              m.period_s, m.fit_rms);
  if (!manifold.ok()) return manifold.status().WithContext(what);
  AppearanceModel model{std::move(subspace), std::move(manifold).value(), std::nullopt};
  if (m.torus_knots_slow > 0) {
    const int64_t len = int64_t{m.k} * m.torus_knots_fast * m.torus_knots_slow;  // bounded by the header check
    NRMC_ASSIGN_OR_RETURN(Eigen::VectorXd t, FromSequence(m.torus_control_points, static_cast<int>(len),
                                                          "model torus control points"));
    auto torus = TorusManifold::FromControlPoints(
        Eigen::Map<const Eigen::MatrixXd>(t.data(), m.k, m.torus_knots_fast * m.torus_knots_slow), m.torus_knots_fast,
        m.torus_period_fast_s, m.torus_period_slow_s, m.torus_fit_rms);
    if (!torus.ok()) return torus.status().WithContext(what);
    model.torus.emplace(std::move(torus).value());
  } else if (m.torus_control_points._length != 0) {
    return Status::InvalidArgument(what + ": torus_control_points without torus knots");
  }
  NRMC_RETURN_IF_ERROR(ValidateModel(model, header, what));
  return model;
}

Result<ModelSample> FromModelMsg(const nrmc_model_AppearanceModel& m) {
  NRMC_ASSIGN_OR_RETURN(AppearanceModel model, FromMsg(m));
  NRMC_ASSIGN_OR_RETURN(Pose pose, FromMsg(m.reference_pose));  // checked with the model
  return ModelSample{m.version, pose, std::move(model)};
}

Result<Feedforward> FeedforwardFromMsg(const dds_sequence_double& velocity, const dds_sequence_double& lead, int n2,
                                       const char* what) {
  Feedforward f;
  NRMC_ASSIGN_OR_RETURN(f.velocity, FromSequence(velocity, n2, what));
  if (lead._length > 0) {
    NRMC_ASSIGN_OR_RETURN(f.lead, FromSequence(lead, static_cast<int>(f.velocity.size()), (std::string(what) + " lead").c_str()));
  }
  return f;
}

uint8_t TwistModeCode(ControlMode mode) {
  switch (mode) {
    case ControlMode::kPassive: return 1;
    case ControlMode::kFeedback: return 2;
    case ControlMode::kPredictive: return 3;
    case ControlMode::kOracle: return 4;
  }
  return 0;
}

const char* TwistModeName(uint8_t code) {
  switch (code) {
    case 1: return ControlModeName(ControlMode::kPassive);
    case 2: return ControlModeName(ControlMode::kFeedback);
    case 3: return ControlModeName(ControlMode::kPredictive);
    case 4: return ControlModeName(ControlMode::kOracle);
  }
  return "hold";
}

}  // namespace nrmc::runtime
