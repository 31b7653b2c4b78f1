#include "core/motion.h"

#include <cmath>
#include <memory>
#include <string>

#include <Eigen/Geometry>

#include "core/random.h"

namespace nrmc {
namespace {

constexpr double kTwoPi = 2.0 * M_PI;

Status OutOfRange(const std::string& field, double value, const std::string& range) {
  return Status::InvalidArgument("motion." + field + " = " + std::to_string(value) +
                                 " is out of range (" + range + ")");
}

// Rigid sway theta(t) = A sin(2 pi f t) about an axis through a pivot.
struct Sway {
  Eigen::Vector3d pivot, axis;
  double amplitude_rad, frequency_hz;
  double Angle(double t) const { return amplitude_rad * std::sin(kTwoPi * frequency_hz * t); }
  double Rate(double t) const {
    return amplitude_rad * kTwoPi * frequency_hz * std::cos(kTwoPi * frequency_hz * t);
  }
  Eigen::Matrix3d Rotation(double t) const { return Eigen::AngleAxisd(Angle(t), axis).toRotationMatrix(); }
};

class Oscillatory final : public MotionModel {
 public:
  Oscillatory(Eigen::Matrix3Xd rest, Sway sway) : MotionModel(std::move(rest)), sway_(sway) {}
  const std::string& kind() const override { static const std::string k = "oscillatory"; return k; }
  Eigen::Matrix3Xd Points(double t) const override {
    return (sway_.Rotation(t) * (rest_.colwise() - sway_.pivot)).colwise() + sway_.pivot;
  }
  Eigen::Matrix3Xd Velocities(double t) const override {
    const Eigen::Matrix3Xd arm = Points(t).colwise() - sway_.pivot;
    Eigen::Matrix3Xd v(3, arm.cols());
    const Eigen::Vector3d w = sway_.axis * sway_.Rate(t);
    for (Eigen::Index i = 0; i < arm.cols(); ++i) v.col(i) = w.cross(arm.col(i));
    return v;
  }
  double NominalPeriod() const override { return 1.0 / sway_.frequency_hz; }

 private:
  Sway sway_;
};

// Scaling about the centre: P = c + s(t) (P0 - c), with s = 1 + a sin + n(t).
class Throbbing final : public MotionModel {
 public:
  Throbbing(Eigen::Matrix3Xd rest, const MotionConfig& m, Eigen::Vector3d center)
      : MotionModel(std::move(rest)), m_(m), center_(center) {
    const double signal_power = 0.5 * m.scale_amplitude * m.scale_amplitude;
    noise_sigma_ = std::sqrt(signal_power / std::pow(10.0, m.snr_db / 10.0));
  }
  const std::string& kind() const override { static const std::string k = "throbbing"; return k; }
  Eigen::Matrix3Xd Points(double t) const override {
    return ((rest_.colwise() - center_) * Scale(t)).colwise() + center_;
  }
  Eigen::Matrix3Xd Velocities(double t) const override { return (rest_.colwise() - center_) * ScaleRate(t); }
  double NominalPeriod() const override { return 1.0 / m_.frequency_hz; }

 private:
  // Noise sample k (white, unit variance) for grid index k (may be negative).
  double Sample(int64_t k) const { return GaussianAt(m_.seed, static_cast<uint64_t>(k) + (1ull << 62)); }
  void Grid(double t, int64_t* k, double* frac) const {
    const double x = t * m_.noise_rate_hz;
    const double fl = std::floor(x);
    *k = static_cast<int64_t>(fl);
    *frac = x - fl;
  }
  double Scale(double t) const {
    int64_t k; double f;
    Grid(t, &k, &f);
    const double n = noise_sigma_ * ((1 - f) * Sample(k) + f * Sample(k + 1));
    return 1.0 + m_.scale_amplitude * std::sin(kTwoPi * m_.frequency_hz * t) + n;
  }
  double ScaleRate(double t) const {
    int64_t k; double f;
    Grid(t, &k, &f);
    const double dn = noise_sigma_ * (Sample(k + 1) - Sample(k)) * m_.noise_rate_hz;
    return m_.scale_amplitude * kTwoPi * m_.frequency_hz * std::cos(kTwoPi * m_.frequency_hz * t) + dn;
  }
  MotionConfig m_;
  Eigen::Vector3d center_;
  double noise_sigma_ = 0;
};

// Heart: contraction h(phi) with three harmonics of a heart phase whose rate
// varies slowly (f_h (1 + e sin(2 pi f_v t + psi))), plus respiration, a
// translation at its own frequency. The two are incommensurate in general.
// Respiration also modulates the beat: q(t) = (1 + m r(t)) h(phi(t)) with
// r = sin(2 pi f_r t + psi_r) the respiration's normalised position; the
// contraction scales the shape about its centre by 1 + A q, and a torsion
// (the ventricle's wringing) turns each point about the centre's z axis by
// tau q eta_i, eta_i its rest height relative to the half size: the top
// and the bottom turn opposite ways, a non-rigid deformation
// (docs/design.md, "Motion models").
class Cardiac final : public MotionModel {
 public:
  Cardiac(Eigen::Matrix3Xd rest, const MotionConfig& m, Eigen::Vector3d center, double half_size)
      : MotionModel(std::move(rest)), m_(m), center_(center) {
    for (int k = 0; k < 3; ++k) harmonic_phase_[k] = kTwoPi * UniformAt(m.seed, 100 + k);
    variability_phase_ = kTwoPi * UniformAt(m.seed, 200);
    respiration_phase_ = kTwoPi * UniformAt(m.seed, 201);
    respiration_dir_ = Eigen::Vector3d(0, 1, 0.5).normalized();
    arm_ = rest_.colwise() - center_;
    eta_ = arm_.row(1).transpose() / half_size;
    twist_rad_ = m.heart_twist_deg * kTwoPi / 360.0;
  }
  const std::string& kind() const override { static const std::string k = "cardiac"; return k; }
  Eigen::Matrix3Xd Points(double t) const override {
    const double q = Beat(t), scale = 1.0 + m_.heart_scale_amplitude * q;
    const Eigen::Vector3d shift = center_ + respiration_dir_ * Respiration(t);
    Eigen::Matrix3Xd p(3, rest_.cols());
    for (Eigen::Index i = 0; i < rest_.cols(); ++i) p.col(i) = shift + Twist(twist_rad_ * q * eta_(i)) * arm_.col(i) * scale;
    return p;
  }
  Eigen::Matrix3Xd Velocities(double t) const override {
    const double q = Beat(t), dq = BeatRate(t);
    const double scale = 1.0 + m_.heart_scale_amplitude * q, dscale = m_.heart_scale_amplitude * dq;
    const Eigen::Vector3d dshift = respiration_dir_ * RespirationRate(t);
    Eigen::Matrix3Xd v(3, rest_.cols());
    for (Eigen::Index i = 0; i < rest_.cols(); ++i) {
      const double angle = twist_rad_ * q * eta_(i), dangle = twist_rad_ * dq * eta_(i);
      const Eigen::Vector3d turned = Twist(angle) * arm_.col(i);
      // d/dt R_z(angle) a = angle' z x (R_z a).
      const Eigen::Vector3d dturned(-turned.y() * dangle, turned.x() * dangle, 0);
      v.col(i) = dshift + dturned * scale + turned * dscale;
    }
    return v;
  }
  double NominalPeriod() const override { return 1.0 / m_.heart_rate_hz; }

 private:
  static constexpr double kVariabilityHz = 0.1;
  static constexpr double kWeights[3] = {1.0, 0.5, 0.25};
  static Eigen::Matrix3d Twist(double angle) {
    return Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  }
  double HeartPhase(double t) const {
    const double wv = kTwoPi * kVariabilityHz;
    return m_.heart_rate_hz * (t - m_.heart_rate_variability / wv * std::cos(wv * t + variability_phase_));
  }
  double HeartRate(double t) const {
    return m_.heart_rate_hz * (1.0 + m_.heart_rate_variability *
                                         std::sin(kTwoPi * kVariabilityHz * t + variability_phase_));
  }
  // The beat h(phi) normalised to about [-1, 1].
  double Heart(double t) const {
    const double phi = HeartPhase(t);
    double h = 0;
    for (int k = 0; k < 3; ++k) h += kWeights[k] * std::sin(kTwoPi * (k + 1) * phi + harmonic_phase_[k]);
    return h / 1.75;
  }
  double HeartDerivative(double t) const {
    const double phi = HeartPhase(t);
    double dh = 0;
    for (int k = 0; k < 3; ++k)
      dh += kWeights[k] * kTwoPi * (k + 1) * std::cos(kTwoPi * (k + 1) * phi + harmonic_phase_[k]);
    return dh / 1.75 * HeartRate(t);
  }
  double Breath(double t) const { return std::sin(kTwoPi * m_.respiration_hz * t + respiration_phase_); }
  double BreathRate(double t) const {
    return kTwoPi * m_.respiration_hz * std::cos(kTwoPi * m_.respiration_hz * t + respiration_phase_);
  }
  double Beat(double t) const { return (1.0 + m_.respiration_modulation * Breath(t)) * Heart(t); }
  double BeatRate(double t) const {
    return m_.respiration_modulation * BreathRate(t) * Heart(t) +
           (1.0 + m_.respiration_modulation * Breath(t)) * HeartDerivative(t);
  }
  double Respiration(double t) const { return m_.respiration_amplitude_m * Breath(t); }
  double RespirationRate(double t) const { return m_.respiration_amplitude_m * BreathRate(t); }
  MotionConfig m_;
  Eigen::Vector3d center_;
  Eigen::Matrix3Xd arm_;  // rest shape about the centre
  Eigen::VectorXd eta_;   // rest height / half size
  double twist_rad_ = 0;
  double harmonic_phase_[3] = {0, 0, 0};
  double variability_phase_ = 0, respiration_phase_ = 0;
  Eigen::Vector3d respiration_dir_;
};

// A sway (half the oscillatory amplitude) of a sheet carrying a travelling
// wave w_i(t) = A sin(2 pi f t - 2 pi x_i / L) along a fixed direction: points
// at different x move differently, so no rigid motion explains the whole.
class NonRigid final : public MotionModel {
 public:
  NonRigid(Eigen::Matrix3Xd rest, const MotionConfig& m, Sway sway, Eigen::Vector3d center)
      : MotionModel(std::move(rest)), m_(m), sway_(sway), center_(center),
        wave_dir_(Eigen::Vector3d(0.5, 0.6, 1.0).normalized()) {}
  const std::string& kind() const override { static const std::string k = "nonrigid"; return k; }
  Eigen::Matrix3Xd Points(double t) const override {
    return (sway_.Rotation(t) * (Deformed(t).colwise() - sway_.pivot)).colwise() + sway_.pivot;
  }
  Eigen::Matrix3Xd Velocities(double t) const override {
    const Eigen::Matrix3d r = sway_.Rotation(t);
    const Eigen::Vector3d w = sway_.axis * sway_.Rate(t);
    const Eigen::Matrix3Xd arm = r * (Deformed(t).colwise() - sway_.pivot);
    Eigen::Matrix3Xd v(3, rest_.cols());
    for (Eigen::Index i = 0; i < rest_.cols(); ++i)
      v.col(i) = w.cross(arm.col(i)) + r * wave_dir_ * WaveRate(t, i);
    return v;
  }
  double NominalPeriod() const override { return 1.0 / m_.frequency_hz; }

 private:
  double WavePhase(double t, Eigen::Index i) const {
    return kTwoPi * (m_.frequency_hz * t - (rest_(0, i) - center_.x()) / m_.wave_length_m);
  }
  double WaveRate(double t, Eigen::Index i) const {
    return m_.wave_amplitude_m * kTwoPi * m_.frequency_hz * std::cos(WavePhase(t, i));
  }
  Eigen::Matrix3Xd Deformed(double t) const {
    Eigen::Matrix3Xd p = rest_;
    for (Eigen::Index i = 0; i < p.cols(); ++i)
      p.col(i) += wave_dir_ * m_.wave_amplitude_m * std::sin(WavePhase(t, i));
    return p;
  }
  MotionConfig m_;
  Sway sway_;
  Eigen::Vector3d center_, wave_dir_;
};

// The change's blend S(t) (C1 smoothstep over the transition), its rate and
// the warped clock tau(t) = integral of 1 + (f - 1) S (closed form: the
// integral of 3u^2 - 2u^3 is u^3 - u^4 / 2, 1/2 over the whole transition).
struct ChangeSchedule {
  double at, transition, frequency_scale;
  // u in [0, 1]; a zero-length transition is a step just after `at`.
  double Progress(double t) const {
    if (t <= at) return 0;
    if (transition <= 0 || t >= at + transition) return 1;
    return (t - at) / transition;
  }
  double Blend(double t) const {
    const double u = Progress(t);
    return u * u * (3 - 2 * u);
  }
  double BlendRate(double t) const {
    if (transition <= 0 || t <= at || t >= at + transition) return 0;
    const double u = Progress(t);
    return 6 * u * (1 - u) / transition;
  }
  double Clock(double t) const {
    if (t <= at) return t;
    if (t < at + transition) {
      const double u = Progress(t);
      return t + (frequency_scale - 1) * transition * (u * u * u - 0.5 * u * u * u * u);
    }
    return at + 0.5 * transition * (1 + frequency_scale) + frequency_scale * (t - at - transition);
  }
  double ClockRate(double t) const { return 1 + (frequency_scale - 1) * Blend(t); }
};

// P = R + s (B(tau) - R) + b cos(2 pi tau / T0) (R - c) around a base model B
// (MotionChange in motion.h). Before the change it returns the base's own
// numbers, so a run is bit-identical to the unchanged motion until at_s.
class ChangedMotion final : public MotionModel {
 public:
  ChangedMotion(std::unique_ptr<MotionModel> base, const MotionChange& change, const Eigen::Vector3d& centroid)
      : MotionModel(base->rest_shape()),
        base_(std::move(base)),
        change_(change),
        schedule_{change.at_s, change.transition_s, change.frequency_scale},
        breathing_(rest_.colwise() - centroid) {}
  const std::string& kind() const override { return base_->kind(); }
  Eigen::Matrix3Xd Points(double t) const override {
    if (t <= change_.at_s) return base_->Points(t);
    const double blend = schedule_.Blend(t);
    const double tau = schedule_.Clock(t);
    const double s = 1 + (change_.amplitude_scale - 1) * blend;
    const double b = change_.new_mode_amplitude * blend;
    return rest_ + s * (base_->Points(tau) - rest_) + b * std::cos(kTwoPi * tau / base_->NominalPeriod()) * breathing_;
  }
  Eigen::Matrix3Xd Velocities(double t) const override {
    if (t <= change_.at_s) return base_->Velocities(t);
    const double blend = schedule_.Blend(t), blend_rate = schedule_.BlendRate(t);
    const double tau = schedule_.Clock(t), tau_rate = schedule_.ClockRate(t);
    const double s = 1 + (change_.amplitude_scale - 1) * blend;
    const double s_rate = (change_.amplitude_scale - 1) * blend_rate;
    const double b = change_.new_mode_amplitude * blend;
    const double b_rate = change_.new_mode_amplitude * blend_rate;
    const double w = kTwoPi / base_->NominalPeriod();
    const double mode_rate = b_rate * std::cos(w * tau) - b * std::sin(w * tau) * w * tau_rate;
    return s_rate * (base_->Points(tau) - rest_) + (s * tau_rate) * base_->Velocities(tau) + mode_rate * breathing_;
  }
  // The base's period: the one before the change (see MotionModel).
  double NominalPeriod() const override { return base_->NominalPeriod(); }

 private:
  std::unique_ptr<MotionModel> base_;
  MotionChange change_;
  ChangeSchedule schedule_;
  Eigen::Matrix3Xd breathing_;  // R - centroid(R): the new mode's shape
};

Status ValidateChange(const MotionChange& c) {
  if (!std::isfinite(c.at_s)) return OutOfRange("change.at_s", c.at_s, "finite; < 0: no change");
  if (!(c.transition_s >= 0) || !std::isfinite(c.transition_s))
    return OutOfRange("change.transition_s", c.transition_s, "finite, >= 0 s");
  if (!(c.amplitude_scale > 0) || !std::isfinite(c.amplitude_scale))
    return OutOfRange("change.amplitude_scale", c.amplitude_scale, "finite, > 0");
  if (!(c.frequency_scale > 0) || !std::isfinite(c.frequency_scale))
    return OutOfRange("change.frequency_scale", c.frequency_scale, "finite, > 0");
  if (!(c.new_mode_amplitude >= 0 && c.new_mode_amplitude < 1))
    return OutOfRange("change.new_mode_amplitude", c.new_mode_amplitude, "0 <= b < 1");
  return Status::Ok();
}

Status Validate(const MotionConfig& m) {
  auto finite_positive = [](double v) { return std::isfinite(v) && v > 0; };
  if (!finite_positive(m.frequency_hz) || m.frequency_hz > 100) return OutOfRange("frequency_hz", m.frequency_hz, "0 < f <= 100");
  if (!(m.amplitude_deg >= 0 && m.amplitude_deg <= 80)) return OutOfRange("amplitude_deg", m.amplitude_deg, "0..80");
  if (!std::isfinite(m.axis_w.norm()) || m.axis_w.norm() < 1e-9)
    return Status::InvalidArgument("motion.axis_w must be a finite non-zero vector");
  if (!std::isfinite(m.pivot_offset_m.norm())) return Status::InvalidArgument("motion.pivot_offset_m must be finite");
  if (!(m.scale_amplitude >= 0 && m.scale_amplitude <= 0.5)) return OutOfRange("scale_amplitude", m.scale_amplitude, "0..0.5");
  if (!(m.snr_db >= -10 && m.snr_db <= 300)) return OutOfRange("snr_db", m.snr_db, "-10..300 dB");
  if (!finite_positive(m.noise_rate_hz) || m.noise_rate_hz > 1e5) return OutOfRange("noise_rate_hz", m.noise_rate_hz, "0 < r <= 1e5");
  if (!finite_positive(m.heart_rate_hz) || m.heart_rate_hz > 10) return OutOfRange("heart_rate_hz", m.heart_rate_hz, "0 < f <= 10");
  if (!(m.heart_rate_variability >= 0 && m.heart_rate_variability < 0.5)) return OutOfRange("heart_rate_variability", m.heart_rate_variability, "0..0.5");
  if (!(m.heart_scale_amplitude >= 0 && m.heart_scale_amplitude <= 0.5)) return OutOfRange("heart_scale_amplitude", m.heart_scale_amplitude, "0..0.5");
  if (!finite_positive(m.respiration_hz) || m.respiration_hz > 5) return OutOfRange("respiration_hz", m.respiration_hz, "0 < f <= 5");
  if (!(m.respiration_amplitude_m >= 0 && m.respiration_amplitude_m <= 0.5)) return OutOfRange("respiration_amplitude_m", m.respiration_amplitude_m, "0..0.5 m");
  if (!(m.respiration_modulation >= 0 && m.respiration_modulation <= 1)) return OutOfRange("respiration_modulation", m.respiration_modulation, "0..1");
  if (!(m.heart_twist_deg >= 0 && m.heart_twist_deg <= 45)) return OutOfRange("heart_twist_deg", m.heart_twist_deg, "0..45 deg");
  if (!(m.wave_amplitude_m >= 0 && m.wave_amplitude_m <= 0.5)) return OutOfRange("wave_amplitude_m", m.wave_amplitude_m, "0..0.5 m");
  if (!finite_positive(m.wave_length_m)) return OutOfRange("wave_length_m", m.wave_length_m, "> 0");
  return ValidateChange(m.change);
}

}  // namespace

const std::vector<std::string>& MotionKinds() {
  static const std::vector<std::string> kinds = {"oscillatory", "throbbing", "cardiac", "nonrigid"};
  return kinds;
}

Result<Eigen::Matrix3Xd> MakeRestShape(const ObjectConfig& object) {
  if (object.num_points < 3)
    return Status::InvalidArgument("object.num_points = " + std::to_string(object.num_points) +
                                   ": at least 3 points are needed");
  if (!(object.size_m > 0 && std::isfinite(object.size_m)))
    return Status::InvalidArgument("object.size_m must be finite and > 0");
  if (!std::isfinite(object.center_w.norm())) return Status::InvalidArgument("object.center_w must be finite");
  // A near-square grid filled row by row; N = 4 gives the square's corners.
  const int cols = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(object.num_points))));
  const int rows = (object.num_points + cols - 1) / cols;
  Eigen::Matrix3Xd p(3, object.num_points);
  for (int i = 0; i < object.num_points; ++i) {
    const int r = i / cols, c = i % cols;
    const double x = cols > 1 ? (static_cast<double>(c) / (cols - 1) - 0.5) * object.size_m : 0.0;
    const double y = rows > 1 ? (static_cast<double>(r) / (rows - 1) - 0.5) * object.size_m : 0.0;
    p.col(i) = object.center_w + Eigen::Vector3d(x, y, 0);
  }
  return p;
}

Result<std::unique_ptr<MotionModel>> MakeMotion(const MotionConfig& m, const ObjectConfig& object) {
  NRMC_RETURN_IF_ERROR(Validate(m));  // before the object's errors, as always
  NRMC_ASSIGN_OR_RETURN(Eigen::Matrix3Xd rest, MakeRestShape(object));
  const Eigen::Vector3d centroid = rest.rowwise().mean();
  return MakeMotionOn(m, object, std::move(rest), centroid);
}

Result<std::unique_ptr<MotionModel>> MakeMotionOn(const MotionConfig& m, const ObjectConfig& object,
                                                  Eigen::Matrix3Xd rest, const Eigen::Vector3d& centroid) {
  NRMC_RETURN_IF_ERROR(Validate(m));
  if (rest.cols() == 0 || !rest.allFinite() || !centroid.allFinite())
    return Status::InvalidArgument("motion: the rest points must be finite and not empty");
  const Eigen::Vector3d center = object.center_w;
  Sway sway{center + m.pivot_offset_m, m.axis_w.normalized(), m.amplitude_deg * M_PI / 180.0, m.frequency_hz};
  std::unique_ptr<MotionModel> model;
  if (m.kind == "oscillatory") {
    model = std::make_unique<Oscillatory>(std::move(rest), sway);
  } else if (m.kind == "throbbing") {
    model = std::make_unique<Throbbing>(std::move(rest), m, center);
  } else if (m.kind == "cardiac") {
    model = std::make_unique<Cardiac>(std::move(rest), m, center, 0.5 * object.size_m);
  } else if (m.kind == "nonrigid") {
    sway.amplitude_rad *= 0.5;
    model = std::make_unique<NonRigid>(std::move(rest), m, sway, center);
  } else {
    std::string known;
    for (const auto& k : MotionKinds()) known += (known.empty() ? "" : ", ") + k;
    return Status::InvalidArgument("motion.kind '" + m.kind + "' is unknown (known: " + known + ")");
  }
  if (m.change.at_s >= 0) model = std::make_unique<ChangedMotion>(std::move(model), m.change, centroid);
  return model;
}

Eigen::Matrix3Xd MeanShape(const MotionModel& motion, double t0, double t1, int samples) {
  Eigen::Matrix3Xd sum = Eigen::Matrix3Xd::Zero(3, motion.size());
  const int n = std::max(samples, 1);
  for (int s = 0; s < n; ++s) sum += motion.Points(t0 + (t1 - t0) * (s + 0.5) / n);
  return sum / n;
}

}  // namespace nrmc
