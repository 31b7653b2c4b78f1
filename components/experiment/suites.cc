#include "experiment/suites.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <thread>

#include "core/closed_loop.h"
#include "core/fourier_ekf.h"
#include "core/view_predictor.h"
#include "experiment/parallel.h"
#include "experiment/plot.h"
#include "experiment/table.h"
#include "experiment/textured_suite.h"

namespace nrmc {
namespace {

const double kNaN = std::numeric_limits<double>::quiet_NaN();

// Shared state of one suite run: where to write, how many seeds, the result.
struct Context {
  SuiteOptions options;
  int seeds = 5;
  int threads = 1;
  SuiteResult* result = nullptr;

  std::string Path(const std::string& file) const { return options.out_dir + "/" + file; }
  Status Write(const std::string& file, const std::string& text) {
    NRMC_RETURN_IF_ERROR(WriteText(Path(file), text));
    result->files.push_back(file);
    return Status::Ok();
  }
  Status Figure(const Plot& plot, const std::string& file, const std::string& caption) {
    NRMC_RETURN_IF_ERROR(plot.WritePng(Path(file)));
    result->files.push_back(file);
    result->markdown += "![" + caption + "](" + file + ")\n\n";
    return Status::Ok();
  }
  void Section(const Table& t) { result->markdown += "**" + t.title() + "**\n\n" + t.ToMarkdown() + "\n"; }
  void Text(const std::string& s) { result->markdown += s + "\n\n"; }
  void Finding(const std::string& key, double value) { result->findings[key] = value; }
};

SimulationConfig Base(const Context& c, const std::string& motion, uint64_t seed) {
  SimulationConfig s;
  s.motion.kind = motion;
  s.seed = seed;
  s.motion.seed = seed;
  s.depth.seed = seed * 7919 + 1;
  s.learn_seconds = 10;
  s.cancel_seconds = c.options.quick ? 6 : 12;
  s.settle_seconds = 2;
  s.motion.noise_rate_hz = s.frame_rate_hz;  // throbbing noise white at the frame rate
  s.render.noise_sigma = 2;  // gray-level noise: detections carry ~0.03 px of noise, seeds differ
  return s;
}

// rho of one closed-loop run, NaN (and a line on stderr, and the message in
// *error when given) if it failed.
double Rho(const SimulationConfig& s, std::string* error = nullptr) {
  auto r = RunSimulation(s);
  if (!r.ok()) {
    std::fprintf(stderr, "experiment: run (%s, %s, seed %llu) failed: %s\n", s.motion.kind.c_str(),
                 ControlModeName(s.control.mode), static_cast<unsigned long long>(s.seed),
                 r.status().ToString().c_str());
    if (error) *error = r.status().message();
    return kNaN;
  }
  return r->ratio;
}

double Db(double rho) { return std::isfinite(rho) && rho > 0 ? 20 * std::log10(rho) : kNaN; }

std::vector<double> ToDb(const std::vector<double>& rhos) {
  std::vector<double> out;
  for (double r : rhos) out.push_back(Db(r));
  return out;
}

// A plotted series of mean +- sd over seeds at each x.
Series MeanSeries(const std::string& label, const std::vector<double>& x,
                  const std::vector<std::vector<double>>& per_x) {
  Series s;
  s.label = label;
  for (size_t i = 0; i < x.size(); ++i) {
    const MeanSd m = Summarize(per_x[i]);
    if (m.n == 0) continue;
    s.x.push_back(x[i]);
    s.y.push_back(m.mean);
    s.y_error.push_back(m.sd);
  }
  return s;
}

std::string Pct(double v) { return FormatNumber(100 * v, v * 100 < 10 && v * 100 != std::floor(v * 100) ? 1 : 0); }

const Pose& WorkingPose() {
  static const Pose pose = MakePose({0.05, -0.1, 0.02}, {0.05, 0.03, 0.1});
  return pose;
}

// The motions of the cancellation and prediction tables (docs/design.md,
// "Motion models"); `key` names their findings.
struct TableMotion {
  std::string name, key, manifold;  // manifold: what the best predictive mode learns
  std::function<SimulationConfig(const Context&, uint64_t)> make;
};

SimulationConfig Throbbing(const Context& c, uint64_t seed, double snr_db) {
  SimulationConfig s = Base(c, "throbbing", seed);
  s.motion.snr_db = snr_db;
  return s;
}

// compose/cardiac.pbtxt's motion and model (heart rate +-8 %, respiration
// modulating the beat by 30 %, a 0.5 deg twist, point 2 occluded for 80 ms at
// 18 s, two rhythms, rate_noise 0.1) in the suites' run (Base).
SimulationConfig Cardiac(const Context& c, uint64_t seed) {
  SimulationConfig s = Base(c, "cardiac", seed);
  s.motion.heart_rate_variability = 0.08;
  s.motion.respiration_modulation = 0.3;
  s.motion.heart_twist_deg = 0.5;
  s.occlusions = {Occlusion{2, 18, 0.08}};
  s.learn.rhythms = 2;
  s.phase.rate_noise = 0.1;
  return s;
}

const std::vector<TableMotion>& TableMotions() {
  static const std::vector<TableMotion> motions = {
      {"oscillatory", "oscillatory", "one phase", [](const Context& c, uint64_t seed) { return Base(c, "oscillatory", seed); }},
      {"throbbing 10 dB", "throbbing10", "one phase", [](const Context& c, uint64_t seed) { return Throbbing(c, seed, 10); }},
      {"throbbing 0 dB", "throbbing0", "one phase", [](const Context& c, uint64_t seed) { return Throbbing(c, seed, 0); }},
      {"cardiac (compose/cardiac.pbtxt)", "cardiac", "torus (two rhythms)", Cardiac},
      {"nonrigid", "nonrigid", "one phase", [](const Context& c, uint64_t seed) { return Base(c, "nonrigid", seed); }},
  };
  return motions;
}

// The message of a failed cell, shortened to its cause.
std::string FailureNote(const std::string& error) {
  const size_t colon = error.rfind(": ");
  return colon == std::string::npos ? error : error.substr(colon + 2);
}

// ---------------------------------------------------------------- manifold
Status ManifoldSuite(Context& c) {
  Table table("Energy held by the top components (reference pose, 10 s at 100 Hz)",
              {"motion", "k used", "k at Θ = 0.99 alone", "top 1", "top 2", "top 3", "period estimated (true) s"});
  std::string csv = "motion,t,phase,c1_px,c2_px,c3_px\n";
  for (const std::string motion : {"oscillatory", "throbbing"}) {
    const SimulationConfig s = Base(c, motion, 1);
    auto learning = LearnFromReference(s);
    if (!learning.ok()) return learning.status().WithContext("manifold suite, " + motion);
    const Subspace& sub = learning->model.subspace;
    const Eigen::MatrixXd& a = learning->appearances;
    auto theta_only = FitPca(a, {0.99, 0, 0, 0});
    auto top3 = FitPca(a, {1.0, 0, 0, 3});
    if (!theta_only.ok() || !top3.ok()) return Status::Internal("manifold suite: PCA failed");
    const double f = learning->believed_camera.fx, dt = 1.0 / s.frame_rate_hz;
    const Eigen::MatrixXd coeffs = f * top3->basis.transpose() * (a.colwise() - top3->mean);
    const double period = learning->model.manifold.period();
    auto curve = Manifold::Fit(coeffs, dt, ManifoldOptions{}, period);
    if (!curve.ok()) return curve.status().WithContext("manifold suite, " + motion);
    NRMC_RETURN_IF_ERROR(table.AddRow({motion, std::to_string(sub.k()), std::to_string(theta_only->k()),
                                       FormatNumber(sub.EnergyFraction(1), 6), FormatNumber(sub.EnergyFraction(2), 6),
                                       FormatNumber(sub.EnergyFraction(3), 9),
                                       FormatNumber(period, 4) + " (" + FormatNumber(learning->motion->NominalPeriod(), 4) + ")"}));
    c.Finding("energy_top1_" + motion, sub.EnergyFraction(1));
    c.Finding("energy_top3_" + motion, sub.EnergyFraction(3));
    c.Finding("k_" + motion, sub.k());
    c.Finding("period_" + motion, period);
    for (Eigen::Index j = 0; j < coeffs.cols(); ++j) {
      char line[160];
      std::snprintf(line, sizeof(line), "%s,%.4f,%.6f,%.6f,%.6f,%.6f\n", motion.c_str(), j * dt,
                    WrapPhase(j * dt / period), coeffs(0, j), coeffs(1, j), coeffs(2, j));
      csv += line;
    }
    // The eigen-space curve (the paper's Figs. 3 and 4): (c1, c2, c3) viewed
    // obliquely, training frames as dots, the fitted spline as a line.
    const double az = 35 * M_PI / 180, el = 25 * M_PI / 180;
    auto view = [&](const Eigen::VectorXd& v, double* x, double* y) {
      *x = std::cos(az) * v(0) - std::sin(az) * v(1);
      *y = std::sin(el) * (std::sin(az) * v(0) + std::cos(az) * v(1)) + std::cos(el) * v(2);
    };
    Plot space({800, 560, motion + ": appearance manifold in eigen-space",
                "(c1, c2, c3) seen from azimuth 35, elevation 25 [px]", "[px]", false, true});
    Series frames{"training frames", {}, {}, {}, true, false, 0}, spline{"periodic spline g(phase)", {}, {}, {}, false, true, 1};
    for (Eigen::Index j = 0; j < coeffs.cols(); j += 2) {
      double x, y;
      view(coeffs.col(j), &x, &y);
      frames.x.push_back(x);
      frames.y.push_back(y);
    }
    for (int i = 0; i <= 400; ++i) {
      double x, y;
      view(curve->Eval(i / 400.0), &x, &y);
      spline.x.push_back(x);
      spline.y.push_back(y);
    }
    NRMC_RETURN_IF_ERROR(space.Add(frames));
    NRMC_RETURN_IF_ERROR(space.Add(spline));
    NRMC_RETURN_IF_ERROR(c.Figure(space, "manifold_" + motion + "_eigenspace.png", motion + " manifold in eigen-space"));
    Plot phase({800, 500, motion + ": coefficients against phase", "phase [cycles]", "coefficient [px]", false, false});
    for (int i = 0; i < 3; ++i) {
      Series dots{"", {}, {}, {}, true, false, i}, line{"c" + std::to_string(i + 1), {}, {}, {}, false, true, i};
      for (Eigen::Index j = 0; j < coeffs.cols(); j += 10) {
        dots.x.push_back(WrapPhase(j * dt / period));
        dots.y.push_back(coeffs(i, j));
      }
      for (int q = 0; q <= 200; ++q) {
        line.x.push_back(q / 200.0);
        line.y.push_back(curve->Eval(q / 200.0)(i));
      }
      NRMC_RETURN_IF_ERROR(phase.Add(dots));
      NRMC_RETURN_IF_ERROR(phase.Add(line));
    }
    NRMC_RETURN_IF_ERROR(c.Figure(phase, "manifold_" + motion + "_phase.png", motion + " coefficients against phase"));
  }
  c.Section(table);
  c.Text("k used: Θ = 0.99 plus the residual floor (0.02 px, stopped at the noise level). Θ alone keeps "
         "fewer components and leaves several pixels of appearance unmodelled.");
  return c.Write("manifold.csv", csv);
}

// -------------------------------------------------------------- prediction
// Open loop from the reference pose: the model is learned from the first
// 10 s, then each later frame is observed and the appearance predicted
// `horizon` frames ahead against the true projections. From the reference
// pose the eq. 2 mapping is the identity, so the paper's method and the
// default (they differ in the mapping's depths) predict the same.
Status PredictionSuite(Context& c) {
  const std::vector<int> horizons = c.options.quick ? std::vector<int>{1, 5, 20}
                                                    : std::vector<int>{1, 2, 5, 10, 15, 20, 35, 50, 75};
  const double test_seconds = c.options.quick ? 3 : 6;
  const std::vector<std::string> predictors = {"manifold", "fourier_ekf"};
  std::vector<std::string> columns{"motion", "predictor"};
  for (int h : horizons) columns.push_back(FormatNumber(h * 10.0, 0) + " ms");
  Table table("Prediction error against horizon from the reference pose (px RMS, mean ± sd over " +
                  std::to_string(c.seeds) + " seeds, 100 Hz: one frame = 10 ms)",
              columns);
  std::string csv = "motion,predictor,seed,horizon_frames,error_px\n";
  Plot plot({800, 500, "Prediction error against horizon (reference pose, 100 Hz)", "horizon [ms]",
             "RMS error [px]", true, false});
  std::vector<double> ms;
  for (int h : horizons) ms.push_back(h * 10.0);
  const std::vector<TableMotion>& motions = TableMotions();
  for (const TableMotion& motion : motions) {
    if (c.options.quick && motion.key != "oscillatory" && motion.key != "throbbing10" && motion.key != "cardiac")
      continue;
    struct SeedErrors {
      std::vector<std::vector<double>> by_predictor;  // predictor -> horizon
      std::string error;                              // the Fourier-EKF's, when it cannot learn
    };
    auto per_seed = ParallelMap(c.seeds, c.threads, [&](int i) -> SeedErrors {
      SeedErrors out{std::vector<std::vector<double>>(predictors.size(), std::vector<double>(horizons.size(), kNaN)), ""};
      SimulationConfig s = motion.make(c, static_cast<uint64_t>(i + 1));
      const double learn = s.learn_seconds, dt = 1.0 / s.frame_rate_hz;
      s.learn_seconds = learn + test_seconds;  // frames after `learn` are the unseen test frames
      auto run = LearnFromReference(s);
      if (!run.ok()) return out;
      const int m = static_cast<int>(std::lround(learn * s.frame_rate_hz));
      auto model = LearnAppearanceModel(run->appearances.leftCols(m), dt, s.learn);
      if (!model.ok()) return out;
      for (size_t p = 0; p < predictors.size(); ++p) {
        AppearancePredictor predictor(&*model, s.phase);
        if (predictors[p] == "fourier_ekf") {
          Eigen::VectorXd times(m);
          for (int j = 0; j < m; ++j) times(j) = j * dt;
          auto f = FourierEkf::Learn(run->appearances.leftCols(m), times, s.fourier);
          if (!f.ok()) {
            out.error = f.status().message();
            continue;
          }
          predictor.UseFourierEkf(std::move(f).value());  // it ran over the learning frames
        }
        for (int j = m - s.phase.window_frames; j < m; ++j) (void)predictor.Observe(run->appearances.col(j), j * dt);
        std::vector<double> sum2(horizons.size(), 0);
        int n = 0;
        bool ok = true;
        for (int j = m; ok && j < run->appearances.cols(); ++j) {
          ok = predictor.Observe(run->appearances.col(j), j * dt).ok();
          for (size_t h = 0; ok && h < horizons.size(); ++h) {
            const double t = (j + horizons[h]) * dt;
            auto truth = ProjectNormalized(ToCamera(s.reference_pose, run->motion->Points(t)));
            ok = truth.ok();
            if (!ok) break;
            const Eigen::VectorXd d = predictor.PredictAppearance(t) - Flatten(*truth);
            sum2[h] += d.squaredNorm() / (d.size() / 2) * s.camera.fx * s.camera.fx;
          }
          ++n;
        }
        if (!ok) continue;
        for (size_t h = 0; h < horizons.size(); ++h) out.by_predictor[p][h] = std::sqrt(sum2[h] / n);
      }
      return out;
    });
    for (size_t p = 0; p < predictors.size(); ++p) {
      std::vector<std::vector<double>> by_h(horizons.size());
      for (int i = 0; i < c.seeds; ++i)
        for (size_t h = 0; h < horizons.size(); ++h) {
          by_h[h].push_back(per_seed[i].by_predictor[p][h]);
          csv += motion.key + "," + predictors[p] + "," + std::to_string(i + 1) + "," + std::to_string(horizons[h]) +
                 "," + FormatNumber(per_seed[i].by_predictor[p][h], 6) + "\n";
        }
      std::vector<std::string> row{motion.name, p == 0 ? "manifold: " + motion.manifold : "Fourier-EKF baseline"};
      const bool none = Summarize(by_h.front()).n == 0;
      for (size_t h = 0; h < horizons.size(); ++h)
        row.push_back(none && !per_seed[0].error.empty() && p == 1 ? "cannot learn" : FormatMeanSd(Summarize(by_h[h]), 3));
      if (none && p == 1 && !per_seed[0].error.empty()) row[2] = "cannot learn: " + FailureNote(per_seed[0].error);
      NRMC_RETURN_IF_ERROR(table.AddRow(row));
      const std::string key = (p == 0 ? "" : "fourier_") + motion.key;
      for (size_t h = 0; h < horizons.size(); ++h)
        c.Finding("pred_h" + std::to_string(horizons[h]) + "_" + key, none ? kNaN : Summarize(by_h[h]).mean);
      c.Finding("pred_hmax_" + key, none ? kNaN : Summarize(by_h.back()).mean);
      if (!none) NRMC_RETURN_IF_ERROR(plot.Add(MeanSeries(motion.name + (p ? ", Fourier-EKF" : ""), ms, by_h)));
    }
  }
  c.Section(table);
  NRMC_RETURN_IF_ERROR(c.Figure(plot, "prediction_horizon.png", "prediction error against horizon"));
  c.Text("From the reference pose the paper's method and the default predict the same (they differ only in the "
         "eq. 2 mapping's depths, and the mapping is the identity there). Throbbing's error is dominated by its "
         "white scale noise, which no predictor sees coming: it is flat in the horizon. The Fourier-EKF baseline "
         "learns two periods from the learning frames; a motion with one rhythm has no second period.");
  return c.Write("prediction.csv", csv);
}

// -------------------------------------------------------------- robustness
// Open-loop prediction error at r' with a perturbed camera matrix and depth
// model (the paper's §5.1): the model is learned with perfect calibration,
// the test image is mapped with the wrong K and depths.
struct OpenLoop {
  double position_px = kNaN;      // predicted next image against the actual one
  double displacement_px = kNaN;  // predicted motion to the next image against the actual motion
};

OpenLoop OpenLoopError(const Learning& learning, const SimulationConfig& s, double k_error, double z_error,
                       uint64_t seed, int frames) {
  const Intrinsics k_noisy = PerturbedIntrinsics(s.camera, k_error, seed * 31 + 7);
  // A perfect 3-D model at zero error (the paper's setting): true depths with relative noise.
  auto depth = DepthEstimator::Make({"sensor", z_error, seed * 17 + 3}, learning.mean_shape);
  if (!depth.ok()) return {};
  ViewPredictor vp(&learning.model, s.phase, s.reference_pose);
  const double dt = 1.0 / s.frame_rate_hz, t0 = s.learn_seconds;
  const Pose& pose = WorkingPose();
  double sum2 = 0, sum2_motion = 0;
  int n = 0;
  for (int j = 0; j < frames; ++j) {
    const double t = t0 + j * dt;
    const Eigen::Matrix3Xd p = learning.motion->Points(t);
    auto px = ProjectPixels(s.camera, pose, p);
    auto next = ProjectPixels(s.camera, pose, learning.motion->Points(t + dt));
    auto z = depth->Depths(pose, p, static_cast<uint64_t>(j));
    if (!px.ok() || !next.ok() || !z.ok()) return {};
    // A frame whose mapping fails is skipped, as the predictor process would.
    if (!vp.Observe(PixelsToNormalized(k_noisy, *px), *z, pose, t).ok() || j < s.phase.window_frames) continue;
    auto predicted = vp.PredictInView(t + dt, pose), now = vp.PredictInView(t, pose);
    if (!predicted.ok() || !now.ok()) return {};
    const Eigen::Matrix2Xd predicted_px = NormalizedToPixels(k_noisy, *predicted);
    sum2 += (predicted_px - *next).colwise().squaredNorm().mean();
    const Eigen::Matrix2Xd predicted_motion = predicted_px - NormalizedToPixels(k_noisy, *now);
    sum2_motion += (predicted_motion - (*next - *px)).colwise().squaredNorm().mean();
    ++n;
  }
  return {std::sqrt(sum2 / std::max(n, 1)), std::sqrt(sum2_motion / std::max(n, 1))};
}

Status RobustnessSuite(Context& c) {
  const bool q = c.options.quick;
  const std::vector<double> k_levels = q ? std::vector<double>{0, 0.1} : std::vector<double>{0, 0.025, 0.05, 0.1, 0.15, 0.2};
  const std::vector<double> z_levels = q ? std::vector<double>{0, 0.1, 0.5} : std::vector<double>{0, 0.1, 0.2, 0.3, 0.4, 0.5};
  const int closed_seeds = q ? 2 : std::min(c.seeds, 10);  // closed loop costs ~100x the open loop
  const SimulationConfig base = Base(c, "oscillatory", 1);
  auto learning = LearnFromReference(base);
  if (!learning.ok()) return learning.status().WithContext("robustness suite");
  std::string csv = "sweep,level,seed,next_image_error_px,next_motion_error_px,rho\n";
  struct Sweep {
    std::string name, key;
    std::vector<double> levels;
  };
  const std::vector<Sweep> sweeps = {{"camera-matrix noise", "K", k_levels}, {"depth noise", "Z", z_levels}};
  Plot pred_plot({800, 500, "Prediction error at r' against calibration noise (one frame ahead)",
                  "relative noise [%]", "RMS error [px]", true, false});
  Plot rho_plot({800, 500, "Closed-loop cancellation at r' against calibration noise", "relative noise [%]",
                 "rho [dB]", false, false});
  for (const Sweep& sw : sweeps) {
    Table table("Robustness to " + sw.name + " at r' (oscillatory; the other parameter perfect)",
                {"noise %", "next-image error px (" + std::to_string(c.seeds) + " seeds)",
                 "next-motion error px", "closed-loop rho (" + std::to_string(closed_seeds) + " seeds)"});
    std::vector<std::vector<double>> errors_by_level, db_by_level;
    std::vector<double> x;
    for (double level : sw.levels) {
      const double ek = sw.key == "K" ? level : 0, ez = sw.key == "Z" ? level : 0;
      const std::vector<OpenLoop> open = ParallelMap(c.seeds, c.threads, [&](int i) {
        return OpenLoopError(*learning, base, ek, ez, static_cast<uint64_t>(i + 1), q ? 200 : 400);
      });
      std::vector<double> errors, motion_errors;
      for (const OpenLoop& o : open) {
        errors.push_back(o.position_px);
        motion_errors.push_back(o.displacement_px);
      }
      const std::vector<double> rhos = ParallelMap(closed_seeds, c.threads, [&](int i) {
        SimulationConfig s = Base(c, "oscillatory", static_cast<uint64_t>(i + 1));
        s.working_pose = WorkingPose();
        s.intrinsics_error = ek;
        s.depth.source = "sensor";
        s.depth.relative_error = ez;
        return Rho(s);
      });
      for (int i = 0; i < c.seeds; ++i)
        csv += sw.key + "," + FormatNumber(level, 3) + "," + std::to_string(i + 1) + "," + FormatNumber(errors[i], 6) +
               "," + FormatNumber(motion_errors[i], 6) + "," +
               (i < closed_seeds ? FormatNumber(rhos[i], 6) : std::string("")) + "\n";
      NRMC_RETURN_IF_ERROR(table.AddRow({Pct(level), FormatMeanSd(Summarize(errors), 3),
                                         FormatMeanSd(Summarize(motion_errors), 3), FormatDb(rhos)}));
      c.Finding("motion_" + sw.key + Pct(level), Summarize(motion_errors).mean);
      c.Finding("pred_" + sw.key + Pct(level), Summarize(errors).mean);
      c.Finding("rho_" + sw.key + Pct(level), Summarize(rhos).mean);
      x.push_back(100 * level);
      errors_by_level.push_back(errors);
      db_by_level.push_back(ToDb(rhos));
    }
    c.Section(table);
    NRMC_RETURN_IF_ERROR(pred_plot.Add(MeanSeries(sw.name, x, errors_by_level)));
    NRMC_RETURN_IF_ERROR(rho_plot.Add(MeanSeries(sw.name, x, db_by_level)));
  }
  NRMC_RETURN_IF_ERROR(c.Figure(pred_plot, "robustness_prediction.png", "prediction error against noise"));
  NRMC_RETURN_IF_ERROR(c.Figure(rho_plot, "robustness_rho.png", "closed-loop rho against noise"));
  c.Text("r' = rotation (0.05, -0.1, 0.02) rad, translation (0.05, 0.03, 0.1) m from the reference. Open loop: "
         "the model is learned with perfect calibration; the test image at r' is mapped with a camera matrix "
         "whose fx, fy, cx, cy each carry a relative N(0, σ) error, or with true depths carrying a per-frame "
         "relative N(0, σ) error (a perfect 3-D model at 0 %, as in the paper). Closed loop: the same errors "
         "throughout the run (the model is then learned with the wrong K too, so it is self-consistent). "
         "The next-image error compares predicted and actual positions; the next-motion error compares the "
         "predicted displacement to the next frame with the actual one, which is what the feed-forward uses.");
  return c.Write("robustness.csv", csv);
}

// --------------------------------------------------------------- throbbing
Status ThrobbingSuite(Context& c) {
  const std::vector<double> snrs = c.options.quick ? std::vector<double>{10} : std::vector<double>{0, 5, 10, 15, 20, 30};
  const std::vector<ControlMode> modes = {ControlMode::kFeedback, ControlMode::kPredictive, ControlMode::kOracle};
  const int runs_per_snr = static_cast<int>(modes.size()) * c.seeds;
  const std::vector<double> rhos = ParallelMap(static_cast<int>(snrs.size()) * runs_per_snr, c.threads, [&](int i) {
    SimulationConfig s = Base(c, "throbbing", static_cast<uint64_t>(i % c.seeds + 1));
    s.motion.snr_db = snrs[i / runs_per_snr];
    s.control.mode = modes[(i % runs_per_snr) / c.seeds];
    return Rho(s);
  });
  Table table("Throbbing: rho against SNR and the floor set by the unpredictable noise (" +
                  std::to_string(c.seeds) + " seeds)",
              {"SNR dB", "floor", "feedback", "predictive", "oracle", "predictive above floor"});
  std::string csv = "snr_db,mode,seed,rho\n";
  std::vector<std::vector<std::vector<double>>> db(modes.size());
  std::vector<double> floors;
  for (size_t si = 0; si < snrs.size(); ++si) {
    std::vector<std::string> row{FormatNumber(snrs[si], 0)};
    // White noise carries 1/(1 + SNR) of the passive residual's power.
    const double floor = 1 / std::sqrt(1 + std::pow(10, snrs[si] / 10));
    floors.push_back(Db(floor));
    row.push_back(FormatRho(floor));
    for (size_t m = 0; m < modes.size(); ++m) {
      std::vector<double> r(rhos.begin() + si * runs_per_snr + m * c.seeds,
                            rhos.begin() + si * runs_per_snr + (m + 1) * c.seeds);
      for (int i = 0; i < c.seeds; ++i)
        csv += FormatNumber(snrs[si], 0) + "," + ControlModeName(modes[m]) + "," + std::to_string(i + 1) + "," +
               FormatNumber(r[i], 6) + "\n";
      row.push_back(FormatDb(r));
      db[m].push_back(ToDb(r));
      const std::string key = std::string(ControlModeName(modes[m])) + "_" + FormatNumber(snrs[si], 0) + "db";
      c.Finding("rho_" + key, Summarize(r).mean);
    }
    const double above = Summarize(db[1].back()).mean - Db(floor);
    row.push_back(FormatNumber(above, 1) + " dB");
    c.Finding("floor_" + FormatNumber(snrs[si], 0) + "db", floor);
    NRMC_RETURN_IF_ERROR(table.AddRow(row));
  }
  c.Section(table);
  if (snrs.size() > 1) {
    Plot plot({800, 500, "Throbbing: cancellation against SNR", "SNR [dB]", "rho [dB]", false, false});
    for (size_t m = 0; m < modes.size(); ++m) NRMC_RETURN_IF_ERROR(plot.Add(MeanSeries(ControlModeName(modes[m]), snrs, db[m])));
    Series floor_series{"noise floor", snrs, floors, {}, false, true, 7};
    NRMC_RETURN_IF_ERROR(plot.Add(floor_series));
    NRMC_RETURN_IF_ERROR(c.Figure(plot, "throbbing_snr.png", "throbbing rho against SNR"));
  }
  c.Text("The floor is the noise's share of the passive residual, 1/sqrt(1 + SNR): white scale noise at the "
         "frame rate cannot be predicted, so no controller acting after the frame can cancel it. The oracle "
         "knows the noise but chasing it needs more than the 2 m/s velocity limit allows.");
  return c.Write("throbbing.csv", csv);
}

// ---------------------------------------------------------------- ablation
struct Variant {
  std::string name;
  std::function<void(SimulationConfig*)> apply;
};

// rho of every (variant, seed), variants outermost; with `errors`, each
// variant's first failure message ("" when every run completed).
std::vector<std::vector<double>> RunVariants(Context& c, const std::vector<Variant>& variants, int seeds,
                                             const std::function<SimulationConfig(uint64_t)>& base,
                                             std::vector<std::string>* errors = nullptr) {
  std::vector<std::string> messages(variants.size() * static_cast<size_t>(seeds));
  const std::vector<double> flat = ParallelMap(static_cast<int>(variants.size()) * seeds, c.threads, [&](int i) {
    SimulationConfig s = base(static_cast<uint64_t>(i % seeds + 1));
    variants[i / seeds].apply(&s);
    return Rho(s, &messages[static_cast<size_t>(i)]);
  });
  std::vector<std::vector<double>> out;
  for (size_t v = 0; v < variants.size(); ++v) out.emplace_back(flat.begin() + v * seeds, flat.begin() + (v + 1) * seeds);
  if (errors) {
    errors->assign(variants.size(), "");
    for (size_t i = 0; i < messages.size(); ++i)
      if ((*errors)[i / seeds].empty()) (*errors)[i / seeds] = messages[i];
  }
  return out;
}

Variant ModeVariant(ControlMode mode) {
  return {ControlModeName(mode), [mode](SimulationConfig* s) { s->control.mode = mode; }};
}

// The modes of the cancellation table (docs/design.md, "Control",
// "Depth along the manifold", "Two rhythms"); `name` keys the findings.
Variant PaperVariant() {
  return {"paper", [](SimulationConfig* s) {
            s->control.mode = ControlMode::kPredictive;
            s->manifold_depth.parallax = false;  // the partial 3-D model's depths in eq. 2
            s->learn.rhythms = 1;                // and the paper's one-phase manifold
          }};
}
Variant FourierEkfVariant() {
  return {"fourier_ekf", [](SimulationConfig* s) {
            s->control.mode = ControlMode::kPredictive;
            s->fourier_ekf = true;  // compose/cardiac-fourier-ekf.pbtxt: no torus
            s->learn.rhythms = 1;
          }};
}

// rho per mode x motion over the seeds, mean +- sd in linear and dB.
Status CancellationSuite(Context& c) {
  const bool q = c.options.quick;
  const std::vector<Variant> all = {ModeVariant(ControlMode::kFeedback), PaperVariant(),
                                    ModeVariant(ControlMode::kPredictive), FourierEkfVariant(),
                                    ModeVariant(ControlMode::kOracle)};
  const std::vector<std::string> headers = {"feedback", "paper", "best predictive (default)", "Fourier-EKF baseline",
                                            "oracle"};
  // --quick (CI): the cells its findings need (tests/experiment).
  auto wanted = [&](const std::string& motion, const std::string& mode) {
    if (!q) return true;
    if (motion == "throbbing0" || mode == "oracle") return false;
    if (mode == "paper") return motion == "oscillatory";
    if (mode == "fourier_ekf") return motion == "cardiac";
    return true;
  };
  std::vector<std::string> columns{"motion", "manifold (best predictive)", "passive"};
  columns.insert(columns.end(), headers.begin(), headers.end());
  Table table("rho by control mode and motion, mean ± sd over " + std::to_string(c.seeds) +
                  " seeds (linear; dB below)",
              columns);
  Table db_table("rho in dB by control mode and motion, mean ± sd over " + std::to_string(c.seeds) + " seeds",
                 columns);
  std::string csv = "motion,mode,seed,rho\n";
  std::vector<std::string> notes;
  for (const TableMotion& motion : TableMotions()) {
    std::vector<Variant> variants;
    std::vector<size_t> index;
    for (size_t m = 0; m < all.size(); ++m)
      if (wanted(motion.key, all[m].name)) {
        variants.push_back(all[m]);
        index.push_back(m);
      }
    std::vector<std::string> errors;
    const auto r = RunVariants(c, variants, c.seeds, [&](uint64_t seed) { return motion.make(c, seed); }, &errors);
    std::vector<std::string> row{motion.name, motion.manifold, "1 (by definition)"}, db_row = row;
    db_row[2] = "0.0 dB";
    for (size_t m = 0, v = 0; m < all.size(); ++m) {
      if (v >= index.size() || index[v] != m) {
        row.push_back("not run (--quick)");
        db_row.push_back(row.back());
        continue;
      }
      const MeanSd stats = Summarize(r[v]);
      if (stats.n == 0) {
        row.push_back("cannot run: " + FailureNote(errors[v]));
        db_row.push_back(row.back());
      } else {
        row.push_back(FormatMeanSd(stats, 4));
        db_row.push_back(FormatDb(r[v]));
        if (stats.failed) notes.push_back(motion.name + ", " + headers[m] + ": " + errors[v]);
      }
      for (int i = 0; i < c.seeds; ++i)
        csv += motion.key + "," + all[m].name + "," + std::to_string(i + 1) + "," + FormatNumber(r[v][i], 6) + "\n";
      c.Finding("rho_" + motion.key + "_" + all[m].name, stats.n ? stats.mean : kNaN);
      ++v;
    }
    // Per seed, the strict reading of "prediction never hurts": seeds where
    // the best predictive mode is above feedback.
    auto rhos_of = [&](const std::string& mode) -> const std::vector<double>* {
      for (size_t v = 0; v < variants.size(); ++v)
        if (variants[v].name == mode) return &r[v];
      return nullptr;
    };
    if (const auto *feedback = rhos_of("feedback"), *predictive = rhos_of("predictive"); feedback && predictive) {
      int worse = 0;
      for (int i = 0; i < c.seeds; ++i) worse += (*predictive)[i] > (*feedback)[i];
      c.Finding("seeds_predictive_above_feedback_" + motion.key, worse);
    }
    NRMC_RETURN_IF_ERROR(table.AddRow(row));
    NRMC_RETURN_IF_ERROR(db_table.AddRow(db_row));
  }
  c.Section(table);
  c.Section(db_table);
  std::string text =
      "Runs: 4 points, 100 Hz lockstep, gray-level noise σ = 2, 10 s learning, " +
      FormatNumber(Base(c, "oscillatory", 1).cancel_seconds, 0) +
      " s cancelling (2 s settling excluded), λ = 10/s; seed i is the run's and the motion's. Passive is 1 by "
      "definition (its residual is the reference of ρ). Paper: the paper's method, a one-phase manifold with "
      "the partial 3-D model's depths in the eq. 2 mapping. Best predictive: the default, the depth along the "
      "manifold from the camera's own motion; on cardiac the two-rhythm torus (whose mapping uses the frame's "
      "depths, docs/design.md \"Two rhythms\"). Fourier-EKF: the heart-motion literature's dual Fourier series "
      "with an EKF on two frequencies, in the same loop; it needs two rhythms in the learning frames, so it "
      "cannot run on a motion with one.";
  for (const std::string& n : notes) text += "\n\nFailed runs: " + n;
  c.Text(text);
  return c.Write("cancellation.csv", csv);
}

Status AblationSuite(Context& c) {
  const bool q = c.options.quick;
  std::string csv = "experiment,setting,variant,seed,rho\n";
  auto log = [&](const std::string& experiment, const std::string& setting, const std::string& variant,
                 const std::vector<double>& r) {
    for (size_t i = 0; i < r.size(); ++i)
      csv += experiment + "," + setting + "," + variant + "," + std::to_string(i + 1) + "," + FormatNumber(r[i], 6) + "\n";
  };
  // Frame rate at a fixed gain (lambda in 1/s). A 1 kHz run renders 16000
  // frames (7x a 100 Hz run's): the sweep has at most 3 seeds.
  if (!q) {
    const std::vector<double> rates = {25, 100, 500, 1000};
    const int seeds = std::min(c.seeds, 3);
    const std::vector<Variant> rate_variants = {ModeVariant(ControlMode::kFeedback), PaperVariant(),
                                                ModeVariant(ControlMode::kPredictive), ModeVariant(ControlMode::kOracle)};
    const std::vector<std::string> names = {"feedback", "paper", "best predictive (default)", "oracle"};
    Table rate_table("rho in dB against frame rate (oscillatory, lockstep, λ = 10/s, " + std::to_string(seeds) +
                         " seeds)",
                     {"rate Hz", names[0], names[1], names[2], names[3]});
    std::vector<std::vector<std::vector<double>>> db(rate_variants.size());
    for (double rate : rates) {
      const auto r = RunVariants(c, rate_variants, seeds, [&](uint64_t seed) {
                                   SimulationConfig s = Base(c, "oscillatory", seed);
                                   s.frame_rate_hz = rate;
                                   s.motion.noise_rate_hz = rate;
                                   if (rate >= 500) s.learn_seconds = s.cancel_seconds = 8;
                                   return s;
                                 });
      std::vector<std::string> row{FormatNumber(rate, 0)};
      for (size_t m = 0; m < rate_variants.size(); ++m) {
        row.push_back(FormatDb(r[m]));
        db[m].push_back(ToDb(r[m]));
        log("rate", FormatNumber(rate, 0), rate_variants[m].name, r[m]);
        c.Finding("rho_rate" + FormatNumber(rate, 0) + "_" + rate_variants[m].name, Summarize(r[m]).mean);
      }
      NRMC_RETURN_IF_ERROR(rate_table.AddRow(row));
    }
    c.Section(rate_table);
    std::string text = "From 25 Hz to 1 kHz (mean dB):";
    for (size_t m = 0; m < rate_variants.size(); ++m)
      text += std::string(m ? "," : "") + " " + names[m] + " " + FormatNumber(Summarize(db[m].front()).mean, 1) +
              " -> " + FormatNumber(Summarize(db[m].back()).mean, 1) + " dB";
    c.Text(text + ". Runs at 500 Hz and above learn 8 s and cancel 8 s.");
    Plot plot({800, 500, "Cancellation against frame rate (oscillatory)", "frame rate [Hz]", "rho [dB]", false, false});
    for (size_t m = 0; m < rate_variants.size(); ++m)
      NRMC_RETURN_IF_ERROR(plot.Add(MeanSeries(names[m], rates, db[m])));
    NRMC_RETURN_IF_ERROR(c.Figure(plot, "ablation_rate.png", "rho against frame rate"));
  }

  // Loop delay, with a one-frame horizon and with a horizon covering it.
  const std::vector<double> delays_ms = q ? std::vector<double>{100} : std::vector<double>{0, 25, 50, 100, 150};
  const std::vector<std::string> variants = {"feedback", "predictive, one-frame horizon",
                                             "predictive, horizon covers delay", "oracle, horizon covers delay"};
  Table delay_table("rho in dB against added loop delay (oscillatory, 100 Hz, " + std::to_string(c.seeds) + " seeds)",
                    {"delay ms", variants[0], variants[1], variants[2], variants[3]});
  std::vector<std::vector<std::vector<double>>> db(variants.size());
  for (double delay : delays_ms) {
    const int frames = static_cast<int>(std::lround(delay / 10));
    const std::vector<Variant> vs = {
        ModeVariant(ControlMode::kFeedback),
        {variants[1], [](SimulationConfig* s) { s->horizon_s = 1 / s->frame_rate_hz; }},
        ModeVariant(ControlMode::kPredictive), ModeVariant(ControlMode::kOracle)};
    const auto r = RunVariants(c, vs, c.seeds, [&](uint64_t seed) {
      SimulationConfig s = Base(c, "oscillatory", seed);
      s.delay_frames = frames;
      return s;
    });
    std::vector<std::string> row{FormatNumber(delay, 0)};
    for (size_t v = 0; v < vs.size(); ++v) {
      row.push_back(FormatDb(r[v]));
      db[v].push_back(ToDb(r[v]));
      log("delay", FormatNumber(delay, 0), variants[v], r[v]);
    }
    c.Finding("rho_delay" + FormatNumber(delay, 0) + "_oneframe", Summarize(r[1]).mean);
    c.Finding("rho_delay" + FormatNumber(delay, 0) + "_cover", Summarize(r[2]).mean);
    NRMC_RETURN_IF_ERROR(delay_table.AddRow(row));
  }
  c.Section(delay_table);
  if (delays_ms.size() > 1) {
    Plot plot({800, 500, "Cancellation against added loop delay (oscillatory, 100 Hz)", "delay [ms]", "rho [dB]",
               false, false});
    for (size_t v = 0; v < variants.size(); ++v) NRMC_RETURN_IF_ERROR(plot.Add(MeanSeries(variants[v], delays_ms, db[v])));
    NRMC_RETURN_IF_ERROR(c.Figure(plot, "ablation_delay.png", "rho against loop delay"));
  }
  c.Text("With a delay, every controller takes its error where the features will be when the twist acts "
         "(commands in flight, and for the predictive modes the object's predicted lead over the horizon).");
  return c.Write("ablation.csv", csv);
}

// ---------------------------------------------------------------- textured (experiment/textured_suite.h)
Status TexturedSuite(Context& c) {
  return RunTexturedSuite(c.options, c.seeds, c.threads,
                          [&c](const std::string& motion, uint64_t seed) { return Base(c, motion, seed); }, c.result);
}

}  // namespace

const std::vector<std::string>& SuiteNames() {
  static const std::vector<std::string> names = {"manifold", "prediction", "robustness", "throbbing", "cancellation",
                                                 "ablation", "textured"};
  return names;
}

Result<SuiteResult> RunSuite(const std::string& name, const SuiteOptions& options) {
  static const std::map<std::string, std::pair<Status (*)(Context&), int>> suites = {
      {"manifold", {ManifoldSuite, 1}},     {"prediction", {PredictionSuite, 10}},
      {"robustness", {RobustnessSuite, 20}}, {"throbbing", {ThrobbingSuite, 5}},
      {"cancellation", {CancellationSuite, 10}}, {"ablation", {AblationSuite, 5}},
      {"textured", {TexturedSuite, 3}}};
  const auto it = suites.find(name);
  if (it == suites.end()) {
    std::string known;
    for (const auto& n : SuiteNames()) known += (known.empty() ? "" : ", ") + n;
    return Status::InvalidArgument("unknown suite '" + name + "' (known: " + known + ")");
  }
  if (options.seeds < 0) return Status::InvalidArgument("seeds must be >= 0");
  std::error_code ec;
  std::filesystem::create_directories(options.out_dir, ec);
  if (ec) return Status::Io("cannot create " + options.out_dir + ": " + ec.message());
  SuiteResult result;
  result.name = name;
  Context c;
  c.options = options;
  c.seeds = options.seeds > 0 ? options.seeds : (options.quick ? 2 : it->second.second);
  if (name == "robustness" && options.quick && options.seeds == 0) c.seeds = 3;
  c.threads = options.threads > 0 ? options.threads : std::max(1u, std::thread::hardware_concurrency());
  c.result = &result;
  result.markdown = "## " + name + "\n\n";
  NRMC_RETURN_IF_ERROR(it->second.first(c));
  return result;
}

}  // namespace nrmc
