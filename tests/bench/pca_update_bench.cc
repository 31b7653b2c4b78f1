// Google Benchmark program for the incremental PCA update: merging a
// batch of b = 10 or 100 new frames into an IncrementalPca that already holds
// M = 1k, 10k or 100k frames, against recomputing FitPca over all M + b frames,
// for N = 4 points (D = 8, full rank) and N = 1000 points (D = 2000, max_rank
// 16), and how close the incremental result is to the recompute.
//
// Data (built outside the timed regions, deterministic): appearance-like,
// exactly low rank: the mean is the reference-view appearance (normalised
// coordinates) of the default object, plus 5 periodic modes along seeded
// orthonormal directions (a loop at the fundamental and harmonics 2-4 of the
// 0.5 Hz motion sampled at 100 Hz, so frame j repeats frame j mod 200;
// variances 1 : 0.25 : 0.04 : 0.01 : 0.0025, the first that of the default
// sway's first mode), plus white noise of 1e-4 of the per-coordinate signal
// RMS ("noise:1": 1e-5 in normalised coordinates, 0.008 px at f = 800, about
// the detector's noise on clean images) or none ("noise:0").
//
// The held state is real: frames 0..M-1 are fed in batches of 100 (once per
// (N, noise), snapshots at each M), and every timed update restores that
// snapshot with IncrementalPca::FromState (untimed) and merges frames M..M+b-1,
// so every repetition does the same work. Both sides are timed by hand
// (UseManualTime) with the wall clock and the thread CPU clock; the machine is
// shared, so the summary's speed-up uses CPU medians (wall in parentheses).
// Accuracy, computed in BM_Recompute from its FitPca result (the project's
// LearnOptions().pca, which selects k): the largest principal angle between
// the top-k subspaces (from its sine) and the largest relative error of the
// top-k eigenvalues.
//
// The recompute at D = 2000 is one iteration per repetition (seconds to
// minutes); M = 100k (1.6 GB of data) is registered for b = 100 only and is
// slow (see BENCHMARKS.md); split the run with --benchmark_filter.
//
// main() runs the benchmarks and prints a summary table joining the two sides
// of each case measured in this run. It also keeps freed heap memory in the
// process (mallopt), see there.
#include <benchmark/benchmark.h>
#include <malloc.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include <Eigen/Core>
#include <Eigen/QR>
#include <Eigen/SVD>

#include "core/appearance_model.h"
#include "core/camera.h"
#include "core/incremental_pca.h"
#include "core/motion.h"
#include "core/random.h"
#include "core/status.h"
#include "core/subspace.h"

namespace nrmc {
namespace {

constexpr double kDt = 0.01;          // 100 Hz
constexpr int kPeriodFrames = 200;    // the default sway: 0.5 Hz
// Five modes: an elliptical loop at the fundamental plus harmonics 2-4, with
// variances 1 : 0.25 : 0.04 : 0.01 : 0.0025 (k = 3 at theta = 0.99).
constexpr int kModes = 5;
constexpr double kModeAmplitude[kModes] = {1, 0.5, 0.2, 0.1, 0.05};
constexpr double kModeHarmonic[kModes] = {1, 1, 2, 3, 4};
constexpr double kModePhase[kModes] = {0, M_PI / 2, 0.3, 1.1, 2.0};
constexpr double kNoiseRel = 1e-4;    // of the per-coordinate signal RMS
constexpr int kFeedBatch = 100;       // how the held state was built
constexpr int kMaxRankLarge = 16;     // max_rank at D = 2000 (D = 8: full rank)
const int kHeld[] = {1000, 10000, 100000};

// Records the build facts in the benchmark context.
[[maybe_unused]] const bool kContextAdded = [] {
  benchmark::AddCustomContext("eigen_simd", Eigen::SimdInstructionSetsInUse());
  return true;
}();

bool SkipIfError(benchmark::State& state, const Status& status) {
  if (status.ok()) return false;
  state.SkipWithError(status.ToString().c_str());
  return true;
}

double ThreadCpuSeconds() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// Wall and CPU seconds of one call of `f`.
template <typename F>
std::pair<double, double> Time(F&& f) {
  const auto w0 = std::chrono::steady_clock::now();
  const double c0 = ThreadCpuSeconds();
  f();
  const double c1 = ThreadCpuSeconds();
  const auto w1 = std::chrono::steady_clock::now();
  return {std::chrono::duration<double>(w1 - w0).count(), c1 - c0};
}

// An endless deterministic stream of appearance frames (see the file comment).
class AppearanceStream {
 public:
  static Result<AppearanceStream> Make(int n, bool noisy) {
    ObjectConfig object;
    object.num_points = n;
    object.size_m = n >= 100 ? 0.4 : 0.2;
    NRMC_ASSIGN_OR_RETURN(std::unique_ptr<MotionModel> motion, MakeMotion(MotionConfig{}, object));
    // The scale of the real sway: the first mode's standard deviation over a period.
    Eigen::MatrixXd period(2 * n, kPeriodFrames);
    for (int j = 0; j < kPeriodFrames; ++j) {
      NRMC_ASSIGN_OR_RETURN(Eigen::Matrix2Xd xy, ProjectNormalized(ToCamera(Pose::Identity(), motion->Points(j * kDt))));
      period.col(j) = Flatten(xy);
    }
    NRMC_ASSIGN_OR_RETURN(Subspace sway, FitPca(period, PcaOptions{1.0}));
    const int d = 2 * n;
    AppearanceStream s;
    s.mean_ = sway.mean;
    // Orthonormal mode directions (seeded), periodic coefficients.
    Eigen::MatrixXd g(d, kModes);
    for (int i = 0; i < g.size(); ++i) g.data()[i] = GaussianAt(5, i);
    s.modes_ = Eigen::HouseholderQR<Eigen::MatrixXd>(g).householderQ() * Eigen::MatrixXd::Identity(d, kModes);
    s.coeffs_.resize(kModes, kPeriodFrames);
    const double scale = std::sqrt(2 * sway.eigenvalues(0));  // sd of a sine of amplitude a: a / sqrt(2)
    for (int j = 0; j < kPeriodFrames; ++j) {
      const double phase = 2 * M_PI * j / kPeriodFrames;
      for (int i = 0; i < kModes; ++i)
        s.coeffs_(i, j) = scale * kModeAmplitude[i] * std::sin(kModeHarmonic[i] * phase + kModePhase[i]);
    }
    const double signal_rms = std::sqrt(s.coeffs_.squaredNorm() / kPeriodFrames / d);
    s.noise_sd_ = noisy ? kNoiseRel * signal_rms : 0.0;
    return s;
  }

  int dim() const { return static_cast<int>(mean_.size()); }
  int modes() const { return static_cast<int>(modes_.cols()); }
  double noise_sd() const { return noise_sd_; }

  // Frames [first, first + count) as columns.
  Eigen::MatrixXd Frames(int64_t first, int64_t count) const {
    Eigen::MatrixXd a(dim(), count);
    for (int64_t j = 0; j < count; ++j) {
      const int64_t frame = first + j;
      a.col(j) = mean_ + modes_ * coeffs_.col(frame % kPeriodFrames);
      if (noise_sd_ > 0)
        for (int i = 0; i < dim(); ++i)
          a(i, j) += noise_sd_ * GaussianAt(97, static_cast<uint64_t>(frame) * dim() + i);
    }
    return a;
  }

 private:
  Eigen::VectorXd mean_;
  Eigen::MatrixXd modes_;   // D x r, orthonormal
  Eigen::MatrixXd coeffs_;  // r x period
  double noise_sd_ = 0;
};

IncrementalPcaOptions UpdateOptions(int dim) {
  IncrementalPcaOptions o;
  o.max_rank = dim > 100 ? kMaxRankLarge : 0;
  return o;
}

// The stream and the snapshots of the state holding M frames, per (N, noise),
// extended on demand (the cases run in increasing M).
struct Held {
  AppearanceStream stream;
  IncrementalPca builder;
  int64_t fed = 0;
  std::map<int, IncrementalPcaState> states;  // M -> state after frames 0..M-1
  double build_cpu_seconds = 0;
};

Result<const IncrementalPcaState*> HeldState(Held* held, int m) {
  auto it = held->states.find(m);
  if (it != held->states.end()) return &it->second;
  if (m < held->fed || m % kFeedBatch != 0)
    return Status::Internal("held state for M = " + std::to_string(m) + " cannot be built");
  const double t0 = ThreadCpuSeconds();
  for (; held->fed < m; held->fed += kFeedBatch)
    NRMC_RETURN_IF_ERROR(held->builder.Update(held->stream.Frames(held->fed, kFeedBatch)));
  held->build_cpu_seconds += ThreadCpuSeconds() - t0;
  std::fprintf(stderr, "[held] D = %d, %d modes, noise sd %.3g: M = %d built (%.1f s CPU so far), rank %d\n",
               held->stream.dim(), held->stream.modes(), held->stream.noise_sd(), m, held->build_cpu_seconds,
               held->builder.rank());
  return &held->states.emplace(m, held->builder.state()).first->second;
}

Result<Held*> GetHeld(int n, bool noisy) {
  static std::map<std::pair<int, bool>, std::unique_ptr<Held>> cache;
  auto it = cache.find({n, noisy});
  if (it != cache.end()) return it->second.get();
  NRMC_ASSIGN_OR_RETURN(AppearanceStream stream, AppearanceStream::Make(n, noisy));
  const int dim = stream.dim();
  auto held = std::make_unique<Held>(Held{std::move(stream), IncrementalPca(dim, UpdateOptions(dim)), 0, {}, 0});
  return cache.emplace(std::make_pair(n, noisy), std::move(held)).first->second.get();
}

// One case: N points, M held frames, batch size b, noise on/off.
struct Case {
  int n, m, batch;
  bool noisy;
  bool operator<(const Case& o) const {
    return std::tie(n, noisy, m, batch) < std::tie(o.n, o.noisy, o.m, o.batch);
  }
};

Case CaseOf(const benchmark::State& state) {
  return {static_cast<int>(state.range(0)), static_cast<int>(state.range(1)), static_cast<int>(state.range(2)),
          state.range(3) != 0};
}

void BM_Update(benchmark::State& state) {
  const Case c = CaseOf(state);
  auto held = GetHeld(c.n, c.noisy);
  if (SkipIfError(state, held.status())) return;
  auto start = HeldState(*held, c.m);
  if (SkipIfError(state, start.status())) return;
  const int dim = (*held)->stream.dim();
  const Eigen::MatrixXd batch = (*held)->stream.Frames(c.m, c.batch);
  double cpu = 0;
  int rank = 0;
  for (auto _ : state) {
    auto pca = IncrementalPca::FromState(dim, UpdateOptions(dim), **start);  // not timed
    if (SkipIfError(state, pca.status())) return;
    Status st;
    const auto [wall, cpu_one] = Time([&] { st = pca->Update(batch); });
    if (SkipIfError(state, st)) return;
    state.SetIterationTime(wall);
    cpu += cpu_one;
    rank = pca->rank();
    benchmark::DoNotOptimize(pca->singular_values().data());
  }
  state.counters["D"] = dim;
  state.counters["rank"] = rank;
  state.counters["cpu_us"] = 1e6 * cpu / static_cast<double>(state.iterations());
}

// Frames 0..M+b-1; one matrix at a time (D = 2000, M = 100k is 1.6 GB).
const Eigen::MatrixXd& RecomputeData(const AppearanceStream& stream, const Case& c) {
  static Case key{-1, -1, -1, false};
  static Eigen::MatrixXd data;
  if (key.n != c.n || key.m != c.m || key.batch != c.batch || key.noisy != c.noisy) {
    data.resize(0, 0);
    data = stream.Frames(0, static_cast<int64_t>(c.m) + c.batch);
    key = c;
  }
  return data;
}

double MaxPrincipalAngle(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(a - b * (b.transpose() * a));
  return std::asin(std::clamp(svd.singularValues()(0), 0.0, 1.0));
}

void BM_Recompute(benchmark::State& state) {
  const Case c = CaseOf(state);
  auto held = GetHeld(c.n, c.noisy);
  if (SkipIfError(state, held.status())) return;
  auto start = HeldState(*held, c.m);
  if (SkipIfError(state, start.status())) return;
  const AppearanceStream& stream = (*held)->stream;
  const Eigen::MatrixXd& data = RecomputeData(stream, c);
  const PcaOptions options = LearnOptions().pca;
  Result<Subspace> fit = Status::Internal("not run");
  double cpu = 0;
  for (auto _ : state) {
    const auto [wall, cpu_one] = Time([&] { fit = FitPca(data, options); });
    if (SkipIfError(state, fit.status())) return;
    state.SetIterationTime(wall);
    cpu += cpu_one;
    benchmark::DoNotOptimize(fit->basis.data());
  }
  // Accuracy of the incremental update of the same case against this fit.
  const int dim = stream.dim();
  auto pca = IncrementalPca::FromState(dim, UpdateOptions(dim), **start);
  if (SkipIfError(state, pca.status())) return;
  if (SkipIfError(state, pca->Update(stream.Frames(c.m, c.batch)))) return;
  auto inc_subspace = pca->ToSubspace(options);
  if (SkipIfError(state, inc_subspace.status())) return;
  const int k = std::min(fit->k(), pca->rank());
  const Eigen::VectorXd ev = pca->Eigenvalues();
  double eig_rel = 0;
  for (int i = 0; i < k; ++i)
    eig_rel = std::max(eig_rel, std::abs(ev(i) - fit->eigenvalues(i)) / fit->eigenvalues(i));
  state.counters["D"] = dim;
  state.counters["k"] = fit->k();
  state.counters["k_inc"] = inc_subspace->k();
  state.counters["rank"] = pca->rank();
  state.counters["angle"] = k > 0 ? MaxPrincipalAngle(pca->basis().leftCols(k), fit->basis.leftCols(k)) : 0.0;
  state.counters["eig_rel"] = eig_rel;
  state.counters["cpu_s"] = cpu / static_cast<double>(state.iterations());
}

double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const size_t h = v.size() / 2;
  return v.size() % 2 ? v[h] : 0.5 * (v[h - 1] + v[h]);
}

std::string Seconds(double s) {
  char buf[32];
  if (std::isnan(s)) return "-";
  if (s < 1e-3) std::snprintf(buf, sizeof buf, "%.1f us", s * 1e6);
  else if (s < 1) std::snprintf(buf, sizeof buf, "%.2f ms", s * 1e3);
  else std::snprintf(buf, sizeof buf, "%.2f s", s);
  return buf;
}

// What the summary table needs from the runs of one case.
struct Row {
  std::vector<double> update_wall, update_cpu;        // per repetition: seconds per update
  std::vector<double> recompute_wall, recompute_cpu;  // per repetition: seconds per FitPca
  int64_t recompute_iterations = 0;
  int k = -1, k_incremental = -1, rank = -1;
  double angle = -1, eig_rel = -1;
};

// The console output plus a summary table joining the two sides of each case;
// it only sees the final runs (not Google Benchmark's iteration-count trials).
class SummaryReporter : public benchmark::ConsoleReporter {
 public:
  SummaryReporter() : ConsoleReporter(isatty(fileno(stdout)) ? OO_ColorTabular : OO_Tabular) {}

  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& run : runs) {
      if (run.run_type != Run::RT_Iteration || run.error_occurred || run.iterations == 0) continue;
      Case c{};
      int noise = 0;
      if (std::sscanf(run.run_name.args.c_str(), "N:%d/M:%d/batch:%d/noise:%d", &c.n, &c.m, &c.batch, &noise) != 4)
        continue;
      c.noisy = noise != 0;
      Row& row = rows_[c];
      const double wall = run.real_accumulated_time / static_cast<double>(run.iterations);
      auto counter = [&](const char* name) {
        auto it = run.counters.find(name);
        return it == run.counters.end() ? NAN : it->second.value;
      };
      if (run.run_name.function_name == "BM_Update") {
        row.update_wall.push_back(wall);
        row.update_cpu.push_back(1e-6 * counter("cpu_us"));
      } else if (run.run_name.function_name == "BM_Recompute") {
        row.recompute_wall.push_back(wall);
        row.recompute_cpu.push_back(counter("cpu_s"));
        row.recompute_iterations += run.iterations;
        row.k = static_cast<int>(counter("k"));
        row.k_incremental = static_cast<int>(counter("k_inc"));
        row.rank = static_cast<int>(counter("rank"));
        row.angle = counter("angle");
        row.eig_rel = counter("eig_rel");
      }
    }
    ConsoleReporter::ReportRuns(runs);
  }

  void PrintSummary() const {
    std::printf(
        "\nSummary: medians over repetitions; speed-up = recompute / update in CPU time (wall in parentheses);\n"
        "accuracy of the updated state against the recompute: largest principal angle of the top-k subspaces,\n"
        "largest relative error of the top-k eigenvalues (k selected by FitPca with LearnOptions().pca).\n"
        "| N | D | noise | M held | batch | update CPU (wall) | recompute CPU (wall) | recompute reps x iters | "
        "speed-up CPU (wall) | k (incremental) | rank | max angle (rad) | max eig rel err |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (const auto& [c, row] : rows_) {
      const double u_cpu = Median(row.update_cpu), u_wall = Median(row.update_wall);
      const double r_cpu = Median(row.recompute_cpu), r_wall = Median(row.recompute_wall);
      char speed[64] = "-";
      if (!std::isnan(u_cpu) && !std::isnan(r_cpu))
        std::snprintf(speed, sizeof speed, "%.0fx (%.0fx)", r_cpu / u_cpu, r_wall / u_wall);
      char acc[96] = "- | -";
      if (row.angle >= 0) std::snprintf(acc, sizeof acc, "%.2e | %.2e", row.angle, row.eig_rel);
      char k[32] = "-";
      if (row.k >= 0) std::snprintf(k, sizeof k, "%d (%d)", row.k, row.k_incremental);
      char reps[32] = "not run";
      if (!row.recompute_cpu.empty())
        std::snprintf(reps, sizeof reps, "%zu x %lld", row.recompute_cpu.size(),
                      static_cast<long long>(row.recompute_iterations));
      std::printf("| %d | %d | %s | %d | %d | %s (%s) | %s (%s) | %s | %s | %s | %s | %s |\n", c.n, 2 * c.n,
                  c.noisy ? "1e-4" : "0", c.m, c.batch, Seconds(u_cpu).c_str(), Seconds(u_wall).c_str(),
                  Seconds(r_cpu).c_str(), Seconds(r_wall).c_str(), reps, speed, k,
                  row.rank >= 0 ? std::to_string(row.rank).c_str() : "-", acc);
    }
    std::fflush(stdout);
  }

 private:
  std::map<Case, Row> rows_;
};

void RegisterAll() {
  const std::vector<std::string> names = {"N", "M", "batch", "noise"};
  auto add = [&](const char* name, void (*fn)(benchmark::State&), const Case& c) {
    auto* b = benchmark::RegisterBenchmark(name, fn)
                  ->ArgNames(names)
                  ->Args({c.n, c.m, c.batch, c.noisy ? 1 : 0})
                  ->UseManualTime()
                  ->Unit(benchmark::kMicrosecond);
    return b;
  };
  std::vector<Case> cases;
  for (int n : {4, 1000})
    for (int m : kHeld)
      for (int batch : {10, 100}) cases.push_back({n, m, batch, true});
  // Noise-free (exactly low rank): the truncated update is exact there.
  for (int m : {1000, 10000})
    for (int batch : {10, 100}) cases.push_back({1000, m, batch, false});
  for (const Case& c : cases) {
    add("BM_Update", BM_Update, c)->Repetitions(5)->MinTime(0.2);
    if (c.n < 100) {
      add("BM_Recompute", BM_Recompute, c)->Repetitions(5)->MinTime(0.2)->Unit(benchmark::kMillisecond);
    } else if (c.m <= 1000) {
      add("BM_Recompute", BM_Recompute, c)->Repetitions(3)->Iterations(1)->Unit(benchmark::kMillisecond);
    } else if (c.m <= 10000 || c.batch == 100) {
      // Tens of seconds (10k) to minutes (100k) per FitPca: measured once.
      add("BM_Recompute", BM_Recompute, c)->Repetitions(1)->Iterations(1)->Unit(benchmark::kMillisecond);
    }
  }
}

}  // namespace
}  // namespace nrmc

int main(int argc, char** argv) {
  // Keep freed heap memory in the process: by default glibc returns it to the
  // OS after every large free, and the page faults of re-growing it (costly in
  // this VM) made FitPca at D = 8, M = 1k five times slower than its arithmetic
  // (and not M = 10k). Blocks above 32 MB (glibc's cap) are still mmap'ed.
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  nrmc::RegisterAll();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  nrmc::SummaryReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  reporter.PrintSummary();
  benchmark::Shutdown();
  return 0;
}
