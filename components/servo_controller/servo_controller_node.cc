#include "servo_controller/servo_controller_node.h"

#include <cstdio>

#include "config/config.h"
#include "core/camera.h"

namespace nrmc::servo_controller {
namespace {
using runtime::QosParams;
using runtime::QosProfile;
namespace topics = runtime::topics;

}  // namespace

Ports::Ports(const config::ServoControllerConfig& c) {
  features = {topics::kFeatures, QosProfile::kStream, QosParams{256}};
  prediction = {topics::kPrediction, QosProfile::kStream, QosParams{64}};
  ground_truth = {topics::kGroundTruth, QosProfile::kStream, QosParams{64}};
  desired = {topics::kDesiredFeatures, QosProfile::kLatched};
  QosParams command;
  if (c.run().clock() == config::REALTIME) command.deadline_s = c.run().stale_twist_s();
  twist = {topics::kTwist, QosProfile::kCommand, command};
}

runtime::NodeInfo Info() {
  config::ServoControllerConfig c;
  const Ports p(c);
  return {"servo-controller",
          "Image-based visual servoing with the predicted feed-forward (features + prediction -> twist).\n"
          "Modes: passive, feedback, predictive, oracle (control.mode).",
          "ServoControllerConfig",
          {{"in", topics::kFeatures, "nrmc::vision::Features", runtime::DescribeQos(p.features.qos, p.features.params)},
           {"in", topics::kPrediction, "nrmc::control::Prediction",
            runtime::DescribeQos(p.prediction.qos, p.prediction.params) + " (predictive)"},
           {"in", topics::kDesiredFeatures, "nrmc::vision::Features", runtime::DescribeQos(p.desired.qos) + " (s_d after a restart)"},
           {"in", topics::kGroundTruth, "nrmc::camera::GroundTruth",
            runtime::DescribeQos(p.ground_truth.qos, p.ground_truth.params) + " (oracle)"},
           {"out", topics::kTwist, "nrmc::control::Twist", "reliable, keep-last 1; realtime: deadline = run.stale_twist_s"},
           {"out", topics::kStatus, "nrmc::system::ComponentStatus", runtime::DescribeQos(QosProfile::kStatus)}}};
}

ServoControllerNode::ServoControllerNode(const config::ServoControllerConfig& config,
                                         const runtime::Participant& participant)
    : config_(config), participant_(participant), ports_(config), loop_(participant),
      control_(config::ToCore(config.control())), mode_(control_.mode),
      in_flight_(static_cast<size_t>(config.run().delay_frames()), Vector6d::Zero()) {}

Result<std::unique_ptr<ServoControllerNode>> ServoControllerNode::Create(
    const config::ServoControllerConfig& config, const runtime::Participant& participant) {
  std::unique_ptr<ServoControllerNode> node(new ServoControllerNode(config, participant));
  NRMC_RETURN_IF_ERROR(node->Init());
  return node;
}

Status ServoControllerNode::Init() {
  NRMC_ASSIGN_OR_RETURN(auto status, runtime::StatusReporter::Create(participant_, "servo-controller"));
  status_.emplace(std::move(status));
  NRMC_ASSIGN_OR_RETURN(features_r_, runtime::Reader<nrmc_vision_Features>::Create(participant_, ports_.features));
  NRMC_ASSIGN_OR_RETURN(twist_w_, runtime::Writer<nrmc_control_Twist>::Create(participant_, ports_.twist));
  NRMC_ASSIGN_OR_RETURN(desired_r_, runtime::Reader<nrmc_vision_Features>::Create(participant_, ports_.desired));
  NRMC_RETURN_IF_ERROR(loop_.Watch(desired_r_.get(), [this] { return OnDesired(); }));
  NRMC_RETURN_IF_ERROR(loop_.Watch(features_r_.get(), [this] { return OnFeatures(); }));
  if (mode_ == ControlMode::kPredictive) {
    NRMC_ASSIGN_OR_RETURN(prediction_r_, runtime::Reader<nrmc_control_Prediction>::Create(participant_, ports_.prediction));
    NRMC_RETURN_IF_ERROR(loop_.Watch(prediction_r_.get(), [this] { return OnPrediction(); }));
  } else if (mode_ == ControlMode::kOracle) {
    NRMC_ASSIGN_OR_RETURN(truth_r_, runtime::Reader<nrmc_camera_GroundTruth>::Create(participant_, ports_.ground_truth));
    NRMC_RETURN_IF_ERROR(loop_.Watch(truth_r_.get(), [this] { return OnTruth(); }));
  }
  return Status::Ok();
}

Status ServoControllerNode::OnFeatures() {
  NRMC_ASSIGN_OR_RETURN(std::vector<runtime::FeatureFrame> frames,
                        runtime::TakeFeatureFrames(features_r_, *status_, &points_, &nrmc_common_Stamps::servo_in_ns));
  for (runtime::FeatureFrame& f : frames) {
    const int64_t k = static_cast<int64_t>(f.camera.frame);
    if (k == last_frame_) {
      NRMC_RETURN_IF_ERROR(Publish());  // a resend: the same twist
      continue;
    }
    if (k < last_frame_) continue;
    lost_feature_frames_ += static_cast<uint32_t>(f.unmeasured);
    if (f.camera.phase != nrmc_common_PHASE_CANCELLING || !NeedsFeedforward()) {
      NRMC_RETURN_IF_ERROR(Compute(f, nullptr));
      continue;
    }
    features_[k] = std::move(f);
  }
  return TryCompute();
}

Status ServoControllerNode::OnDesired() {
  NRMC_ASSIGN_OR_RETURN(std::vector<runtime::FeatureFrame> frames,
                        runtime::TakeFeatureFrames(desired_r_, *status_, &points_, nullptr));
  for (const runtime::FeatureFrame& f : frames) {
    if (!xy_desired_) {
      xy_desired_ = PixelsToNormalized(f.camera.intrinsics, f.px);
      std::printf("servo-controller: s_d captured at frame %llu (the tracker's latched reference)\n",
                  static_cast<unsigned long long>(f.camera.frame));
      std::fflush(stdout);
    }
  }
  return Status::Ok();
}

Status ServoControllerNode::OnPrediction() {
  const int n2 = points_ > 0 ? 2 * points_ : -1;
  using Entry = std::pair<int64_t, Feedforward>;
  NRMC_ASSIGN_OR_RETURN(std::vector<Entry> entries,
                        runtime::TakeChecked(prediction_r_, *status_, "prediction",
                                             [&](const nrmc_control_Prediction& p) -> Result<Entry> {
                                               Feedforward ff;
                                               ff.stamps = p.stamps;
                                               if (p.usable) {
                                                 auto v = runtime::FeedforwardFromMsg(p.feedforward, p.object_lead, n2,
                                                                                      "prediction feedforward");
                                                 if (!v.ok()) return v.status().WithContext("frame " + std::to_string(p.frame));
                                                 ff.usable = true;
                                                 ff.ff = std::move(v->velocity);
                                                 ff.lead = std::move(v->lead);
                                               }
                                               return Entry{static_cast<int64_t>(p.frame), std::move(ff)};
                                             }));
  for (Entry& e : entries) feedforward_[e.first] = std::move(e.second);
  return TryCompute();
}

Status ServoControllerNode::OnTruth() {
  const int n2 = points_ > 0 ? 2 * points_ : -1;
  using Entry = std::pair<int64_t, Feedforward>;  // frame -1: not cancelling
  NRMC_ASSIGN_OR_RETURN(
      std::vector<Entry> entries,
      runtime::TakeChecked(truth_r_, *status_, "ground truth", [&](const nrmc_camera_GroundTruth& g) -> Result<Entry> {
        if (g.phase != nrmc_common_PHASE_CANCELLING) return Entry{-1, Feedforward{}};
        const std::string where = "frame " + std::to_string(g.frame);
        if (g.oracle_feedforward._length == 0)
          return Status::InvalidArgument(where + ": no oracle feed-forward (camera_sim.publish_oracle)");
        auto v = runtime::FeedforwardFromMsg(g.oracle_feedforward, g.oracle_lead, n2, "oracle_feedforward");
        if (!v.ok()) return v.status().WithContext(where);
        Feedforward ff;
        ff.usable = true;
        ff.ff = std::move(v->velocity);
        ff.lead = std::move(v->lead);
        return Entry{static_cast<int64_t>(g.frame), std::move(ff)};
      }));
  for (Entry& e : entries)
    if (e.first >= 0) feedforward_[e.first] = std::move(e.second);
  return TryCompute();
}

Status ServoControllerNode::TryCompute() {
  while (!features_.empty()) {
    auto f = features_.begin();
    auto ff = feedforward_.find(f->first);
    if (ff == feedforward_.end()) {
      if (config_.run().clock() == config::REALTIME) {
        // Realtime: do not wait longer than half a frame for the prediction.
        loop_.SetTimer(f->second.stamps.servo_in_ns + static_cast<dds_duration_t>(0.5e9 / config_.run().rate_hz()),
                       [this] { return OnPredictionTimeout(); });
      }
      break;
    }
    NRMC_RETURN_IF_ERROR(Compute(f->second, &ff->second));
    features_.erase(f);
  }
  // Forget what can no longer be used.
  while (!feedforward_.empty() && feedforward_.begin()->first <= last_frame_) feedforward_.erase(feedforward_.begin());
  return Status::Ok();
}

Status ServoControllerNode::OnPredictionTimeout() {
  if (features_.empty()) return Status::Ok();
  auto f = features_.begin();
  if (feedforward_.count(f->first)) return TryCompute();
  Feedforward none;
  NRMC_RETURN_IF_ERROR(Compute(f->second, &none));
  features_.erase(f);
  return TryCompute();
}

Status ServoControllerNode::Compute(const runtime::FeatureFrame& f, const Feedforward* ff) {
  const int64_t k = static_cast<int64_t>(f.camera.frame);
  out_ = nrmc_control_Twist{};
  out_.stamps = f.stamps;
  if (ff != nullptr && ff->stamps.predictor_out_ns > 0) {
    out_.stamps.predictor_in_ns = ff->stamps.predictor_in_ns;
    out_.stamps.predictor_out_ns = ff->stamps.predictor_out_ns;
    out_.stamps.servo_in_ns = std::max(f.stamps.servo_in_ns, dds_time());  // both inputs here
  }
  out_.frame = f.camera.frame;
  out_.t = f.camera.t;
  out_.phase = f.camera.phase;
  const bool cancelling = f.camera.phase == nrmc_common_PHASE_CANCELLING;
  out_.mode = cancelling ? runtime::TwistModeCode(mode_) : 0;
  if (cancelling && !f.all_valid) {
    (void)status_->Drop("frame " + std::to_string(k) + ": a feature is lost; holding the camera");
  } else if (cancelling) {
    const Eigen::Matrix2Xd xy = PixelsToNormalized(f.camera.intrinsics, f.px);
    if (!xy_desired_ && k != f.camera.cancel_start) NRMC_RETURN_IF_ERROR(OnDesired());
    if (!xy_desired_ && k != f.camera.cancel_start) {
      // Started after cancelling began: s_d is the tracker's latched reference; hold until it is here.
      if (!waiting_for_desired_logged_) {
        std::printf("servo-controller: cancelling since frame %lld; holding until s_d arrives on %s\n",
                    static_cast<long long>(f.camera.cancel_start), runtime::topics::kDesiredFeatures);
        std::fflush(stdout);
        waiting_for_desired_logged_ = true;
      }
      out_.mode = 0;
    } else if (!xy_desired_) {
      xy_desired_ = xy;
      std::printf("servo-controller: s_d captured at frame %lld (%s)\n", static_cast<long long>(k),
                  ControlModeName(mode_));
      std::fflush(stdout);
    }
    if (xy_desired_) {
      ControlInput in;
      in.xy = xy;
      in.xy_desired = *xy_desired_;
      in.depth = f.camera.depth;
      // With an actuation delay, the twists still in flight move the camera
      // before this one acts: take the error where the features will be.
      const double dt = 1.0 / config_.run().rate_hz();
      for (const Vector6d& v : in_flight_) in.committed += v * dt;
      if (NeedsFeedforward()) {
        if (ff != nullptr && ff->usable) {
          in.feedforward = ff->ff;
          if (ff->lead.size() > 0) in.object_lead = ff->lead;
          out_.feedforward_used = true;
        } else {
          in.feedforward = Eigen::VectorXd::Zero(2 * f.px.cols());
          ++feedforward_skipped_;
        }
      }
      auto out = ComputeTwist(in, control_);
      if (!out.ok()) {
        (void)status_->Drop("frame " + std::to_string(k) + ": " + out.status().message());
      } else {
        for (int i = 0; i < 6; ++i) out_.velocity[i] = out->twist[i];
        out_.limited = out->limited;
        if (!in_flight_.empty()) {
          in_flight_.push_back(out->twist);
          in_flight_.pop_front();
        }
        out_.error_norm = out->error_norm;
        if (out->limited) ++limited_frames_;
      }
    }
  }
  out_.feedforward_skipped = feedforward_skipped_;
  out_.limited_frames = limited_frames_;
  out_.lost_feature_frames = lost_feature_frames_;
  last_frame_ = k;
  NRMC_RETURN_IF_ERROR(Publish());
  return status_->CountFrame();
}

Status ServoControllerNode::Publish() {
  out_.stamps.servo_out_ns = dds_time();
  return twist_w_.Write(out_);
}

Status ServoControllerNode::Run() {
  runtime::WhenReady(
      &loop_,
      // Features are enough: a prediction is first needed after learning, and a
      // predictor may join late (it gets the model from the latched topic).
      [this] { return features_r_.Matched() > 0 && (mode_ != ControlMode::kOracle || truth_r_.Matched() > 0); },
      [this] { return status_->Set(nrmc_system_STATE_READY, std::string("servoing, ") + ControlModeName(mode_)); });
  return loop_.Run();
}

}  // namespace nrmc::servo_controller
