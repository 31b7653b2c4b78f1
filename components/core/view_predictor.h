// Prediction in an arbitrary view: what the predictor process computes each
// frame. Current features (normalised, any camera pose) are mapped to the
// reference view with eq. 2, fed to the appearance predictor, and the
// predicted reference-view appearance is mapped back to the current view with
// the reference-frame depths of the same mapping (the paper's method), or,
// with ManifoldDepthOptions.parallax, with each feature's depth along the
// manifold learned from the camera's own motion (core/phase_depth.h;
// docs/design.md, "Depth along the manifold"): the current features are
// back-projected at the depths the predicted phase implies, and the predicted
// appearance at tau is put back at the depths of phi(tau).
//
// Not thread-safe; holds a pointer to the model, which must outlive it.
#pragma once

#include <optional>

#include <Eigen/Core>

#include "core/appearance_model.h"
#include "core/camera.h"
#include "core/phase_depth.h"
#include "core/status.h"

namespace nrmc {

class ViewPredictor {
 public:
  ViewPredictor(const AppearanceModel* model, PhaseTrackerOptions options, const Pose& reference_pose,
                ManifoldDepthOptions depth = {.parallax = false});

  // Observes features `xy` with depths `depth` (the partial 3-D model's, or a
  // sensor's) seen at time t from T_cw.
  // Errors: sizes, non-finite values, non-positive depths, a mapped point
  // behind the reference camera.
  Result<Observation> Observe(const Eigen::Matrix2Xd& xy, const Eigen::VectorXd& depth, const Pose& T_cw, double t);
  // Observes a reference-view appearance directly (the camera is at the reference pose).
  Result<Observation> ObserveReference(const Eigen::VectorXd& appearance, double t);

  // Predicted features at time t seen from T_cw (normalised).
  // Errors: no observation yet, a point behind that camera.
  Result<Eigen::Matrix2Xd> PredictInView(double t, const Pose& T_cw) const;
  // The object-caused feature displacement over [t0, t1] seen from a camera
  // held at T_cw, divided by t1 - t0 (normalised units per second): the
  // feed-forward s_obj' of the control law.
  Result<Eigen::VectorXd> FeatureVelocity(double t0, double t1, const Pose& T_cw) const;

  const AppearancePredictor& predictor() const { return predictor_; }
  AppearancePredictor& mutable_predictor() { return predictor_; }
  // The last observation mapped to the reference view.
  const Eigen::VectorXd& reference_appearance() const { return reference_appearance_; }
  // Takes over the depth along the manifold learned by `other` (a model update
  // keeps the phase origin and the reference pose, so the depths still apply).
  void InheritDepth(const ViewPredictor& other) {
    if (depth_options_.parallax && other.phase_depth_) phase_depth_ = other.phase_depth_;
  }
  // Reference-camera depths at a phase: along the manifold, or the last observation's.
  Eigen::VectorXd ReferenceDepthAt(double phase) const;

 private:
  AppearancePredictor predictor_;
  Pose reference_pose_;
  Eigen::VectorXd reference_appearance_;
  Eigen::VectorXd reference_depth_;  // of the last observation, in the reference camera
  ManifoldDepthOptions depth_options_;
  std::optional<PhaseDepth> phase_depth_;  // with parallax, from the first observation with depths
};

}  // namespace nrmc
