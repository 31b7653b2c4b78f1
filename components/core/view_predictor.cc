#include "core/view_predictor.h"

#include <string>

namespace nrmc {

ViewPredictor::ViewPredictor(const AppearanceModel* model, PhaseTrackerOptions options, const Pose& reference_pose,
                             ManifoldDepthOptions depth)
    : predictor_(model, options), reference_pose_(reference_pose), depth_options_(depth) {
  // Depths along a one-phase manifold only: a two-rhythm model maps with the
  // given depths (docs/design.md, "Two rhythms").
  if (model->torus) depth_options_.parallax = false;
}

Result<Observation> ViewPredictor::Observe(const Eigen::Matrix2Xd& xy, const Eigen::VectorXd& depth,
                                           const Pose& T_cw, double t) {
  // The given depths in the reference camera: the paper's mapping, and the prior along the manifold.
  Eigen::VectorXd depth_ref;
  auto a_ref = MapView(xy, depth, T_cw, reference_pose_, &depth_ref);
  if (!a_ref.ok()) return a_ref.status().WithContext("to the reference view");
  const Pose T_cur_ref = T_cw * reference_pose_.inverse();
  if (depth_options_.parallax && !phase_depth_) phase_depth_.emplace(static_cast<int>(xy.cols()), depth_options_);
  if (phase_depth_ && predictor_.ready()) {
    // Back-project at the depths the predicted phase implies (docs/design.md, "Depth along the manifold").
    const double phase = predictor_.PhaseAt(t);
    NRMC_ASSIGN_OR_RETURN(Eigen::Matrix3Xd p_ref,
                          BackProject(Unflatten(predictor_.PredictAppearance(t)), phase_depth_->At(phase, depth_ref)));
    const Eigen::VectorXd z_cur = ToCamera(T_cur_ref, p_ref).row(2).transpose();
    Eigen::VectorXd prior = std::move(depth_ref);
    a_ref = MapView(xy, z_cur, T_cw, reference_pose_, &depth_ref);
    if (!a_ref.ok()) return a_ref.status().WithContext("to the reference view (depths along the manifold)");
    auto obs = predictor_.Observe(Flatten(*a_ref), t);
    if (!obs.ok()) return obs.status();
    const double observed = predictor_.phase();
    // A frame off the manifold (image noise) triangulates with that much more noise per coordinate.
    const double off2 = obs->manifold_distance * obs->manifold_distance + obs->subspace_residual * obs->subspace_residual;
    phase_depth_->Add(observed, predictor_.PredictAppearance(t), xy, T_cur_ref, prior,
                      off2 / static_cast<double>(xy.size()));
    reference_appearance_ = Flatten(*a_ref);
    reference_depth_ = std::move(prior);
    return obs;
  }
  auto obs = predictor_.Observe(Flatten(*a_ref), t);
  if (!obs.ok()) return obs.status();
  reference_appearance_ = Flatten(*a_ref);
  reference_depth_ = std::move(depth_ref);
  return obs;
}

Result<Observation> ViewPredictor::ObserveReference(const Eigen::VectorXd& appearance, double t) {
  auto obs = predictor_.Observe(appearance, t);
  if (!obs.ok()) return obs.status();
  reference_appearance_ = appearance;
  reference_depth_.resize(0);  // no depths: PredictInView needs an Observe first
  return obs;
}

Eigen::VectorXd ViewPredictor::ReferenceDepthAt(double phase) const {
  return phase_depth_ && reference_depth_.size() > 0 ? phase_depth_->At(phase, reference_depth_) : reference_depth_;
}

Result<Eigen::Matrix2Xd> ViewPredictor::PredictInView(double t, const Pose& T_cw) const {
  if (reference_depth_.size() == 0)
    return Status::FailedPrecondition("view predictor: no observation with depths yet");
  const Eigen::VectorXd depth = ReferenceDepthAt(predictor_.PhaseAt(t));
  auto xy = MapView(Unflatten(predictor_.PredictAppearance(t)), depth, reference_pose_, T_cw);
  if (!xy.ok()) return xy.status().WithContext("back to the current view");
  return xy;
}

Result<Eigen::VectorXd> ViewPredictor::FeatureVelocity(double t0, double t1, const Pose& T_cw) const {
  if (!(t1 > t0)) return Status::InvalidArgument("view predictor: velocity needs t1 > t0");
  NRMC_ASSIGN_OR_RETURN(Eigen::Matrix2Xd x0, PredictInView(t0, T_cw));
  NRMC_ASSIGN_OR_RETURN(Eigen::Matrix2Xd x1, PredictInView(t1, T_cw));
  return Eigen::VectorXd((Flatten(x1) - Flatten(x0)) / (t1 - t0));
}

}  // namespace nrmc
