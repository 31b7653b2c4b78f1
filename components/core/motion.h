// Motion models of the simulated object: the 3-D points (world frame) at time
// t and their exact time derivative (the oracle controller needs it).
//
// Each model is a pure function of (parameters, seed, t): sampling order does
// not matter, so runs are reproducible. Models: oscillatory sway about a pivot,
// throbbing (sinusoidal scaling + white Gaussian noise at a given SNR),
// cardiac (heartbeat with harmonics + respiration + rate variability) and a
// truly non-rigid deformation (a sway plus a travelling wave, so points move
// differently and only the best rigid fit is cancellable). Any of them can
// change mid-run (MotionChange: amplitude, frequency, a new deformation mode
// blending in over a transition), the "object's motion changed" scenario the
// incremental model update exists for. Immutable after construction; safe to
// share between threads.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/status.h"

namespace nrmc {

// The object's rest shape: N points on a planar square grid facing the
// reference camera (N = 4 gives the corners of the square).
struct ObjectConfig {
  int num_points = 4;
  double size_m = 0.2;                                    // side of the square
  Eigen::Vector3d center_w = Eigen::Vector3d(0, 0, 1.0);  // 1 m ahead of the reference camera
};

// A change of the motion at run time. With R the rest shape, B(t) the base
// model, T0 its nominal period, c the centroid of R and S(u) = 3u^2 - 2u^3 the
// C1 smoothstep of u = (t - at_s) / transition_s clamped to [0, 1]:
//   P(t) = R + s(t) (B(tau(t)) - R) + b(t) cos(2 pi tau(t) / T0) (R - c),
//   s = 1 + (amplitude_scale - 1) S,  b = new_mode_amplitude S,
//   tau' = 1 + (frequency_scale - 1) S,  tau(t) = t before at_s (closed form).
// cos = sin(. + pi/2): the new mode is in quadrature with a sinusoidal base,
// so it adds a direction to the appearance data rather than rescaling one.
// The velocities are exact (chain rule). transition_s = 0 is a step (P jumps).
struct MotionChange {
  double at_s = -1;               // < 0: no change; else the change starts at this time (s)
  double transition_s = 1.0;      // the change blends in over this long (smoothstep, C1), >= 0
  double amplitude_scale = 1.0;   // displacement from the rest shape scaled by this (1.5 = +50 %), > 0
  double frequency_scale = 1.0;   // the motion's clock runs at this rate afterwards (0.8 = -20 %), > 0
  double new_mode_amplitude = 0;  // in [0, 1): relative breathing scale about the centroid, at the
                                  // (changed) motion frequency, in quadrature
};

struct MotionConfig {
  std::string kind = "oscillatory";  // oscillatory | throbbing | cardiac | nonrigid
  uint64_t seed = 1;
  double frequency_hz = 0.5;  // oscillatory/throbbing/nonrigid: motion frequency
  // oscillatory: sway about `pivot_offset_m` (from the object centre) around `axis_w`.
  double amplitude_deg = 20.0;
  Eigen::Vector3d pivot_offset_m = Eigen::Vector3d(0, 0.5, 0);  // 0.5 m below the centre (y down)
  Eigen::Vector3d axis_w = Eigen::Vector3d(0.25, 0, 1.0);        // mostly in the image plane
  // throbbing: scale 1 + a sin(2 pi f t) + n(t); n white Gaussian, sampled at
  // noise_rate_hz and linearly interpolated, with power (a^2/2) / 10^(snr_db/10).
  double scale_amplitude = 0.1;
  double snr_db = 10.0;
  double noise_rate_hz = 100.0;
  // cardiac: heart rate with variability, harmonics, respiration.
  double heart_rate_hz = 1.2;
  double heart_rate_variability = 0.05;  // relative amplitude of the slow rate modulation
  double heart_scale_amplitude = 0.08;   // contraction (relative scale)
  double respiration_hz = 0.25;
  double respiration_amplitude_m = 0.02;
  double respiration_modulation = 0.3;   // the beat's amplitude is scaled by 1 + this x respiration (0..1)
  double heart_twist_deg = 0.5;          // torsion of the contraction (non-rigid), at the top/bottom edge (deg)
  // nonrigid: travelling-wave amplitude (m) and wavelength (m) on top of a sway.
  double wave_amplitude_m = 0.02;
  double wave_length_m = 0.4;
  // Any kind: a change of the motion mid-run (none by default).
  MotionChange change;
};

class MotionModel {
 public:
  virtual ~MotionModel() = default;
  virtual const std::string& kind() const = 0;
  // Points at time t (3 x N, world frame).
  virtual Eigen::Matrix3Xd Points(double t) const = 0;
  // dPoints/dt at time t (3 x N).
  virtual Eigen::Matrix3Xd Velocities(double t) const = 0;
  // The fundamental period of the motion in seconds (nominal; cardiac: heartbeat).
  // With a MotionChange it stays the base model's (the period before the
  // change): after it the period is NominalPeriod() / change.frequency_scale.
  virtual double NominalPeriod() const = 0;
  int size() const { return static_cast<int>(rest_.cols()); }
  const Eigen::Matrix3Xd& rest_shape() const { return rest_; }

 protected:
  explicit MotionModel(Eigen::Matrix3Xd rest) : rest_(std::move(rest)) {}
  Eigen::Matrix3Xd rest_;
};

// The rest shape of an object. Errors: fewer than 3 points, non-positive size.
Result<Eigen::Matrix3Xd> MakeRestShape(const ObjectConfig& object);

// Builds a motion model (wrapped in the change when motion.change.at_s >= 0;
// kind() stays the base kind). Errors: unknown kind, out-of-range parameters
// (each names the field and the value).
Result<std::unique_ptr<MotionModel>> MakeMotion(const MotionConfig& motion, const ObjectConfig& object);

// The same motion on any rest points of the object (e.g. a dense mesh over
// the object's square, or points picked on it): a point moves as it would in
// MakeMotion, given where it is at rest. `centroid` is the centre of the new
// mode of a MotionChange (MakeMotion: the rest shape's centroid). Errors: as
// MakeMotion, empty or non-finite points.
Result<std::unique_ptr<MotionModel>> MakeMotionOn(const MotionConfig& motion, const ObjectConfig& object,
                                                  Eigen::Matrix3Xd rest, const Eigen::Vector3d& centroid);

// Time-average of the points over [t0, t1] (the partial 3-D model's mean shape).
Eigen::Matrix3Xd MeanShape(const MotionModel& motion, double t0, double t1, int samples = 2000);

// The kinds MakeMotion accepts.
const std::vector<std::string>& MotionKinds();

}  // namespace nrmc
