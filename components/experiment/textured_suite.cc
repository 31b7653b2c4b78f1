#include "experiment/textured_suite.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "core/closed_loop.h"
#include "experiment/parallel.h"
#include "experiment/table.h"

namespace nrmc {
namespace {

struct Features {
  bool natural = false;  // LK on the textured surface, else blobs
  int n = 4;
  std::string Label() const { return std::to_string(n) + (natural ? " natural features (LK)" : " blobs"); }
  std::string Key() const { return (natural ? "lk" : "blobs") + std::to_string(n); }
};

// One run's configuration: `base` (the experiments' conditions, README,
// "Experiments") with the motion as its compose file has it
// (compose/throbbing.pbtxt, compose/cardiac.pbtxt without its occlusion) and
// the surface as compose/textured.pbtxt's.
SimulationConfig Config(const TexturedBase& base, const std::string& motion, const Features& f, uint64_t seed) {
  SimulationConfig s = base(motion, seed);
  s.motion.snr_db = 10;
  s.control.mode = ControlMode::kPredictive;
  if (motion == "cardiac") {
    s.motion.heart_rate_variability = 0.08;
    s.motion.respiration_modulation = 0.3;
    s.motion.heart_twist_deg = 0.5;
    s.learn.rhythms = 2;
    s.phase.rate_noise = 0.1;
  }
  s.object.num_points = f.n;
  if (f.natural) {
    s.render.mode = RenderOptions::Mode::kTextured;
    s.render.surface.texture_px = 1536;
    s.object.size_m = 1.6;  // the surface fills the view
    s.tracking_mode = TrackingMode::kLk;
    s.lk.max_lost_frames = s.tracker.max_lost_frames;
  } else if (f.n > 4) {
    s.object.size_m = 0.4;
  }
  return s;
}

struct Run {
  bool ok = false;
  double rho = NAN, prediction_px = NAN, track_px = NAN, cpu_ms_per_frame = NAN;
  int k = 0, lost_frames = 0, frames = 0;
  std::string error;
};

Run RunOne(const SimulationConfig& s) {
  Run run;
  const std::clock_t start = std::clock();
  auto r = RunSimulation(s);
  if (!r.ok()) {
    run.error = r.status().ToString();
    std::fprintf(stderr, "experiment: textured run (%s, %d points, %s, seed %llu) failed: %s\n",
                 s.motion.kind.c_str(), s.object.num_points,
                 s.tracking_mode == TrackingMode::kLk ? "LK" : "blobs", static_cast<unsigned long long>(s.seed),
                 run.error.c_str());
    return run;
  }
  run.ok = true;
  run.rho = r->ratio;
  run.prediction_px = r->prediction_rms_px;
  run.track_px = r->max_track_error_px;
  run.k = r->k;
  run.lost_frames = r->lost_feature_frames;
  run.frames = r->frames;
  // CPU of this thread's whole run (render, track, learn, predict, servo) per frame; other threads' runs not counted.
  run.cpu_ms_per_frame = 1000.0 * static_cast<double>(std::clock() - start) / CLOCKS_PER_SEC / std::max(1, r->frames);
  return run;
}

}  // namespace

Status RunTexturedSuite(const SuiteOptions& options, int seeds, int threads, const TexturedBase& base,
                        SuiteResult* result) {
  const bool quick = options.quick;
  const std::vector<std::string> motions =
      quick ? std::vector<std::string>{"oscillatory", "throbbing"}
            : std::vector<std::string>{"oscillatory", "throbbing", "cardiac", "nonrigid"};
  std::vector<Features> features;
  if (quick) {
    features = {{false, 4}, {true, 50}};
  } else {
    features = {{false, 4}};
    for (int n : {20, 50, 100, 200}) features.push_back({false, n});
    for (int n : {20, 50, 100, 200}) features.push_back({true, n});
  }
  struct Job {
    size_t motion, features;
    uint64_t seed;
  };
  std::vector<Job> jobs;
  // The textured (slow) runs first, so the pool's last runs are short.
  for (int natural = 1; natural >= 0; --natural)
    for (size_t m = 0; m < motions.size(); ++m)
      for (size_t f = 0; f < features.size(); ++f)
        if (features[f].natural == (natural == 1))
          for (int seed = 1; seed <= seeds; ++seed) jobs.push_back({m, f, static_cast<uint64_t>(seed)});
  const std::vector<Run> runs = ParallelMap(static_cast<int>(jobs.size()), threads, [&](int j) {
    return RunOne(Config(base, motions[jobs[j].motion], features[jobs[j].features], jobs[j].seed));
  });

  std::string csv = "motion,features,n,seed,ok,rho,prediction_px,track_px,k,lost_frames,cpu_ms_per_frame\n";
  char line[512];
  for (size_t j = 0; j < jobs.size(); ++j) {
    const Run& r = runs[j];
    const Features& f = features[jobs[j].features];
    std::snprintf(line, sizeof(line), "%s,%s,%d,%llu,%d,%.10g,%.6g,%.6g,%d,%d,%.4g\n", motions[jobs[j].motion].c_str(),
                  f.natural ? "lk" : "blobs", f.n, static_cast<unsigned long long>(jobs[j].seed), r.ok ? 1 : 0, r.rho,
                  r.prediction_px, r.track_px, r.k, r.lost_frames, r.cpu_ms_per_frame);
    csv += line;
  }
  result->markdown += "Textured surface (" + std::to_string(seeds) + " seeds, mean ± sd; " +
                      std::string(quick ? "6" : "12") +
                      " s of predictive cancelling): blobs on a 0.2 m square (4) or 0.4 m (N > 4), natural "
                      "features on the 1.6 m textured surface (compose/textured.pbtxt).\n\n";
  for (size_t m = 0; m < motions.size(); ++m) {
    Table table("Textured surface against blobs: " + motions[m],
                {"features", "ρ", "ρ dB", "one-frame prediction error px", "largest distance from the truth px", "k",
                 "lost frames", "CPU ms/frame (whole loop)"});
    for (size_t f = 0; f < features.size(); ++f) {
      std::vector<double> rho, prediction, track, k, cpu;
      int lost = 0;
      double worst = 0;
      for (size_t j = 0; j < jobs.size(); ++j) {
        if (jobs[j].motion != m || jobs[j].features != f) continue;
        const Run& r = runs[j];
        rho.push_back(r.rho);
        prediction.push_back(r.prediction_px);
        track.push_back(r.track_px);
        k.push_back(r.ok ? r.k : NAN);
        cpu.push_back(r.cpu_ms_per_frame);
        if (r.ok) {
          lost += r.lost_frames;
          worst = std::max(worst, r.track_px);
        }
      }
      const MeanSd rho_s = Summarize(rho);
      NRMC_RETURN_IF_ERROR(table.AddRow({features[f].Label(), FormatMeanSd(rho_s, 4), FormatDb(rho),
                                         FormatMeanSd(Summarize(prediction), 2),
                                         rho_s.n > 0 ? FormatNumber(worst, 2) : "n/a",
                                         FormatMeanSd(Summarize(k), 1), std::to_string(lost),
                                         FormatMeanSd(Summarize(cpu), 1)}));
      const std::string key = "_" + motions[m] + "_" + features[f].Key();
      result->findings["rho" + key] = rho_s.n > 0 ? rho_s.mean : NAN;
      result->findings["prediction_px" + key] = Summarize(prediction).n > 0 ? Summarize(prediction).mean : NAN;
      result->findings["track_px" + key] = rho_s.n > 0 ? worst : NAN;
      result->findings["lost_frames" + key] = lost;
      result->findings["failed" + key] = rho_s.failed;
    }
    result->markdown += "**" + table.title() + "**\n\n" + table.ToMarkdown() + "\n";
  }
  result->markdown +=
      "The largest distance from the truth is over every frame, feature and seed: features are at least 10 px "
      "apart, so a swapped id would show as more than 4 px (docs/design.md, \"Natural features\").\n\n";
  NRMC_RETURN_IF_ERROR(WriteText(options.out_dir + "/textured.csv", csv));
  result->files.push_back("textured.csv");
  return Status::Ok();
}

}  // namespace nrmc
