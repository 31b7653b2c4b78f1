#include "core/appearance_model.h"

#include <string>

#include "core/camera.h"

namespace nrmc {

Result<AppearanceModel> LearnAppearanceModel(const Eigen::MatrixXd& appearances, double dt,
                                             const LearnOptions& options) {
  if (appearances.rows() % 2 != 0)
    return Status::InvalidArgument("learning: appearance vectors must have 2N entries (got " +
                                   std::to_string(appearances.rows()) + ")");
  if (appearances.rows() < 6)
    return Status::InvalidArgument("learning: at least 3 points are needed (got " +
                                   std::to_string(appearances.rows() / 2) + ")");
  NRMC_ASSIGN_OR_RETURN(Subspace subspace, FitPca(appearances, options.pca));
  const Eigen::MatrixXd coeffs = subspace.basis.transpose() * (appearances.colwise() - subspace.mean);
  auto manifold = Manifold::Fit(coeffs, dt, options.manifold);
  if (!manifold.ok()) return manifold.status().WithContext("learning");
  return AppearanceModel{std::move(subspace), std::move(manifold).value()};
}

AppearancePredictor::AppearancePredictor(const AppearanceModel* model, PhaseTrackerOptions options)
    : model_(model), tracker_(&model->manifold, options) {}

Result<Observation> AppearancePredictor::Observe(const Eigen::VectorXd& appearance, double t) {
  if (appearance.size() != model_->subspace.dim())
    return Status::InvalidArgument("predictor: appearance has " + std::to_string(appearance.size()) +
                                   " entries, the model expects " + std::to_string(model_->subspace.dim()));
  NRMC_RETURN_IF_ERROR(CheckFinite(appearance, "predictor appearance"));
  if (!std::isfinite(t)) return Status::InvalidArgument("predictor: non-finite time");
  const Eigen::VectorXd c = model_->subspace.Coordinates(appearance);
  const Projection p = tracker_.Update(c, t);
  Observation o;
  o.phase = tracker_.phase();
  o.measured_phase = p.phase;
  o.manifold_distance = p.distance;
  o.subspace_residual = model_->subspace.OutOfSubspaceResidual(appearance);
  return o;
}

Eigen::VectorXd AppearancePredictor::PredictAppearance(double t) const {
  return model_->subspace.Reconstruct(model_->manifold.Eval(tracker_.PhaseAt(t)));
}

Eigen::VectorXd AppearancePredictor::PredictVelocity(double t) const {
  return model_->subspace.basis * model_->manifold.Derivative(tracker_.PhaseAt(t)) * tracker_.rate();
}

}  // namespace nrmc
