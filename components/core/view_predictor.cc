#include "core/view_predictor.h"

#include <string>

namespace nrmc {

ViewPredictor::ViewPredictor(const AppearanceModel* model, PhaseTrackerOptions options, const Pose& reference_pose)
    : predictor_(model, options), reference_pose_(reference_pose) {}

Result<Observation> ViewPredictor::Observe(const Eigen::Matrix2Xd& xy, const Eigen::VectorXd& depth,
                                           const Pose& T_cw, double t) {
  Eigen::VectorXd depth_ref;
  auto a_ref = MapView(xy, depth, T_cw, reference_pose_, &depth_ref);
  if (!a_ref.ok()) return a_ref.status().WithContext("to the reference view");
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

Result<Eigen::Matrix2Xd> ViewPredictor::PredictInView(double t, const Pose& T_cw) const {
  if (reference_depth_.size() == 0)
    return Status::FailedPrecondition("view predictor: no observation with depths yet");
  auto xy = MapView(Unflatten(predictor_.PredictAppearance(t)), reference_depth_, reference_pose_, T_cw);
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
