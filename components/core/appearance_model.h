// The learned appearance model (subspace + manifold) and the predictor that
// uses it: project an observed reference-view appearance onto the manifold,
// track its phase, and predict the appearance and its velocity ahead.
//
// This is what the manifold learner computes and the predictor process runs.
// AppearanceModel is immutable (thread-compatible); AppearancePredictor is
// not thread-safe and must outlive nothing but its model pointer.
#pragma once

#include <Eigen/Core>

#include "core/manifold.h"
#include "core/status.h"
#include "core/subspace.h"

namespace nrmc {

struct AppearanceModel {
  Subspace subspace;
  Manifold manifold;
};

struct LearnOptions {
  // Theta = 0.99 plus a residual floor of 2.5e-5 (normalised; 0.02 px at f = 800):
  // prediction must be sub-pixel, and energy alone does not guarantee it. The
  // floor stops at 10x the estimated noise level, so noisy data do not buy noise.
  PcaOptions pca{0.99, 2.5e-5, 10.0, 0};
  ManifoldOptions manifold;
};

// Learns the model from training appearances (2N x M, reference view,
// normalised coordinates) sampled every dt seconds.
Result<AppearanceModel> LearnAppearanceModel(const Eigen::MatrixXd& appearances, double dt,
                                             const LearnOptions& options);

struct Observation {
  double phase = 0;            // tracked phase after this frame
  double measured_phase = 0;   // projection of this frame alone
  double manifold_distance = 0;    // ||c - g(phi*)||
  double subspace_residual = 0;    // ||(a - mu) - E_k c||
};

class AppearancePredictor {
 public:
  AppearancePredictor(const AppearanceModel* model, PhaseTrackerOptions options);

  // Feeds a reference-view appearance seen at time t. Errors: wrong size,
  // non-finite values.
  Result<Observation> Observe(const Eigen::VectorXd& appearance, double t);
  bool ready() const { return tracker_.acquired(); }
  // Predicted appearance at time t (normally t = last observation + h):
  // a = mu + E_k g(phi(t)).
  Eigen::VectorXd PredictAppearance(double t) const;
  // Appearance velocity due to the object at time t: E_k g'(phi) omega.
  Eigen::VectorXd PredictVelocity(double t) const;
  const PhaseTracker& tracker() const { return tracker_; }
  const AppearanceModel& model() const { return *model_; }

 private:
  const AppearanceModel* model_;
  PhaseTracker tracker_;
};

}  // namespace nrmc
