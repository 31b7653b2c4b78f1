// Google Benchmark programs for the core library (nrmc_core).
//
// What is measured (all data is built outside the timed loops, with fixed seeds):
//  1. The manifold predictor: an AppearanceModel learned from M = 1000 frames
//     (10 s at 100 Hz) of the default oscillatory motion, N = 4 and N = 1000
//     points, with detector-like centroid noise (0.005 px; also 0.067 px, the
//     level of a noisy image, at N = 1000); per frame,
//     AppearancePredictor::Observe of unseen frames (subspace coordinates +
//     gated MAP phase update), Manifold::ProjectGlobal of their coefficients
//     and PredictAppearance; also LearnAppearanceModel.
//  2. FitPca on D x M appearance data, D in {8, 80, 800, 2000} at M = 1000
//     and M in {100, 1000, 10000} at D = 8.
//  3. The control law: ComputeTwist (predictive, with a feed-forward) and
//     InteractionMatrix alone, N = 4 ... 1000 points of a planar grid at 1 m.
//  4. The camera simulator and detector at 640 x 480: RenderBlobs (radius
//     3 px), DetectBlobs and both, N = 4 / 100 / 1000 blobs, gray-level noise
//     sigma 0 and 5; FeatureTracker::Update.
//  5. The in-process closed loop: RunSimulation (10 s learning + 2 s
//     cancelling at 100 Hz, N = 4 and 49 points), reported per simulated frame.
//
// Every benchmark reports wall-clock time (UseRealTime): OpenCV may run parts
// of an image operation on its own worker threads, which the default
// per-thread CPU time would not see. "items" are frames (one Observe, one
// projection, one control step, one image, one simulated frame).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/appearance_model.h"
#include "core/camera.h"
#include "core/closed_loop.h"
#include "core/control.h"
#include "core/detect.h"
#include "core/feature_tracker.h"
#include "core/lk_tracker.h"
#include "core/manifold.h"
#include "core/motion.h"
#include "core/random.h"
#include "core/render.h"
#include "core/status.h"
#include "core/subspace.h"
#include "core/surface.h"

namespace nrmc {
namespace {

constexpr double kDt = 0.01;               // 100 Hz, the simulator's default frame rate
constexpr int kTrainFrames = 1000;         // M: 10 s = 5 periods of the 0.5 Hz sway
constexpr int kUnseenFrames = 1000;        // also 5 periods, so the sequence loops seamlessly
constexpr double kFocalPx = 800.0;         // default Intrinsics::fx
// Centroid noise of DetectBlobs: ~0.004 px RMS on a noise-free 8-bit render
// (the simulator's default), ~0.067 px at gray-level noise sigma 5.
constexpr int kCleanNoiseMpx = 5;   // milli-pixels
constexpr int kNoisyNoiseMpx = 67;
constexpr double kDetectorNoisePx = kCleanNoiseMpx * 1e-3;

// Records the machine-independent build facts in the benchmark context.
[[maybe_unused]] const bool kContextAdded = [] {
  benchmark::AddCustomContext("eigen_simd", Eigen::SimdInstructionSetsInUse());
  benchmark::AddCustomContext("opencv_threads", std::to_string(cv::getNumThreads()));
  return true;
}();

// Computes a value once per key and keeps it for the whole run (each call
// site has its own cache: Make is a distinct lambda type there).
template <typename T, typename Make>
const T& Cached(int key, Make make) {
  static std::map<int, T> cache;
  auto it = cache.find(key);
  if (it == cache.end()) it = cache.emplace(key, make()).first;
  return it->second;
}

// Skips the benchmark with the status message; returns true if it did.
bool SkipIfError(benchmark::State& state, const Status& status) {
  if (status.ok()) return false;
  state.SkipWithError(status.ToString().c_str());
  return true;
}

// The object: N points on a square grid 1 m ahead (wider for large N).
ObjectConfig Object(int n) {
  ObjectConfig o;
  o.num_points = n;
  o.size_m = n >= 100 ? 0.4 : 0.2;
  return o;
}

// Reference-view appearances (2N x frames, normalised coordinates) of the
// default oscillatory motion at t0 + j dt, plus white detector-like noise of
// noise_px pixels (deterministic for `seed`).
Result<Eigen::MatrixXd> Appearances(int n, int frames, double t0, double noise_px, uint64_t seed) {
  NRMC_ASSIGN_OR_RETURN(std::unique_ptr<MotionModel> motion, MakeMotion(MotionConfig{}, Object(n)));
  Eigen::MatrixXd a(2 * n, frames);
  for (int j = 0; j < frames; ++j) {
    NRMC_ASSIGN_OR_RETURN(Eigen::Matrix2Xd xy,
                          ProjectNormalized(ToCamera(Pose::Identity(), motion->Points(t0 + j * kDt))));
    a.col(j) = Flatten(xy);
  }
  for (Eigen::Index i = 0; i < a.size(); ++i) a.data()[i] += noise_px / kFocalPx * GaussianAt(seed, i);
  return a;
}

std::vector<Eigen::VectorXd> Columns(const Eigen::MatrixXd& m) {
  std::vector<Eigen::VectorXd> cols;
  for (Eigen::Index j = 0; j < m.cols(); ++j) cols.emplace_back(m.col(j));
  return cols;
}

// ---------------------------------------------------------------------------
// 1. Projection onto the manifold.

struct ProjectionData {
  Eigen::MatrixXd training;             // 2N x M
  AppearanceModel model;                // learned from `training`
  double t0 = 0;                        // time of unseen[0]
  std::vector<Eigen::VectorXd> unseen;  // appearances between the training samples
  std::vector<Eigen::VectorXd> coeffs;  // their subspace coordinates
};

// Training on [0, 10 s); unseen frames from 10.0037 s on, 0.37 frame off the
// training grid and with their own noise, so none equals a training frame.
Result<ProjectionData> MakeProjectionData(int n, double noise_px) {
  NRMC_ASSIGN_OR_RETURN(Eigen::MatrixXd training, Appearances(n, kTrainFrames, 0.0, noise_px, 11));
  NRMC_ASSIGN_OR_RETURN(AppearanceModel model, LearnAppearanceModel(training, kDt, LearnOptions{}));
  const double t0 = (kTrainFrames + 0.37) * kDt;
  NRMC_ASSIGN_OR_RETURN(Eigen::MatrixXd unseen, Appearances(n, kUnseenFrames, t0, noise_px, 12));
  const Eigen::MatrixXd coeffs = model.subspace.basis.transpose() * (unseen.colwise() - model.subspace.mean);
  return ProjectionData{std::move(training), std::move(model), t0, Columns(unseen), Columns(coeffs)};
}

// Args: N points, centroid noise in milli-pixels.
const Result<ProjectionData>& GetProjectionData(const benchmark::State& state) {
  const int n = static_cast<int>(state.range(0)), noise_mpx = static_cast<int>(state.range(1));
  return Cached<Result<ProjectionData>>(n * 1000 + noise_mpx,
                                        [=] { return MakeProjectionData(n, noise_mpx * 1e-3); });
}

// Feeds unseen frame i (time t0 + i dt; the frames repeat every 5 periods).
Result<Observation> ObserveFrame(const ProjectionData& data, AppearancePredictor* predictor, int64_t i) {
  return predictor->Observe(data.unseen[i % data.unseen.size()], data.t0 + static_cast<double>(i) * kDt);
}

// A predictor that has acquired the phase on the first unseen frames; *next
// is the index of the next frame to feed.
Result<std::unique_ptr<AppearancePredictor>> AcquiredPredictor(const ProjectionData& data, int64_t* next) {
  auto predictor = std::make_unique<AppearancePredictor>(&data.model, PhaseTrackerOptions{});
  for (*next = 0; !predictor->ready(); ++*next) {
    if (*next > 100) return Status::Internal("predictor did not acquire the phase");
    NRMC_RETURN_IF_ERROR(ObserveFrame(data, predictor.get(), *next).status());
  }
  return predictor;
}

void SetModelCounters(benchmark::State& state, const ProjectionData& data) {
  state.counters["D"] = data.model.subspace.dim();
  state.counters["k"] = data.model.subspace.k();
  state.SetItemsProcessed(state.iterations());
}

void BM_Observe(benchmark::State& state) {
  const auto& data = GetProjectionData(state);
  if (SkipIfError(state, data.status())) return;
  int64_t i = 0;
  auto predictor = AcquiredPredictor(*data, &i);
  if (SkipIfError(state, predictor.status())) return;
  double distance = 0;
  for (auto _ : state) {
    auto obs = ObserveFrame(*data, predictor->get(), i++);
    if (SkipIfError(state, obs.status())) break;
    distance += obs->manifold_distance;
    benchmark::DoNotOptimize(obs);
  }
  SetModelCounters(state, *data);
  // Mean ||c - g(phi*)||: stays at the noise level while the tracker follows.
  state.counters["distance"] = benchmark::Counter(distance, benchmark::Counter::kAvgIterations);
}

void BM_ProjectGlobal(benchmark::State& state) {
  const auto& data = GetProjectionData(state);
  if (SkipIfError(state, data.status())) return;
  size_t j = 0;
  for (auto _ : state) {
    Projection p = data->model.manifold.ProjectGlobal(data->coeffs[j]);
    benchmark::DoNotOptimize(p);
    j = (j + 1) % data->coeffs.size();
  }
  SetModelCounters(state, *data);
}

void BM_PredictAppearance(benchmark::State& state) {
  const auto& data = GetProjectionData(state);
  if (SkipIfError(state, data.status())) return;
  int64_t i = 0;
  auto predictor = AcquiredPredictor(*data, &i);
  if (SkipIfError(state, predictor.status())) return;
  const double t_last = (*predictor)->last_time();
  int j = 0;
  for (auto _ : state) {
    // One frame ahead, with a varying sub-frame offset.
    Eigen::VectorXd a = (*predictor)->PredictAppearance(t_last + kDt * (1.0 + 0.01 * j));
    benchmark::DoNotOptimize(a.data());
    benchmark::ClobberMemory();
    j = (j + 1) % 100;
  }
  SetModelCounters(state, *data);
}

void BM_LearnAppearanceModel(benchmark::State& state) {
  const auto& data = GetProjectionData(state);
  if (SkipIfError(state, data.status())) return;
  for (auto _ : state) {
    auto model = LearnAppearanceModel(data->training, kDt, LearnOptions{});
    if (SkipIfError(state, model.status())) break;
    benchmark::DoNotOptimize(model);
  }
  state.counters["D"] = data->model.subspace.dim();
  state.counters["M"] = kTrainFrames;
}

void ProjectionArgs(benchmark::internal::Benchmark* b) {
  b->ArgNames({"N", "noise_mpx"})->Args({4, kCleanNoiseMpx})->Args({1000, kCleanNoiseMpx});
  b->Args({1000, kNoisyNoiseMpx})->UseRealTime();
}
BENCHMARK(BM_Observe)->Apply(ProjectionArgs)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ProjectGlobal)->Apply(ProjectionArgs)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PredictAppearance)->Apply(ProjectionArgs)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_LearnAppearanceModel)->Apply(ProjectionArgs)->Unit(benchmark::kMillisecond);

// ---------------------------------------------------------------------------
// 2. PCA fit scaling: real appearance data (N = D / 2 points, M frames).

void BM_FitPca(benchmark::State& state) {
  const int d = static_cast<int>(state.range(0)), m = static_cast<int>(state.range(1));
  const auto data = Appearances(d / 2, m, 0.0, kDetectorNoisePx, 21);
  if (SkipIfError(state, data.status())) return;
  const PcaOptions options = LearnOptions{}.pca;
  int k = 0;
  for (auto _ : state) {
    auto subspace = FitPca(*data, options);
    if (SkipIfError(state, subspace.status())) break;
    k = subspace->k();
    benchmark::DoNotOptimize(subspace);
  }
  state.counters["k"] = k;
  state.SetComplexityN(m);
}

// The D sweep (M = 1000) and the M sweep (D = 8, with an O(M) fit).
BENCHMARK(BM_FitPca)->ArgNames({"D", "M"})->ArgsProduct({{8, 80, 800, 2000}, {1000}})
    ->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FitPca)->ArgNames({"D", "M"})->ArgsProduct({{8}, {100, 1000, 10000}})
    ->Complexity(benchmark::oN)->UseRealTime()->Unit(benchmark::kMillisecond);

// ---------------------------------------------------------------------------
// 3. Control law.

// N points of a 0.3 m planar grid at 1 m: desired features from the reference
// view, current ones after a small object displacement (~2 deg, ~2 cm), depths
// from the displaced points, and as feed-forward the image velocity L V_obj of
// a rigid object motion (5 cm/s, 0.2 rad/s).
Result<ControlInput> MakeControlInput(int n) {
  ObjectConfig object;
  object.num_points = n;
  object.size_m = 0.3;
  NRMC_ASSIGN_OR_RETURN(Eigen::Matrix3Xd grid, MakeRestShape(object));
  const Eigen::Matrix3Xd current = ToCamera(MakePose({0.02, -0.03, 0.01}, {0.01, -0.005, 0.02}), grid);
  ControlInput in;
  NRMC_ASSIGN_OR_RETURN(in.xy_desired, ProjectNormalized(grid));
  NRMC_ASSIGN_OR_RETURN(in.xy, ProjectNormalized(current));
  in.depth = current.row(2).transpose();
  NRMC_ASSIGN_OR_RETURN(Eigen::MatrixXd l, InteractionMatrix(in.xy, in.depth));
  Vector6d v_obj;
  v_obj << 0.05, -0.02, 0.01, 0.1, -0.2, 0.05;
  in.feedforward = l * v_obj;
  return in;
}

void BM_ComputeTwist(benchmark::State& state) {
  const auto in = MakeControlInput(static_cast<int>(state.range(0)));
  if (SkipIfError(state, in.status())) return;
  ControlOptions options;
  options.mode = ControlMode::kPredictive;
  for (auto _ : state) {
    auto out = ComputeTwist(*in, options);
    if (SkipIfError(state, out.status())) break;
    benchmark::DoNotOptimize(out);
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_InteractionMatrix(benchmark::State& state) {
  const auto in = MakeControlInput(static_cast<int>(state.range(0)));
  if (SkipIfError(state, in.status())) return;
  for (auto _ : state) {
    auto l = InteractionMatrix(in->xy, in->depth);
    if (SkipIfError(state, l.status())) break;
    benchmark::DoNotOptimize(l);
  }
  state.SetItemsProcessed(state.iterations());
}

BENCHMARK(BM_ComputeTwist)->ArgName("N")->Arg(4)->Arg(16)->Arg(100)->Arg(1000)
    ->UseRealTime()->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_InteractionMatrix)->ArgName("N")->Arg(4)->Arg(16)->Arg(100)->Arg(1000)
    ->UseRealTime()->Unit(benchmark::kMicrosecond);

// ---------------------------------------------------------------------------
// 4. Render + detect at 640 x 480, and feature tracking.

// N blob centres on a grid centred in the image (spacing <= 60 px; 15.7 px at
// N = 1000), with fixed sub-pixel offsets of up to +-0.25 px, plus `shift`.
std::vector<Eigen::Vector2d> BlobGrid(int n, const Eigen::Vector2d& shift = Eigen::Vector2d::Zero()) {
  const RenderOptions o;
  const int cols = static_cast<int>(std::ceil(std::sqrt(n * static_cast<double>(o.width) / o.height)));
  const int rows = (n + cols - 1) / cols;
  const double spacing = std::min({60.0, (o.width - 40.0) / cols, (o.height - 40.0) / rows});
  std::vector<Eigen::Vector2d> centres;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d jitter(UniformAt(3, 2 * i) - 0.5, UniformAt(3, 2 * i + 1) - 0.5);
    const Eigen::Vector2d grid((i % cols - (cols - 1) / 2.0) * spacing, (i / cols - (rows - 1) / 2.0) * spacing);
    centres.push_back(Eigen::Vector2d(o.width / 2.0, o.height / 2.0) + grid + 0.5 * jitter + shift);
  }
  return centres;
}

// Renders and detects; errors if not exactly one detection per blob.
Result<std::vector<Detection>> RenderAndDetect(const std::vector<Eigen::Vector2d>& centres,
                                               const RenderOptions& render, uint64_t seed) {
  NRMC_ASSIGN_OR_RETURN(cv::Mat image, RenderBlobs(centres, render, seed));
  NRMC_ASSIGN_OR_RETURN(std::vector<Detection> detections, DetectBlobs(image, DetectOptions{}));
  if (detections.size() != centres.size())
    return Status::Internal("detected " + std::to_string(detections.size()) + " of " +
                            std::to_string(centres.size()) + " blobs");
  return detections;
}

enum class ImageStage { kRender, kDetect, kRenderDetect };

// Args: N blobs, gray-level noise sigma. Render seeds change every frame.
template <ImageStage kStage>
void BM_Image(benchmark::State& state) {
  const std::vector<Eigen::Vector2d> centres = BlobGrid(static_cast<int>(state.range(0)));
  RenderOptions render;
  render.noise_sigma = static_cast<double>(state.range(1));
  const DetectOptions detect;
  if (SkipIfError(state, RenderAndDetect(centres, render, 1).status())) return;
  const cv::Mat frame = RenderBlobs(centres, render, 1).value();
  uint64_t seed = 1;
  for (auto _ : state) {
    if constexpr (kStage == ImageStage::kDetect) {
      auto detections = DetectBlobs(frame, detect);
      if (SkipIfError(state, detections.status())) break;
      benchmark::DoNotOptimize(detections);
    } else {
      auto image = RenderBlobs(centres, render, ++seed);
      if (SkipIfError(state, image.status())) break;
      if constexpr (kStage == ImageStage::kRenderDetect) {
        auto detections = DetectBlobs(*image, detect);
        if (SkipIfError(state, detections.status())) break;
        benchmark::DoNotOptimize(detections);
      }
      benchmark::DoNotOptimize(image);
    }
  }
  state.SetItemsProcessed(state.iterations());
}

#define NRMC_IMAGE_BENCHMARK(name, stage)                                      \
  BENCHMARK_TEMPLATE(BM_Image, stage)                                          \
      ->Name(name)                                                             \
      ->ArgNames({"N", "noise"})                                               \
      ->ArgsProduct({{4, 100, 1000}, {0, 5}})                                  \
      ->UseRealTime()                                                          \
      ->Unit(benchmark::kMicrosecond)
NRMC_IMAGE_BENCHMARK("BM_Render", ImageStage::kRender);
NRMC_IMAGE_BENCHMARK("BM_Detect", ImageStage::kDetect);
NRMC_IMAGE_BENCHMARK("BM_RenderDetect", ImageStage::kRenderDetect);

// Detections of N blobs drifting on a smooth closed path (up to 6 px, one lap
// per kTrackFrames frames), rendered with noise sigma 5 and detected.
constexpr int kTrackFrames = 200;
Result<std::vector<std::vector<Detection>>> TrackingSequence(int n) {
  RenderOptions render;
  render.noise_sigma = 5;
  std::vector<std::vector<Detection>> frames;
  for (int k = 0; k < kTrackFrames; ++k) {
    const double a = 2 * M_PI * k / kTrackFrames;
    NRMC_ASSIGN_OR_RETURN(std::vector<Detection> d,
                          RenderAndDetect(BlobGrid(n, {6 * std::sin(a), 4 * std::sin(2 * a)}), render, 100 + k));
    frames.push_back(std::move(d));
  }
  return frames;
}

void BM_TrackerUpdate(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const auto& frames = Cached<Result<std::vector<std::vector<Detection>>>>(n, [n] { return TrackingSequence(n); });
  if (SkipIfError(state, frames.status())) return;
  FeatureTracker tracker;
  if (SkipIfError(state, tracker.Initialize(BlobGrid(n), (*frames)[0]))) return;
  int64_t k = 1, measured = 0;
  for (auto _ : state) {
    auto tracked = tracker.Update((*frames)[k++ % kTrackFrames]);
    if (SkipIfError(state, tracked.status())) break;
    measured += std::count_if(tracked->begin(), tracked->end(), [](const TrackedFeature& f) { return f.measured; });
    benchmark::DoNotOptimize(tracked);
  }
  state.SetItemsProcessed(state.iterations());
  // Fraction of features matched each frame (1: none lost).
  state.counters["measured"] = static_cast<double>(measured) / std::max<double>(1.0, state.iterations() * n);
}

BENCHMARK(BM_TrackerUpdate)->ArgName("N")->Arg(100)->Arg(1000)->UseRealTime()->Unit(benchmark::kMicrosecond);

// The textured surface of compose/textured.pbtxt (1.6 m, texture 1536, the
// default sway) and natural features on it (docs/design.md, "Textured surface",
// "Natural features").
Result<std::unique_ptr<SurfaceRenderer>> TexturedSurface(int blur_samples, double noise_sigma) {
  RenderOptions render;
  render.mode = RenderOptions::Mode::kTextured;
  render.surface.texture_px = 1536;
  render.surface.blur_samples = blur_samples;
  render.noise_sigma = noise_sigma;
  ObjectConfig object;
  object.size_m = 1.6;
  return SurfaceRenderer::Make(render, object, MotionConfig{}, Intrinsics{});
}

// One frame of the textured surface at 640 x 480 (t advancing at 100 Hz).
void BM_RenderTextured(benchmark::State& state) {
  auto surface = TexturedSurface(static_cast<int>(state.range(0)), static_cast<double>(state.range(1)));
  if (SkipIfError(state, surface.status())) return;
  int64_t k = 0;
  for (auto _ : state) {
    auto image = (*surface)->Render(Pose::Identity(), 0.01 * static_cast<double>(k), static_cast<uint64_t>(k));
    ++k;
    if (SkipIfError(state, image.status())) break;
    benchmark::DoNotOptimize(image);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RenderTextured)
    ->ArgNames({"blur", "noise"})
    ->ArgsProduct({{1, 4}, {0, 5}})
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond);

// One period of the sway (200 frames, t = 0 ... 1.99 s: the cycle closes).
const std::vector<cv::Mat>& SwayFrames() {
  static const std::vector<cv::Mat> frames = [] {
    std::vector<cv::Mat> f;
    auto surface = TexturedSurface(1, 0);
    if (!surface.ok()) return f;
    for (int k = 0; k < kTrackFrames; ++k) f.push_back(std::move((*surface)->Render(Pose::Identity(), 0.01 * k, 0)).value());
    return f;
  }();
  return frames;
}

// The reference frame's selection of N natural features.
void BM_SelectSurfaceFeatures(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const std::vector<cv::Mat>& frames = SwayFrames();
  for (auto _ : state) {
    auto chosen = SelectSurfaceFeatures(frames[0], n);
    if (SkipIfError(state, chosen.status())) break;
    benchmark::DoNotOptimize(chosen);
  }
}
BENCHMARK(BM_SelectSurfaceFeatures)->ArgName("N")->Arg(20)->Arg(50)->Arg(100)->Arg(200)->UseRealTime()->Unit(benchmark::kMicrosecond);

// One LK update of N natural features on the swaying surface.
void BM_LkUpdate(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const std::vector<cv::Mat>& frames = SwayFrames();
  auto chosen = SelectSurfaceFeatures(frames[0], n);
  if (SkipIfError(state, chosen.status())) return;
  LkTracker lk;
  if (SkipIfError(state, lk.Initialize(frames[0], *chosen))) return;
  int64_t k = 1, measured = 0;
  for (auto _ : state) {
    auto tracked = lk.Update(frames[static_cast<size_t>(k++ % kTrackFrames)]);
    if (SkipIfError(state, tracked.status())) break;
    measured += std::count_if(tracked->begin(), tracked->end(), [](const TrackedFeature& f) { return f.measured; });
    benchmark::DoNotOptimize(tracked);
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["measured"] = static_cast<double>(measured) / std::max<double>(1.0, state.iterations() * n);
}
BENCHMARK(BM_LkUpdate)->ArgName("N")->Arg(20)->Arg(50)->Arg(100)->Arg(200)->UseRealTime()->Unit(benchmark::kMicrosecond);

// ---------------------------------------------------------------------------
// 5. The in-process closed loop (predictive mode, default oscillatory motion).

void BM_ClosedLoop(benchmark::State& state) {
  SimulationConfig config;
  config.object.num_points = static_cast<int>(state.range(0));  // default 0.2 m square
  config.learn_seconds = 10;
  config.cancel_seconds = 2;
  config.settle_seconds = 0.5;
  config.control.mode = ControlMode::kPredictive;
  int frames = 0, k = 0;
  double ratio = 0;
  for (auto _ : state) {
    auto result = RunSimulation(config);
    if (SkipIfError(state, result.status())) break;
    frames = result->frames;
    k = result->k;
    ratio = result->ratio;
    benchmark::DoNotOptimize(result);
  }
  const double total_frames = static_cast<double>(frames) * state.iterations();
  state.SetItemsProcessed(static_cast<int64_t>(total_frames));
  state.counters["frames"] = frames;
  state.counters["per_frame"] = benchmark::Counter(total_frames, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["k"] = k;
  state.counters["rho"] = ratio;  // residual / passive RMS: the loop did cancel
}

// N = 49 (7 x 7 at 0.2 m, 20 px apart) is the densest default-size grid the
// loop runs: at N = 100 (18 px) FeatureTracker::Initialize mismatches the
// mean-shape template within its 60 px gate and fails at frame 0.
BENCHMARK(BM_ClosedLoop)->ArgName("N")->Arg(4)->Arg(49)->Arg(100)->UseRealTime()->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace nrmc
