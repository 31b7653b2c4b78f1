#include "manifold_learner/manifold_learner_node.h"

#include <cmath>
#include <cstdio>

#include "config/config.h"
#include "core/camera.h"

namespace nrmc::manifold_learner {
namespace {
using runtime::QosParams;
using runtime::QosProfile;
namespace topics = runtime::topics;
}  // namespace

Ports::Ports(const config::ManifoldLearnerConfig&) {
  features = {topics::kFeatures, QosProfile::kStream, QosParams{256}};
  model = {topics::kModel, QosProfile::kLatched};
}

runtime::NodeInfo Info() {
  config::ManifoldLearnerConfig c;
  const Ports p(c);
  return {"manifold-learner",
          "Learns the appearance model (PCA subspace + periodic manifold) from the learning phase's\n"
          "features and publishes it transient-local (late joiners get it).",
          "ManifoldLearnerConfig",
          {{"in", topics::kFeatures, "nrmc::vision::Features", runtime::DescribeQos(p.features.qos, p.features.params)},
           {"out", topics::kModel, "nrmc::model::AppearanceModel", runtime::DescribeQos(p.model.qos)},
           {"out", topics::kStatus, "nrmc::system::ComponentStatus", runtime::DescribeQos(QosProfile::kStatus)}}};
}

ManifoldLearnerNode::ManifoldLearnerNode(const config::ManifoldLearnerConfig& config,
                                         const runtime::Participant& participant)
    : config_(config), participant_(participant), ports_(config), loop_(participant),
      learn_frames_(std::lround(config.run().learn_seconds() * config.run().rate_hz())) {}

Result<std::unique_ptr<ManifoldLearnerNode>> ManifoldLearnerNode::Create(const config::ManifoldLearnerConfig& config,
                                                                         const runtime::Participant& participant) {
  std::unique_ptr<ManifoldLearnerNode> node(new ManifoldLearnerNode(config, participant));
  NRMC_RETURN_IF_ERROR(node->Init());
  return node;
}

Status ManifoldLearnerNode::Init() {
  NRMC_ASSIGN_OR_RETURN(auto status, runtime::StatusReporter::Create(participant_, "manifold-learner"));
  status_.emplace(std::move(status));
  NRMC_ASSIGN_OR_RETURN(features_r_, runtime::Reader<nrmc_vision_Features>::Create(participant_, ports_.features));
  NRMC_ASSIGN_OR_RETURN(model_w_, runtime::Writer<nrmc_model_AppearanceModel>::Create(participant_, ports_.model));
  NRMC_RETURN_IF_ERROR(loop_.Watch(features_r_.get(), [this] { return OnFeatures(); }));
  return Status::Ok();
}

Status ManifoldLearnerNode::OnFeatures() {
  bool learning_over = false;
  NRMC_ASSIGN_OR_RETURN(std::vector<runtime::FeatureFrame> frames,
                        runtime::TakeFeatureFrames(features_r_, *status_, &points_, nullptr));
  for (const runtime::FeatureFrame& f : frames) {
    const int64_t k = static_cast<int64_t>(f.camera.frame);
    if (f.camera.phase != nrmc_common_PHASE_LEARNING || k >= learn_frames_) {
      learning_over = true;
      continue;
    }
    if (learned_ || appearances_.count(k)) continue;
    if (!f.all_valid) {
      NRMC_RETURN_IF_ERROR(status_->Drop("features frame " + std::to_string(k) + ": a feature is lost"));
      continue;
    }
    if (!reference_pose_) reference_pose_ = f.camera.pose;
    appearances_[k] = Flatten(PixelsToNormalized(f.camera.intrinsics, f.px));
    NRMC_RETURN_IF_ERROR(status_->CountFrame());
  }
  if (learned_) return Status::Ok();
  const int64_t n = static_cast<int64_t>(appearances_.size());
  while (next_progress_decile_ <= 10 && n * 10 >= next_progress_decile_ * learn_frames_) {
    const double p = static_cast<double>(n) / learn_frames_;
    std::printf("learning: %lld/%lld frames progress=%.2f\n", static_cast<long long>(n),
                static_cast<long long>(learn_frames_), p);
    std::fflush(stdout);
    NRMC_RETURN_IF_ERROR(status_->Set(nrmc_system_STATE_RUNNING, "learning", p));
    ++next_progress_decile_;
  }
  const bool complete = !appearances_.empty() && appearances_.rbegin()->first == learn_frames_ - 1 &&
                        n == learn_frames_;
  if (complete || (learning_over && !appearances_.empty())) return Learn();
  return Status::Ok();
}

Status ManifoldLearnerNode::Learn() {
  learned_ = true;
  const double dt = 1.0 / config_.run().rate_hz();
  const int64_t first = appearances_.begin()->first, last = appearances_.rbegin()->first;
  const int64_t m = last - first + 1;
  const Eigen::Index d = appearances_.begin()->second.size();
  Eigen::MatrixXd a(d, m);
  int filled = 0;
  // Missing frames (lost in transport) are interpolated between their neighbours.
  auto prev = appearances_.begin();
  for (auto it = appearances_.begin(); it != appearances_.end(); prev = it, ++it) {
    a.col(it->first - first) = it->second;
    for (int64_t j = prev->first + 1; j < it->first; ++j) {
      const double w = static_cast<double>(j - prev->first) / (it->first - prev->first);
      a.col(j - first) = (1 - w) * prev->second + w * it->second;
      ++filled;
    }
  }
  std::printf("learning: %lld frames (%d interpolated) from frame %lld; fitting the model\n",
              static_cast<long long>(m), filled, static_cast<long long>(first));
  std::fflush(stdout);
  auto model = LearnAppearanceModel(a, dt, config::ToCore(config_.pca(), config_.manifold()));
  if (!model.ok()) {
    (void)status_->Set(nrmc_system_STATE_FAILED, "learning failed: " + model.status().message());
    return model.status().WithContext("learning from " + std::to_string(m) + " frames");
  }
  model_.emplace(std::move(model).value());
  const Subspace& s = model_->subspace;
  runtime::ModelMsg msg(*model_, 1, static_cast<uint64_t>(m), dt, *reference_pose_);
  NRMC_RETURN_IF_ERROR(model_w_.Write(msg.msg()));
  std::printf("model v1 published: k = %d (energy %.6f), period %.4f s, manifold fit %.3g\n", s.k(),
              s.EnergyFraction(s.k()), model_->manifold.period(), model_->manifold.fit_rms());
  std::fflush(stdout);
  return status_->Set(nrmc_system_STATE_RUNNING, "model v1 published", 1.0);
}

Status ManifoldLearnerNode::Run() {
  runtime::WhenReady(
      &loop_, [this] { return features_r_.Matched() > 0; },
      [this] { return status_->Set(nrmc_system_STATE_READY, "waiting for learning frames", 0); });
  return loop_.Run();
}

}  // namespace nrmc::manifold_learner
