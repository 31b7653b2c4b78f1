// nrmc-simulate: runs the in-process driver (the stages of core/stages
// without DDS) for one motion and control mode, or for a compose file,
// prints a readable summary and optionally writes JSON.
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <string>

#include "config/config.h"
#include "core/closed_loop.h"

namespace {

constexpr const char* kUsage = R"(usage: nrmc-simulate [options]

Runs the motion-canceling loop in process (lockstep, deterministic for a seed):
learn the appearance manifold from the reference pose, then cancel.

  --motion KIND          oscillatory | throbbing | cardiac | nonrigid (oscillatory)
  --mode MODE            passive | feedback | predictive | oracle (predictive)
  --seconds S            cancelling duration in seconds (20)
  --learn-seconds S      learning duration in seconds (10)
  --settle-seconds S     start of the metric window after cancelling begins (2)
  --rate HZ              frame rate (100)
  --seed N               seed of every random draw (1)
  --points N             number of object points (4)
  --gain L               control gain lambda, 1/s (10)
  --snr-db DB            throbbing noise SNR (10)
  --depth-source SRC     model | sensor (model)
  --depth-error E        relative depth error sigma (0)
  --intrinsics-error E   relative camera-matrix error sigma (0)
  --image-noise SIGMA    gray-level noise of the rendered images (0)
  --delay-frames N       extra loop delay in frames (0)
  --horizon S            prediction horizon in seconds (one frame + delay)
  --working-pose RX,RY,RZ,TX,TY,TZ
                         T_cw where cancelling begins (rotation vector, rad; metres)
  --detect-window PX     detect in windows of this half-size around the features (0: whole image)
  --update on|off        the model update (trigger + incremental PCA) (on)
  --predictor METHOD     parallax | paper: the reference depths of the view mapping, learned
                         along the manifold from the camera's motion, or the model's (parallax)
  --gate KIND            covariance | fixed: the tracker's gate, from each feature's innovation
                         covariance or the fixed pixel gate (covariance)
  --rhythms N            1 | 2: the manifold's rhythms (manifold_learner.manifold.rhythms); 2 also
                         learns the torus over two phases, e.g. a heartbeat and respiration (1)
  --compose FILE         run a compose file's configuration in process (what nrmc-launch
                         runs as five processes); only --json and --trace may be added
  --json FILE            write the summary as JSON
  --trace FILE           write the per-frame residuals as CSV
  --help                 this text
)";

bool ParseDouble(const std::string& s, double* out) {
  char* end = nullptr;
  *out = std::strtod(s.c_str(), &end);
  return !s.empty() && end == s.c_str() + s.size();
}

bool ParsePose(const std::string& s, nrmc::Pose* out) {
  double v[6];
  size_t start = 0;
  for (int i = 0; i < 6; ++i) {
    const size_t comma = s.find(',', start);
    if ((i < 5) == (comma == std::string::npos)) return false;
    if (!ParseDouble(s.substr(start, comma - start), &v[i])) return false;
    start = comma + 1;
  }
  *out = nrmc::MakePose({v[0], v[1], v[2]}, {v[3], v[4], v[5]});
  return true;
}

struct Options {
  nrmc::SimulationConfig config;
  std::string json_path, trace_path, compose_path;
};

// Parses argv into options; returns an error message or "".
std::string Parse(int argc, char** argv, Options* o) {
  nrmc::SimulationConfig& c = o->config;
  using Setter = std::function<bool(const std::string&)>;
  auto number = [](double* target) { return Setter([target](const std::string& v) { return ParseDouble(v, target); }); };
  auto integer = [](auto* target) {
    return Setter([target](const std::string& v) {
      double d;
      if (!ParseDouble(v, &d) || d != static_cast<long long>(d) || d < 0) return false;
      *target = static_cast<std::remove_pointer_t<decltype(target)>>(d);
      return true;
    });
  };
  auto text = [](std::string* target) { return Setter([target](const std::string& v) { *target = v; return true; }); };
  std::string mode = "predictive", update = "on", predictor = "parallax", gate = "covariance", rhythms = "1";
  const std::map<std::string, Setter> flags = {
      {"--motion", text(&c.motion.kind)},      {"--mode", text(&mode)},
      {"--seconds", number(&c.cancel_seconds)}, {"--learn-seconds", number(&c.learn_seconds)},
      {"--settle-seconds", number(&c.settle_seconds)}, {"--rate", number(&c.frame_rate_hz)},
      {"--seed", integer(&c.seed)},            {"--points", integer(&c.object.num_points)},
      {"--gain", number(&c.control.gain)},     {"--snr-db", number(&c.motion.snr_db)},
      {"--depth-source", text(&c.depth.source)}, {"--depth-error", number(&c.depth.relative_error)},
      {"--intrinsics-error", number(&c.intrinsics_error)}, {"--image-noise", number(&c.render.noise_sigma)},
      {"--delay-frames", integer(&c.delay_frames)}, {"--horizon", number(&c.horizon_s)},
      {"--working-pose", Setter([&c](const std::string& v) { return ParsePose(v, &c.working_pose); })},
      {"--detect-window", integer(&c.detect_window_px)}, {"--update", text(&update)},
      {"--predictor", text(&predictor)}, {"--gate", text(&gate)},
      {"--rhythms", text(&rhythms)},
      {"--json", text(&o->json_path)},         {"--trace", text(&o->trace_path)},
      {"--compose", text(&o->compose_path)},
  };
  int others = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    const auto it = flags.find(flag);
    if (it == flags.end()) return "unknown option '" + flag + "' (see --help)";
    if (i + 1 >= argc) return "option " + flag + " needs a value";
    if (!it->second(argv[++i])) return "option " + flag + ": bad value '" + std::string(argv[i]) + "'";
    if (flag != "--json" && flag != "--trace" && flag != "--compose") ++others;
  }
  if (!o->compose_path.empty()) {
    if (others > 0) return "--compose takes only --json and --trace besides";
    auto compose = nrmc::config::LoadCompose(o->compose_path);
    if (!compose.ok()) return compose.status().message();
    auto sim = nrmc::config::ToSimulationConfig(*compose);
    if (!sim.ok()) return o->compose_path + ": " + sim.status().message();
    c = std::move(sim).value();
    return "";
  }
  if (update != "on" && update != "off") return "option --update: bad value '" + update + "' (on | off)";
  c.update_enabled = update == "on";
  if (predictor != "parallax" && predictor != "paper")
    return "option --predictor: bad value '" + predictor + "' (parallax | paper)";
  c.manifold_depth.parallax = predictor == "parallax";
  if (gate != "covariance" && gate != "fixed") return "option --gate: bad value '" + gate + "' (covariance | fixed)";
  c.tracker.covariance_gate = gate == "covariance";
  if (rhythms != "1" && rhythms != "2") return "option --rhythms: bad value '" + rhythms + "' (1 | 2)";
  c.learn.rhythms = rhythms == "2" ? 2 : 1;
  auto parsed_mode = nrmc::ParseControlMode(mode);
  if (!parsed_mode.ok()) return parsed_mode.status().message();
  c.control.mode = *parsed_mode;
  c.motion.seed = c.seed;
  c.motion.noise_rate_hz = c.frame_rate_hz;  // throbbing noise white at the frame rate
  return "";
}

bool WriteFile(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  return static_cast<bool>(out);
}

std::string TraceCsv(const nrmc::SimulationResult& r) {
  std::string csv = "t,residual_px,passive_px,prediction_error_px,phase,vx,vy,vz,wx,wy,wz\n";
  char line[256];
  for (const auto& f : r.trace) {
    std::snprintf(line, sizeof(line), "%.4f,%.6f,%.6f,%.6f,%.6f,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g\n", f.t,
                  f.residual_px, f.passive_px, f.prediction_error_px, f.phase, f.twist(0), f.twist(1), f.twist(2),
                  f.twist(3), f.twist(4), f.twist(5));
    csv += line;
  }
  return csv;
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i)
    if (std::string(argv[i]) == "--help" || std::string(argv[i]) == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    }
  Options options;
  const std::string error = Parse(argc, argv, &options);
  if (!error.empty()) {
    std::fprintf(stderr, "nrmc-simulate: %s\n", error.c_str());
    return 2;
  }
  options.config.record_trace = !options.trace_path.empty();
  auto result = nrmc::RunSimulation(options.config);
  if (!result.ok()) {
    std::fprintf(stderr, "nrmc-simulate: %s\n", result.status().ToString().c_str());
    return 1;
  }
  std::fputs(nrmc::SummaryText(*result).c_str(), stdout);
  std::printf("  tracked features within %.2f px of their true projections (every frame)\n",
              result->max_track_error_px);
  if (!options.json_path.empty()) {
    if (!WriteFile(options.json_path, nrmc::SummaryJson(*result).ToString() + "\n")) {
      std::fprintf(stderr, "nrmc-simulate: cannot write %s\n", options.json_path.c_str());
      return 1;
    }
    std::printf("  summary written to %s\n", options.json_path.c_str());
  }
  if (!options.trace_path.empty() && !WriteFile(options.trace_path, TraceCsv(*result))) {
    std::fprintf(stderr, "nrmc-simulate: cannot write %s\n", options.trace_path.c_str());
    return 1;
  }
  return 0;
}
