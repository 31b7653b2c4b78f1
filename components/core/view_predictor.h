// Prediction in an arbitrary view: what the predictor process computes each
// frame. Current features (normalised, any camera pose) are mapped to the
// reference view with eq. 2, fed to the appearance predictor, and the
// predicted reference-view appearance is mapped back to the current view with
// the reference-frame depths of the same mapping.
//
// Not thread-safe; holds a pointer to the model, which must outlive it.
#pragma once

#include <Eigen/Core>

#include "core/appearance_model.h"
#include "core/camera.h"
#include "core/status.h"

namespace nrmc {

class ViewPredictor {
 public:
  ViewPredictor(const AppearanceModel* model, PhaseTrackerOptions options, const Pose& reference_pose);

  // Observes features `xy` with depths `depth` seen at time t from T_cw.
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
  // The last observation mapped to the reference view.
  const Eigen::VectorXd& reference_appearance() const { return reference_appearance_; }

 private:
  AppearancePredictor predictor_;
  Pose reference_pose_;
  Eigen::VectorXd reference_appearance_;
  Eigen::VectorXd reference_depth_;  // of the last observation, in the reference camera
};

}  // namespace nrmc
