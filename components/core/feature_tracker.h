// Stable feature ids from frame to frame.
//
// Ids are fixed at initialisation by matching the first detections to a
// template (e.g. the projected partial 3-D model): id i is template point i.
// Each frame, every tracked feature is predicted with constant velocity and
// matched to the nearest unused detection inside a gate (greedy, closest
// pairs first). A feature with no match coasts on its prediction for up to
// `max_lost_frames` frames (measured = false) and is re-acquired when a
// detection reappears inside its (growing) gate. A feature lost for longer is
// reported invalid and frozen at its last position; it can still be re-acquired
// there, but only from detections no valid feature claimed (second, lower-
// priority matching pass), so lost features never steal from tracked ones.
// Candidate lookup uses a uniform grid over the detections, so a frame costs
// O(N log N) for N features, not O(N^2). Not thread-safe.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "core/detect.h"
#include "core/status.h"

namespace nrmc {

struct TrackerOptions {
  double gate_px = 20.0;        // match radius around the prediction
  double init_gate_px = 100.0;  // match radius to the template at Initialize (model, K error)
  double gate_growth_px = 6.0;  // added per frame lost
  int max_lost_frames = 10;     // after this a feature is reported invalid
  // Velocity multiplier per coasted frame: a lost feature's motion is less and
  // less certain, and damping keeps a bad estimate from carrying it far away.
  double coast_velocity_damping = 0.7;
  // Weight of the newest frame-to-frame displacement in the velocity estimate
  // (1: the last displacement alone; smaller values average out jitter).
  double velocity_smoothing = 0.5;
};

struct TrackedFeature {
  int id = 0;
  Eigen::Vector2d px = Eigen::Vector2d::Zero();  // measured or predicted position
  bool measured = false;   // matched to a detection this frame
  bool valid = false;      // measured, or coasting within max_lost_frames
  int frames_lost = 0;
};

// The gates are in pixels per frame, tuned for 100 Hz; at lower rates features
// move further per frame, so the gates widen in proportion (never narrow).
TrackerOptions TrackerForRate(TrackerOptions options, double rate_hz);

class FeatureTracker {
 public:
  explicit FeatureTracker(TrackerOptions options = {});

  // Fixes ids: template point i gets id i; each must match a detection within
  // the gate (greedy, closest pairs first). Errors: bad options, empty
  // template, non-finite values, unmatched template points; on error the
  // tracker keeps its previous state.
  Status Initialize(const std::vector<Eigen::Vector2d>& template_px,
                    const std::vector<Detection>& detections);

  // Matches this frame's detections; returns one entry per id, ordered by id.
  // Non-finite detections are ignored. Errors: not initialised.
  Result<std::vector<TrackedFeature>> Update(const std::vector<Detection>& detections);

  bool initialized() const { return !features_.empty(); }
  int size() const { return static_cast<int>(features_.size()); }

 private:
  TrackerOptions options_;
  std::vector<TrackedFeature> features_;
  std::vector<Eigen::Vector2d> velocity_px_;       // per frame
  std::vector<Eigen::Vector2d> last_measured_px_;  // where each feature was last matched

  // Predicts, coasts or measures feature i given its match (or nullptr).
  void Advance(int i, const Eigen::Vector2d* measurement);
};

}  // namespace nrmc
