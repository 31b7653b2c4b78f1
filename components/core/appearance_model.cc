#include "core/appearance_model.h"

#include <charconv>
#include <cmath>
#include <string>

#include <Eigen/Dense>

#include "core/camera.h"

namespace nrmc {

namespace {

constexpr double kOrthonormalTolerance = 1e-8;  // ||B^T B - I||_F, as IncrementalPca::FromState
constexpr double kRotationTolerance = 1e-6;     // ||R^T R - I||_F, as the DDS pose check

// Shortest text that reads back as the same double ("1e-09", "nan").
std::string Num(double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, r.ptr);
}

Status FiniteEntries(const Eigen::Ref<const Eigen::MatrixXd>& m, const std::string& what, const char* field) {
  for (Eigen::Index i = 0; i < m.size(); ++i)
    if (!std::isfinite(m.data()[i]))
      return Status::InvalidArgument(what + ": " + field + "[" + std::to_string(i) + "] is not finite");
  return Status::Ok();
}

}  // namespace

ModelFields FieldsOf(const AppearanceModel& model) {
  const Subspace& s = model.subspace;
  const Manifold& g = model.manifold;
  ModelFields f{s.mean.size(), s.basis.cols(), g.knots(), s.eigenvalues.size(), s.theta, g.period(), g.fit_rms()};
  if (model.torus) {
    f.torus_knots_fast = model.torus->knots_fast();
    f.torus_knots_slow = model.torus->knots_slow();
    f.torus_period_fast_s = model.torus->period_fast();
    f.torus_period_slow_s = model.torus->period_slow();
    f.torus_fit_rms = model.torus->fit_rms();
  }
  return f;
}

Status CheckModelHeader(const ModelFields& f, const ModelHeader& header, const std::string& what) {
  const auto bad = [&](const std::string& reason) { return Status::InvalidArgument(what + ": " + reason); };
  if (f.dim < 6 || f.dim > kMaxModelDim || f.dim % 2 != 0)
    return bad("dim " + std::to_string(f.dim) + " is not an even number in [6, " + std::to_string(kMaxModelDim) +
               "] (2 per point, at least 3 points)");
  if (f.k < 1 || f.k > f.dim)
    return bad("k " + std::to_string(f.k) + " is not in [1, dim = " + std::to_string(f.dim) + "]");
  if (f.knots < 4 || f.knots > kMaxModelKnots)
    return bad("knots " + std::to_string(f.knots) + " is not in [4, " + std::to_string(kMaxModelKnots) + "]");
  if (header.learned_frames < 2 * static_cast<uint64_t>(f.knots))
    return bad("knots " + std::to_string(f.knots) + " needs learned_frames >= 2 x knots (2 frames per knot), got " +
               std::to_string(header.learned_frames));
  // 64-bit products: hostile dim x k cannot wrap around the length checks.
  if (f.dim * f.k > kMaxModelEntries || f.k * f.knots > kMaxModelEntries)
    return bad("dim " + std::to_string(f.dim) + " x k " + std::to_string(f.k) + " x knots " + std::to_string(f.knots) +
               " is too large");
  const int64_t max_eigenvalues =
      header.learned_frames < static_cast<uint64_t>(f.dim) ? static_cast<int64_t>(header.learned_frames) : f.dim;
  if (f.eigenvalues < f.k || f.eigenvalues > max_eigenvalues)
    return bad("eigenvalues has " + std::to_string(f.eigenvalues) + " values, expected k = " + std::to_string(f.k) +
               " to min(dim, learned_frames) = " + std::to_string(max_eigenvalues));
  if (!(f.theta > 0 && f.theta <= 1)) return bad("theta = " + Num(f.theta) + " is not in (0, 1]");
  if (!(std::isfinite(header.dt) && header.dt > 0)) return bad("dt = " + Num(header.dt) + " is not finite and > 0");
  if (!(std::isfinite(f.period_s) && f.period_s > 0)) return bad("period_s = " + Num(f.period_s) + " is not finite and > 0");
  const double min_period = 2 * header.dt, max_period = static_cast<double>(header.learned_frames) * header.dt;
  if (!(f.period_s >= min_period && f.period_s <= max_period))
    return bad("period_s = " + Num(f.period_s) + " is not in [2 dt, learned_frames x dt] = [" + Num(min_period) + ", " +
               Num(max_period) + "]");
  if (!(std::isfinite(f.fit_rms) && f.fit_rms >= 0)) return bad("fit_rms = " + Num(f.fit_rms) + " is not finite and >= 0");
  if (f.torus_knots_slow != 0 || f.torus_knots_fast != 0) {
    for (const auto& [name, knots] : {std::pair{"torus_knots_fast", f.torus_knots_fast}, std::pair{"torus_knots_slow", f.torus_knots_slow}})
      if (knots < 4 || knots > kMaxModelKnots)
        return bad(std::string(name) + " " + std::to_string(knots) + " is not in [4, " + std::to_string(kMaxModelKnots) + "]");
    const int64_t cells = f.torus_knots_fast * f.torus_knots_slow;
    if (header.learned_frames < 2 * static_cast<uint64_t>(cells))
      return bad("torus knots " + std::to_string(f.torus_knots_fast) + " x " + std::to_string(f.torus_knots_slow) +
                 " need learned_frames >= 2 x their product, got " + std::to_string(header.learned_frames));
    if (f.k * cells > kMaxModelEntries) return bad("k x torus knots is too large");
    for (const auto& [name, period] : {std::pair{"torus_period_fast_s", f.torus_period_fast_s}, std::pair{"torus_period_slow_s", f.torus_period_slow_s}})
      if (!(std::isfinite(period) && period >= min_period && period <= max_period))
        return bad(std::string(name) + " = " + Num(period) + " is not in [2 dt, learned_frames x dt] = [" + Num(min_period) +
                   ", " + Num(max_period) + "]");
    if (!(std::isfinite(f.torus_fit_rms) && f.torus_fit_rms >= 0))
      return bad("torus_fit_rms = " + Num(f.torus_fit_rms) + " is not finite and >= 0");
  }
  const Eigen::Matrix3d r = header.reference_pose.linear();
  const Eigen::Vector3d t = header.reference_pose.translation();
  if (!r.allFinite()) return bad("reference_pose.rotation is not finite");
  if (!t.allFinite()) return bad("reference_pose.translation is not finite");
  const double rot = (r.transpose() * r - Eigen::Matrix3d::Identity()).norm(), det = r.determinant();
  if (!(rot <= kRotationTolerance) || !(det > 0))
    return bad("reference_pose.rotation is not a rotation matrix (||R^T R - I||_F = " + Num(rot) + ", det = " +
               Num(det) + ")");
  return Status::Ok();
}

Status ValidateModel(const AppearanceModel& model, const ModelHeader& header, const std::string& what) {
  const auto bad = [&](const std::string& reason) { return Status::InvalidArgument(what + ": " + reason); };
  const Subspace& s = model.subspace;
  const Manifold& g = model.manifold;
  NRMC_RETURN_IF_ERROR(CheckModelHeader(FieldsOf(model), header, what));
  if (s.basis.rows() != s.mean.size())
    return bad("basis has " + std::to_string(s.basis.rows()) + " rows, expected dim = " + std::to_string(s.dim()));
  if (g.dim() != s.k())
    return bad("control_points have dimension " + std::to_string(g.dim()) + ", expected k = " + std::to_string(s.k()));
  NRMC_RETURN_IF_ERROR(FiniteEntries(s.mean, what, "mean"));
  NRMC_RETURN_IF_ERROR(FiniteEntries(s.basis, what, "basis"));
  NRMC_RETURN_IF_ERROR(FiniteEntries(s.eigenvalues, what, "eigenvalues"));
  NRMC_RETURN_IF_ERROR(FiniteEntries(g.control_points(), what, "control_points"));
  if (model.torus) {
    if (model.torus->dim() != s.k())
      return bad("torus_control_points have dimension " + std::to_string(model.torus->dim()) + ", expected k = " +
                 std::to_string(s.k()));
    NRMC_RETURN_IF_ERROR(FiniteEntries(model.torus->control_points(), what, "torus_control_points"));
  }
  for (Eigen::Index i = 0; i < s.eigenvalues.size(); ++i) {
    if (s.eigenvalues(i) < 0)
      return bad("eigenvalues[" + std::to_string(i) + "] = " + Num(s.eigenvalues(i)) + " is negative");
    if (i > 0 && s.eigenvalues(i) > s.eigenvalues(i - 1))
      return bad("eigenvalues are not descending at index " + std::to_string(i));
  }
  const double ortho = (s.basis.transpose() * s.basis - Eigen::MatrixXd::Identity(s.k(), s.k())).norm();
  if (!(ortho <= kOrthonormalTolerance)) return bad("basis is not orthonormal (||B^T B - I||_F = " + Num(ortho) + ")");
  return Status::Ok();
}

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
  if (options.rhythms == 2) {
    TorusOptions to = options.torus;
    to.min_period_s = options.manifold.min_period_s;
    to.max_period_s = options.manifold.max_period_s;
    auto torus = TorusManifold::Fit(coeffs, dt, to);
    if (!torus.ok()) return torus.status().WithContext("learning");
    auto manifold = Manifold::Fit(coeffs, dt, options.manifold, torus->period_fast());
    if (!manifold.ok()) return manifold.status().WithContext("learning");
    return AppearanceModel{std::move(subspace), std::move(manifold).value(), std::move(torus).value()};
  }
  if (options.rhythms != 1)
    return Status::InvalidArgument("learning: rhythms = " + std::to_string(options.rhythms) + " (1 or 2)");
  auto manifold = Manifold::Fit(coeffs, dt, options.manifold);
  if (!manifold.ok()) return manifold.status().WithContext("learning");
  return AppearanceModel{std::move(subspace), std::move(manifold).value(), std::nullopt};
}

AppearancePredictor::AppearancePredictor(const AppearanceModel* model, PhaseTrackerOptions options)
    : model_(model), tracker_(&model->manifold, options) {
  if (model->torus) two_.emplace(&*model->torus, options);
}

Result<Observation> AppearancePredictor::Observe(const Eigen::VectorXd& appearance, double t) {
  if (appearance.size() != model_->subspace.dim())
    return Status::InvalidArgument("predictor: appearance has " + std::to_string(appearance.size()) +
                                   " entries, the model expects " + std::to_string(model_->subspace.dim()));
  NRMC_RETURN_IF_ERROR(CheckFinite(appearance, "predictor appearance"));
  if (!std::isfinite(t)) return Status::InvalidArgument("predictor: non-finite time");
  const Eigen::VectorXd c = model_->subspace.Coordinates(appearance);
  if (fourier_) {
    const double distance = (appearance - fourier_->Predict(t)).norm();  // against the prediction for t
    NRMC_RETURN_IF_ERROR(fourier_->Observe(appearance, t));
    Observation o;
    o.phase = o.measured_phase = fourier_->phase_fast(t);
    o.manifold_distance = distance;
    o.subspace_residual = model_->subspace.OutOfSubspaceResidual(appearance);
    return o;
  }
  const Projection p = two_ ? two_->Update(c, t) : tracker_.Update(c, t);
  Observation o;
  o.phase = phase();
  o.measured_phase = p.phase;
  o.manifold_distance = p.distance;
  o.subspace_residual = model_->subspace.OutOfSubspaceResidual(appearance);
  return o;
}

Eigen::VectorXd AppearancePredictor::PredictAppearance(double t) const {
  if (fourier_) return fourier_->Predict(t);
  if (two_) {
    const Eigen::Vector2d p = two_->PhasesAt(t);
    return model_->subspace.Reconstruct(model_->torus->Eval(p(0), p(1)));
  }
  return model_->subspace.Reconstruct(model_->manifold.Eval(tracker_.PhaseAt(t)));
}

Eigen::VectorXd AppearancePredictor::PredictVelocity(double t) const {
  if (fourier_) return fourier_->PredictVelocity(t);
  if (two_) {
    const Eigen::Vector2d p = two_->PhasesAt(t);
    Eigen::MatrixXd jac;
    model_->torus->EvalWithJacobian(p(0), p(1), &jac);
    return model_->subspace.basis * (jac * two_->rates());
  }
  return model_->subspace.basis * model_->manifold.Derivative(tracker_.PhaseAt(t)) * tracker_.rate();
}

}  // namespace nrmc
