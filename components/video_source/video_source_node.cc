#include "video_source/video_source_node.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <utility>

#include "config/config.h"
#include "core/detect.h"
#include "core/json.h"
#include "core/lk_tracker.h"
#include "core/stages/predictor_stage.h"
#include "runtime/messages.h"
#include "runtime/run_source.h"
#include "runtime/status_reporter.h"

namespace nrmc::video_source {
namespace {

namespace topics = runtime::topics;
constexpr char kSpeaksFor[] = "camera-sim";  // the table's writer of the image, camera state and object model

// The first frame's features, as the tracker will choose them on the same
// image (docs/design.md, "Real video in"): LK, the tracker's own selection
// (SelectSurfaceFeatures: feature i is the model's point i by construction);
// BLOBS, the blobs it registers its ids against.
Result<std::vector<Eigen::Vector2d>> FirstFeatures(const VideoSourceNode::Config& config, const cv::Mat& first) {
  const std::string where = "video source " + config.source() + ": frame 0: ";
  std::vector<Eigen::Vector2d> found;
  if (config.features() == config::TrackingConfig::LK) {
    auto corners = SelectSurfaceFeatures(first, config.num_features());
    if (!corners.ok()) return Status::FailedPrecondition(where + corners.status().message() + " (num_features?)");
    found = std::move(corners).value();
  } else {
    NRMC_ASSIGN_OR_RETURN(std::vector<Detection> blobs, DetectBlobs(first, config::ToCore(config.detect())));
    for (const Detection& d : blobs) found.push_back(d.center_px);
    if (found.size() < 3)
      return Status::FailedPrecondition(where + std::to_string(found.size()) +
                                        " blobs (at least 3 are needed; detect.threshold?)");
  }
  if (found.size() > nrmc_camera_IMAGE_MAX_POINTS)
    return Status::FailedPrecondition(where + std::to_string(found.size()) + " features (the image type carries " +
                                      std::to_string(nrmc_camera_IMAGE_MAX_POINTS) + ")");
  return found;
}

}  // namespace

runtime::NodeInfo VideoSourceNode::Info() {
  return {"video-source",
          "A video file or a camera in place of camera-sim (open loop, no robot): publishes its frames\n"
          "with the calibration's intrinsics, and judges the one-frame prediction error.",
          "VideoSourceConfig",
          {{"out", topics::kImage, "(as camera-sim)"},
           {"out", topics::kCameraState, "(as camera-sim)"},
           {"out", topics::kObjectModel, "(as camera-sim)"},
           {"in", topics::kFeatures},
           {"in", topics::kPrediction},
           {"in", topics::kModel},
           {"in", topics::kStatus, "(start gate)"},
           {"out", topics::kStatus}}};
}

Status VideoSourceNode::Validate(const Config& c, const std::string& source) {
  NRMC_RETURN_IF_ERROR(config::ValidateVideoSource(c, source));
  NRMC_ASSIGN_OR_RETURN(const Calibration cal, LoadCalibration(c.intrinsics()));
  return runtime::CheckImageCapacity(cal.intrinsics.width, cal.intrinsics.height, 3, c.intrinsics() + ": image_width x image_height",
                                     "points");
}

Result<std::unique_ptr<VideoSourceNode>> VideoSourceNode::Create(const Config& config,
                                                                 const runtime::Participant& participant) {
  NRMC_ASSIGN_OR_RETURN(Calibration cal, LoadCalibration(config.intrinsics()));
  NRMC_ASSIGN_OR_RETURN(FrameSource source, FrameSource::Open(config.source(), cal));
  NRMC_ASSIGN_OR_RETURN(std::optional<cv::Mat> first, source.Next());
  if (!first) return Status::FailedPrecondition("video source " + config.source() + ": no frame (an empty video?)");
  // The partial 3-D model: the first frame's features on a plane at depth_m, seen from the reference pose.
  NRMC_ASSIGN_OR_RETURN(std::vector<Eigen::Vector2d> found, FirstFeatures(config, *first));
  Eigen::Matrix2Xd px(2, static_cast<Eigen::Index>(found.size()));
  for (size_t i = 0; i < found.size(); ++i) px.col(static_cast<Eigen::Index>(i)) = found[i];
  const Eigen::VectorXd depth = Eigen::VectorXd::Constant(px.cols(), config.depth_m());
  NRMC_ASSIGN_OR_RETURN(Eigen::Matrix3Xd model, BackProject(PixelsToNormalized(cal.intrinsics, px), depth));
  std::printf("video-source: %s: %d x %d at %g fps; %zu %s in frame 0, at %g m\n", config.source().c_str(),
              cal.intrinsics.width, cal.intrinsics.height, source.fps(), found.size(),
              config.features() == config::TrackingConfig::LK ? "corners" : "blobs", config.depth_m());
  if (source.fps() > 0 && std::abs(source.fps() - config.run().rate_hz()) > 0.01 * config.run().rate_hz())
    std::printf("video-source: warning: the video says %g fps, run.rate_hz is %g: t = frame / rate_hz\n", source.fps(),
                config.run().rate_hz());
  std::fflush(stdout);
  return Make<VideoSourceNode>(config, participant, std::move(cal), std::move(source), std::move(*first),
                               std::move(model));
}

VideoSourceNode::VideoSourceNode(const Config& config, const runtime::Participant& participant, Calibration calibration,
                                 FrameSource source, cv::Mat first, Eigen::Matrix3Xd model)
    : Component(participant, "video-source", runtime::RunQosOf(config.run())), config_(config),
      calibration_(std::move(calibration)), source_(std::move(source)), image_(std::move(first)),
      model_(std::move(model)), start_timer_(loop_.NewTimer()), resend_timer_(loop_.NewTimer()),
      tick_timer_(loop_.NewTimer()) {
  learn_frames_ = std::llround(config_.run().learn_seconds() * config_.run().rate_hz());
  horizons_.emplace_back();  // one frame: the prediction's predicted_reference
  for (int m : AheadFrames(config_.run().rate_hz())) horizons_.emplace_back().frames = m;
  cancel_frames_ = std::llround(config_.run().cancel_seconds() * config_.run().rate_hz());
}

Status VideoSourceNode::Init() {
  const auto out = [this](auto* writer, const char* topic) -> Status {
    NRMC_ASSIGN_OR_RETURN(runtime::Port port, runtime::PortFor(topic, run_qos()));
    NRMC_ASSIGN_OR_RETURN(*writer, std::remove_pointer_t<decltype(writer)>::Create(participant_, port, kSpeaksFor));
    return Status::Ok();
  };
  NRMC_RETURN_IF_ERROR(out(&image_w_, topics::kImage));
  NRMC_RETURN_IF_ERROR(out(&state_w_, topics::kCameraState));
  NRMC_RETURN_IF_ERROR(out(&object_w_, topics::kObjectModel));
  NRMC_RETURN_IF_ERROR(In(&features_r_, topics::kFeatures, [this] { return OnFeatures(); }));
  NRMC_RETURN_IF_ERROR(In(&prediction_r_, topics::kPrediction, [this] { return OnPrediction(); }));
  NRMC_RETURN_IF_ERROR(In(&model_r_, topics::kModel, [this] { return OnModel(); }));
  NRMC_RETURN_IF_ERROR(In(&status_r_, topics::kStatus, [this] {
    TakeStatuses();
    return Status::Ok();
  }));
  std::vector<double> points(model_.data(), model_.data() + model_.size());
  nrmc_camera_ObjectModel om{};
  runtime::Borrow(&om.points_w, points);
  return object_w_.Write(om);
}

void VideoSourceNode::TakeStatuses() {
  (void)status_r_.Take([&](const nrmc_system_ComponentStatus& s, const dds_sample_info_t&) {
    if (s.component != nullptr) peers_[s.component] = s.state;
  });
}

bool VideoSourceNode::GraphReady() {
  TakeStatuses();
  return runtime::PeersReady(peers_, config_.await_components()) && image_w_.Matched() > 0;
}

Status VideoSourceNode::OnReady() {
  runtime::StartWhenGraphReady(
      &loop_, &start_timer_, [this] { return GraphReady(); }, config_.start_settle_s(), [this] { return StartRun(); });
  return Status::Ok();
}

Status VideoSourceNode::StartRun() {
  NRMC_RETURN_IF_ERROR(status().Set(nrmc_system_STATE_RUNNING, "learning", 0));
  Say("video-source: graph ready; learning for " + std::to_string(learn_frames_) + " frames (" +
      (Lockstep() ? "lockstep" : "realtime") + ", open loop)");
  NRMC_RETURN_IF_ERROR(Publish());
  if (Lockstep()) {
    resend_timer_.Set(dds_time() + static_cast<dds_duration_t>(0.25e9), [this] { return OnResend(); });
  } else {
    tick_timer_.Set(sent_ns_ + static_cast<dds_duration_t>(Dt() * 1e9), [this] { return OnTick(); });
  }
  return Status::Ok();
}

Status VideoSourceNode::Publish() {
  runtime::CameraFrame camera;
  camera.frame = static_cast<uint64_t>(k_);
  camera.t = static_cast<double>(k_) * Dt();
  camera.phase = phase_;
  camera.cancel_start = cancel_start_;
  camera.intrinsics = calibration_.intrinsics;
  camera.depth = model_.row(2).transpose();
  runtime::CameraStateMsg state(camera);
  NRMC_RETURN_IF_ERROR(state_w_.Write(state.msg));
  NRMC_ASSIGN_OR_RETURN(nrmc_camera_Image * img, image_w_.Loan());
  if (Status st = runtime::FillImage(camera, image_, img); !st.ok()) {
    image_w_.Release(img);
    return st;
  }
  const bool first = fresh_;
  fresh_ = false;
  img->stamps.capture_ns = dds_time();
  sent_ns_ = img->stamps.capture_ns;
  return Emit(image_w_, *img, !first);  // a lockstep resend is not counted twice
}

Status VideoSourceNode::Step() {
  const int64_t next = k_ + 1;
  if (phase_ == RunPhase::kCancelling && next - cancel_start_ >= cancel_frames_)
    return Finish("the cancelling frames are done (" + std::to_string(cancel_frames_) + ")");
  RunPhase phase = next < learn_frames_ ? RunPhase::kLearning : have_model_ ? RunPhase::kCancelling : RunPhase::kWaiting;
  if (phase == RunPhase::kWaiting && Lockstep()) {
    // No frames until the model is there (as camera-sim's WAITING); OnModel goes on.
    if (!waiting_) {
      waiting_ = true;
      waiting_since_ns_ = dds_time();
      NRMC_RETURN_IF_ERROR(status().Set(nrmc_system_STATE_RUNNING, "waiting for the model"));
      Say("video-source: learning frames done; waiting for the model");
    }
    return Status::Ok();
  }
  NRMC_ASSIGN_OR_RETURN(std::optional<cv::Mat> frame, source_.Next());
  if (!frame) return Finish("the video ended after " + std::to_string(source_.frames_read()) + " frames");
  if (phase == RunPhase::kCancelling && cancel_start_ < 0) {
    cancel_start_ = next;
    NRMC_RETURN_IF_ERROR(status().Set(nrmc_system_STATE_RUNNING, "predicting"));
    Say("video-source: model v" + std::to_string(model_version_) + "; predicting from frame " + std::to_string(next));
  }
  if (phase == RunPhase::kWaiting && !waiting_) waiting_since_ns_ = dds_time();
  waiting_ = phase == RunPhase::kWaiting;
  phase_ = phase;
  k_ = next;
  image_ = std::move(*frame);
  answered_features_ = answered_prediction_ = false;
  fresh_ = true;
  return Publish();
}

Status VideoSourceNode::OnFeatures() {
  NRMC_ASSIGN_OR_RETURN(std::vector<runtime::FeatureFrame> frames,
                        runtime::TakeChecked(features_r_, status(), "features",
                                             [](const nrmc_vision_Features& m) { return runtime::FromMsg(m, 0); }));
  for (const runtime::FeatureFrame& f : frames) {
    const uint64_t frame = f.camera.frame;
    if (static_cast<int64_t>(frame) == k_) answered_features_ = true;
    if (cancel_start_ >= 0 && static_cast<int64_t>(frame) > cancel_start_) {
      const Eigen::Matrix2Xd xy = f.Normalized();
      features_[frame] = Eigen::Map<const Eigen::VectorXd>(xy.data(), xy.size());
      while (features_.size() > 256) features_.erase(features_.begin());
      for (size_t h = 0; h < horizons_.size(); ++h) Judge(h, frame);
    }
  }
  return Lockstep() ? TryAdvance() : Status::Ok();
}

Status VideoSourceNode::OnPrediction() {
  // Per prediction: its frame, and its appearances per horizon (one frame ahead, then predicted_ahead's).
  // A prediction with a non-finite entry is refused and counted (kMalformed), never judged.
  using Got = std::pair<uint64_t, std::vector<Eigen::VectorXd>>;
  NRMC_ASSIGN_OR_RETURN(
      std::vector<std::optional<Got>> taken,
      runtime::TakeChecked(prediction_r_, status(), "prediction",
                           [&](const nrmc_control_Prediction& p) -> Result<std::optional<Got>> {
                             if (static_cast<int64_t>(p.frame) == k_) answered_prediction_ = true;
                             if (!p.usable || p.predicted_reference._length == 0) return std::optional<Got>();
                             NRMC_ASSIGN_OR_RETURN(Eigen::VectorXd ref,
                                                   runtime::FromSequence(p.predicted_reference, -1, "predicted_reference"));
                             const Eigen::Index n2 = ref.size();
                             std::vector<Eigen::VectorXd> a{std::move(ref)};
                             // A predictor that sends other horizons (or none) is judged at one frame only.
                             if (p.predicted_ahead._length == n2 * (horizons_.size() - 1)) {
                               NRMC_ASSIGN_OR_RETURN(Eigen::VectorXd all,
                                                     runtime::FromSequence(p.predicted_ahead, -1, "predicted_ahead"));
                               for (size_t h = 1; h < horizons_.size(); ++h)
                                 a.push_back(all.segment(static_cast<Eigen::Index>(h - 1) * n2, n2));
                             }
                             return std::optional<Got>(Got{p.frame, std::move(a)});
                           }));
  std::vector<Got> got;
  for (auto& t : taken)
    if (t) got.push_back(std::move(*t));
  for (const auto& [frame, a] : got) {
    if (horizons_[0].predicted.count(frame + 1) != 0) continue;  // a resend
    ++predictions_;
    for (size_t h = 0; h < a.size(); ++h) {
      Horizon& z = horizons_[h];
      // a_hat(t + h): the appearance of the frame that far ahead (docs/design.md, "Prediction").
      z.predicted[frame + z.frames] = a[h];
      while (z.predicted.size() > 256) z.predicted.erase(z.predicted.begin());
      Judge(h, frame + z.frames);
    }
  }
  return Lockstep() ? TryAdvance() : Status::Ok();
}

double VideoSourceNode::Horizon::Rms() const { return count > 0 ? std::sqrt(sum2 / static_cast<double>(count)) : NAN; }
double VideoSourceNode::Horizon::HoldRms() const {
  return hold_count > 0 ? std::sqrt(hold_sum2 / static_cast<double>(hold_count)) : NAN;
}

void VideoSourceNode::Judge(size_t h, uint64_t frame) {
  Horizon& z = horizons_[h];
  const auto f = features_.find(frame);
  const auto p = z.predicted.find(frame);
  if (f == features_.end() || p == z.predicted.end() || p->second.size() == 0) return;
  // The metric window (docs/design.md, "Metric"): predictions made from settle_seconds into cancelling.
  const double since = (static_cast<double>(frame) - z.frames - static_cast<double>(cancel_start_)) * Dt();
  // RMS over points, pixels of the calibrated K, of two normalised appearances.
  const auto rms_px = [&](const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    double sum2 = 0;
    const Eigen::Index n = a.size() / 2;
    for (Eigen::Index i = 0; i < n; ++i) {
      const double du = (a[2 * i] - b[2 * i]) * calibration_.intrinsics.fx;
      const double dv = (a[2 * i + 1] - b[2 * i + 1]) * calibration_.intrinsics.fy;
      sum2 += du * du + dv * dv;
    }
    return std::sqrt(sum2 / static_cast<double>(n));
  };
  if (f->second.size() == p->second.size() && since >= config_.run().settle_seconds() - 1e-9) {
    const double rms = rms_px(p->second, f->second);
    z.sum2 += rms * rms;
    z.max = std::max(z.max, rms);
    ++z.count;
    if (const auto from = features_.find(frame - z.frames); from != features_.end() && from->second.size() == f->second.size()) {
      const double hold = rms_px(from->second, f->second);
      z.hold_sum2 += hold * hold;
      ++z.hold_count;
    }
  }
  p->second.resize(0);  // judged: kept (empty) so that a resend is not judged again
}

Status VideoSourceNode::OnModel() {
  NRMC_ASSIGN_OR_RETURN(std::vector<runtime::ModelSample> models,
                        runtime::TakeChecked(model_r_, status(), "model", runtime::FromModelMsg));
  if (models.empty() || models.back().version <= model_version_) return Status::Ok();
  model_version_ = models.back().version;
  Say("video-source: model v" + std::to_string(model_version_) + " received at t = " +
      std::to_string(static_cast<double>(k_) * Dt()) + " s");
  have_model_ = true;
  if (waiting_ && Lockstep()) return Step();
  return Status::Ok();
}

Status VideoSourceNode::TryAdvance() {
  if (summarized_ || waiting_ || !answered_features_) return Status::Ok();
  if (phase_ == RunPhase::kCancelling && !answered_prediction_) return Status::Ok();
  return Step();
}

Status VideoSourceNode::OnResend() {
  if (summarized_) return Status::Ok();
  resend_timer_.Set(dds_time() + static_cast<dds_duration_t>(0.25e9), [this] { return OnResend(); });
  const double since = (dds_time() - sent_ns_) * 1e-9;
  if (waiting_) {
    if ((dds_time() - waiting_since_ns_) * 1e-9 > config_.run().model_timeout_s())
      return runtime::NoModelWithin(config_.run().model_timeout_s());
    return Status::Ok();
  }
  if (since > config_.run().lockstep_timeout_s())
    return Status::FailedPrecondition("lockstep: video-source waited " + std::to_string(since) + " s for the " +
                                      (answered_features_ ? "prediction" : "features") + " of frame " + std::to_string(k_));
  if (since > config_.run().lockstep_resend_s()) {
    ++resends_;
    Say("lockstep: no answer for frame " + std::to_string(k_) + "; sending it again");
    return Publish();
  }
  return Status::Ok();
}

Status VideoSourceNode::OnTick() {
  if (summarized_) return Status::Ok();
  NRMC_RETURN_IF_ERROR(Step());
  if (waiting_ && (dds_time() - waiting_since_ns_) * 1e-9 > config_.run().model_timeout_s())
    return runtime::NoModelWithin(config_.run().model_timeout_s());
  if (!summarized_) tick_timer_.Set(sent_ns_ + static_cast<dds_duration_t>(Dt() * 1e9), [this] { return OnTick(); });
  return Status::Ok();
}

Status VideoSourceNode::Finish(const std::string& why) {
  const Horizon& one = horizons_[0];
  JsonObject j;
  j.Add("source", config_.source()).Add("intrinsics", config_.intrinsics()).Add("ended", why);
  j.Add("clock", Lockstep() ? "lockstep" : "realtime").Add("rate_hz", config_.run().rate_hz());
  j.Add("frames", static_cast<double>(k_ + 1)).Add("learn_frames", static_cast<double>(learn_frames_));
  j.Add("cancel_start", static_cast<double>(cancel_start_)).Add("model_version", static_cast<double>(model_version_));
  j.Add("predictions", static_cast<double>(predictions_)).Add("prediction_error_frames", static_cast<double>(one.count));
  j.Add("prediction_error_px", one.Rms()).Add("prediction_error_max_px", one.max);
  // Per horizon, against the tracked features (no ground truth): "1_frame", "50_ms", "150_ms", "200_ms".
  JsonObject by;
  char text[1024];
  int at = std::snprintf(text, sizeof(text),
                         "video-source summary: %s\n  %lld frames of %s (%s at %g Hz, open loop); %lld learning, model "
                         "v%u, predicting from frame %lld; %lld predictions\n  prediction error against the tracked "
                         "features (no ground truth), px RMS (max) over the predictions from settle_seconds %g on:\n",
                         why.c_str(), static_cast<long long>(k_ + 1), config_.source().c_str(),
                         Lockstep() ? "lockstep" : "realtime", config_.run().rate_hz(),
                         static_cast<long long>(learn_frames_), model_version_, static_cast<long long>(cancel_start_),
                         static_cast<long long>(predictions_), config_.run().settle_seconds());
  for (size_t h = 0; h < horizons_.size(); ++h) {
    const Horizon& z = horizons_[h];
    const double seconds = z.frames * Dt();
    const std::string name = h == 0 ? "1_frame" : std::to_string(std::lround(kAheadHorizonsS[h - 1] * 1e3)) + "_ms";
    JsonObject e;
    e.Add("frames_ahead", z.frames).Add("horizon_s", seconds).Add("rms_px", z.Rms()).Add("max_px", z.max);
    e.Add("count", static_cast<double>(z.count)).Add("hold_rms_px", z.HoldRms());
    by.Add(name, e);
    if (at >= 0 && at < static_cast<int>(sizeof(text)))
      at += std::snprintf(text + at, sizeof(text) - at,
                          "    %-8s (%2d frames, %.3f s)  %.4f px  (max %.4f)  over %lld; holding the features %.4f px\n",
                          name.c_str(), z.frames, seconds, z.Rms(), z.max, static_cast<long long>(z.count), z.HoldRms());
  }
  j.Add("prediction_error_by_horizon", by);
  j.Add("lockstep_resends", static_cast<double>(resends_));
  NRMC_RETURN_IF_ERROR(runtime::WriteRunSummary(config_.summary_path(), j, text));
  runtime::CameraFrame last;
  last.frame = static_cast<uint64_t>(k_);
  last.t = static_cast<double>(k_) * Dt();
  last.intrinsics = calibration_.intrinsics;
  NRMC_RETURN_IF_ERROR(runtime::AnnounceRunDone(last, state_w_, status(), "run complete: " + why));
  summarized_ = true;
  loop_.Stop();
  return Status::Ok();
}

Status VideoSourceNode::AfterLoop(Status loop_status) {
  return runtime::RunSourceLoopEnd(std::move(loop_status), summarized_, "video-source");
}

}  // namespace nrmc::video_source
