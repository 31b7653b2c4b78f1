#include "core/stages/frame.h"

namespace nrmc {

const char* RunPhaseName(RunPhase phase) {
  switch (phase) {
    case RunPhase::kLearning: return "learning";
    case RunPhase::kWaiting: return "waiting";
    case RunPhase::kCancelling: return "cancelling";
    case RunPhase::kDone: return "done";
  }
  return "unknown";
}

double StageHorizon(double horizon_s, int delay_frames, double rate_hz) {
  return horizon_s > 0 ? horizon_s : (1 + delay_frames) / rate_hz;
}

}  // namespace nrmc
