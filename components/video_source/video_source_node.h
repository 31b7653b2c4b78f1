// video-source: a video file or a camera in place of camera-sim
// (docs/design.md, "Real video in"). Publishes each frame as the image topic
// with its camera state (the calibration's K, the reference pose: there is no
// robot), and the partial 3-D model (the first frame's features as the tracker
// will choose them -- features LK: its Shi-Tomasi corners, BLOBS: the blobs --
// back-projected at depth_m), latched; every writer speaks for camera-sim,
// the table's writer of those topics (Writer identity). The graph runs open
// loop: LEARNING for learn_seconds, WAITING until the model is on the model
// topic, then CANCELLING (the predictor predicts; no servo, no twist) for
// cancel_seconds or until the video ends. It judges the predictions per
// horizon (one frame, 50, 150, 200 ms): with no ground truth, the predicted
// reference appearance a_hat(t + h) against the tracked features of the frame
// at t + h (the reference view: the camera never moves), in pixels of the
// calibrated K, RMS over the predictions made from settle_seconds into
// cancelling on (Metric).
//
// Clocks: lockstep (frame k+1 once the tracker's features of frame k and, when
// cancelling, the predictor's prediction of it have come; a frame without them
// is sent again after lockstep_resend_s; the run fails after
// lockstep_timeout_s) or realtime (a timer at rate_hz).
// Ends with a summary: the video ended, or the cancelling frames are done.
// Single-threaded (one Loop).
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "config.pb.h"
#include "runtime/component.h"
#include "runtime/messages.h"
#include "video_source/calibration.h"
#include "video_source/frame_source.h"

namespace nrmc::video_source {

class VideoSourceNode : public runtime::Component {
 public:
  using Config = config::VideoSourceConfig;
  static runtime::NodeInfo Info();
  // The configuration's rules, then the calibration file (a missing or malformed one: exit 2).
  static Status Validate(const Config& c, const std::string& source);
  // Opens the source and reads its first frame (the object model). Errors: a file or
  // camera that cannot be opened, no frame, too few features in it.
  static Result<std::unique_ptr<VideoSourceNode>> Create(const Config& config, const runtime::Participant& participant);

 private:
  friend class runtime::Component;
  VideoSourceNode(const Config& config, const runtime::Participant& participant, Calibration calibration,
                  FrameSource source, cv::Mat first, Eigen::Matrix3Xd model);
  Status Init() override;
  bool Ready() override { return true; }
  std::string ReadyDetail() const override { return "waiting for the graph"; }
  Status OnReady() override;
  Status AfterLoop(Status loop_status) override;

  bool Lockstep() const { return config_.run().clock() != config::REALTIME; }
  double Dt() const { return 1.0 / config_.run().rate_hz(); }
  void TakeStatuses();          // the peers' latest states (the start gate)
  bool GraphReady();
  Status StartRun();
  Status Publish();             // frame k_ (again, on a resend)
  Status Step();                // the next frame: its phase, its image (or the end)
  Status OnFeatures();
  Status OnPrediction();
  Status OnModel();
  Status OnResend();            // lockstep timer
  Status OnTick();              // realtime timer
  Status TryAdvance();          // lockstep: frame k_ answered?
  // Horizon h's prediction for `frame` against the frame's features, once both came (once each).
  void Judge(size_t h, uint64_t frame);
  Status Finish(const std::string& why);

  Config config_;
  Calibration calibration_;
  FrameSource source_;
  cv::Mat image_;               // frame k_
  Eigen::Matrix3Xd model_;      // the partial 3-D model (world = the reference camera)
  runtime::Writer<nrmc_camera_Image> image_w_;
  runtime::Writer<nrmc_common_CameraState> state_w_;
  runtime::Writer<nrmc_camera_ObjectModel> object_w_;
  runtime::Reader<nrmc_vision_Features> features_r_;
  runtime::Reader<nrmc_control_Prediction> prediction_r_;
  runtime::Reader<nrmc_model_AppearanceModel> model_r_;
  runtime::Reader<nrmc_system_ComponentStatus> status_r_;
  std::map<std::string, nrmc_system_ComponentState> peers_;
  runtime::Loop::Timer start_timer_, resend_timer_, tick_timer_;

  int64_t k_ = 0, learn_frames_ = 0, cancel_frames_ = 0, cancel_start_ = -1;
  RunPhase phase_ = RunPhase::kLearning;
  bool have_model_ = false, waiting_ = false, summarized_ = false, answered_features_ = false,
       answered_prediction_ = false, fresh_ = true;  // fresh_: frame k_ not sent yet
  uint32_t model_version_ = 0;
  int64_t sent_ns_ = 0, waiting_since_ns_ = 0, resends_ = 0, predictions_ = 0;
  // The judge: features (normalised) by frame, and per horizon (one frame, then
  // AheadFrames: 50, 150, 200 ms) the predicted reference appearances by the
  // frame they are for (emptied once judged) and the error over the metric window.
  struct Horizon {
    int frames = 1;  // ahead of the frame predicted from
    std::map<uint64_t, Eigen::VectorXd> predicted;
    double sum2 = 0, max = 0;
    int64_t count = 0;
    // The baseline: the features of the frame predicted from, held (no prediction).
    double hold_sum2 = 0;
    int64_t hold_count = 0;
    double Rms() const;
    double HoldRms() const;
  };
  std::map<uint64_t, Eigen::VectorXd> features_;
  std::vector<Horizon> horizons_;
};

}  // namespace nrmc::video_source
