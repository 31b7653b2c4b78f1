// Foxglove views of a run: the graph's samples as messages of Foxglove's own
// schemas (OMG IDL, the field layout Foxglove publishes in its schemas
// repository, schema names "foxglove::RawImage" etc.), encoded as MCAP "cdr"
// (XCDR1, little-endian, the 4-byte encapsulation header), so Foxglove's
// standard panels show a run without set-up (docs/design.md, "Recordings",
// Foxglove views). The one place the conversion lives: nrmc-record writes
// these channels into its recordings, and a live bridge can publish the same.
// No DDS entities: it takes the IDL types' C structs (decoded samples).
//
// Views (topic, schema, from which graph topic):
//   foxglove/camera/image    foxglove::RawImage        nrmc/camera/image (mono8)
//   foxglove/camera/pose     foxglove::FrameTransform  nrmc/camera/image's camera
//                            state: the camera's pose in "world" (T_wc = T_cw^-1)
//   foxglove/features        foxglove::ImageAnnotations nrmc/vision/features: the
//                            tracked features (green: measured, yellow: coasting)
//                            and the desired ones s_d (blue, once latched)
//   foxglove/prediction      foxglove::ImageAnnotations nrmc/control/prediction:
//                            where the features are predicted when the twist has
//                            acted, s + lead + s_obj' dt (red), from that
//                            frame's features
//   foxglove/residual        nrmc::foxglove::Residual  nrmc/camera/ground_truth:
//                            frame, t, residual and passive residual (px), a
//                            message of plain numbers for the Plot panel
// Image-plane points are in Foxglove's convention (the origin is the top-left
// corner of the top-left pixel): our pixel coordinates (pixel centres at
// integers) plus 0.5. Timestamps are the frame's capture time (stamps.capture_ns).
// Thread-compatible.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "camera.h"
#include "control.h"
#include "vision.h"

namespace nrmc::foxglove {

enum class ViewId { kImage, kPose, kFeatures, kPrediction, kResidual };

struct ViewInfo {
  ViewId id;
  const char* topic;        // e.g. "foxglove/camera/image"
  const char* schema_name;  // e.g. "foxglove::RawImage"
  const char* schema_text;  // self-contained OMG IDL
};
// Every view, in ViewId order.
const std::vector<ViewInfo>& Views();
// The graph topics whose samples view `id` is made from (ViewConverter::OnSample
// needs them all: the features view also shows the desired features, the
// prediction view places the prediction on its frame's features). A tool that
// reads only what its views need reads these (nrmc-bridge).
const std::vector<std::string>& ViewSources(ViewId id);
// Whether samples of graph topic `topic` feed any view.
bool FeedsViews(std::string_view topic);

// One message of a view.
struct ViewMessage {
  ViewId view;
  int64_t stamp_ns;  // the frame's capture time (0 when the sample carries none)
  std::string cdr;   // encapsulation header + XCDR1 payload
};

// A point of the image overlays in our pixel convention (pixel centres at
// integers; the annotation views add 0.5 for Foxglove's).
struct OverlayPoint {
  double u, v;
  bool measured;  // a tracked feature measured in its frame (false: coasting)
};

// Converts graph samples into view messages. Keeps the desired features and
// the recent frames' features (for the predicted positions).
class ViewConverter {
 public:
  // One decoded sample (the IDL type's C struct) of graph topic `topic`, given
  // to the On* below by topic; a topic no view uses is ignored.
  void OnSample(std::string_view topic, const void* sample, std::vector<ViewMessage>* out);
  void OnImage(const nrmc_camera_Image& image, std::vector<ViewMessage>* out);
  // out == nullptr: the frame is only kept (for Predicted), no view message.
  void OnFeatures(const nrmc_vision_Features& features, std::vector<ViewMessage>* out);
  void OnDesired(const nrmc_vision_Features& desired);
  void OnPrediction(const nrmc_control_Prediction& prediction, std::vector<ViewMessage>* out);
  void OnGroundTruth(const nrmc_camera_GroundTruth& truth, std::vector<ViewMessage>* out);

  // The geometry the annotation views carry, for other pictures of a run
  // (nrmc-record video): the valid tracked features of a frame;
  static std::vector<OverlayPoint> Tracked(const nrmc_vision_Features& features);
  // the desired features s_d (empty before OnDesired);
  std::vector<OverlayPoint> Desired() const;
  // where the prediction puts its frame's valid features when the twist has
  // acted, s + lead + s_obj' dt (docs/design.md, "Prediction"); nullopt when
  // it is not usable or its frame's features were not seen (OnFeatures first).
  std::optional<std::vector<OverlayPoint>> Predicted(const nrmc_control_Prediction& prediction) const;

  // Frames of features kept for the predictions (a prediction follows its features closely).
  static constexpr size_t kKeptFrames = 64;

 private:
  struct Point {
    double u, v;
    bool measured, valid;
  };
  struct Frame {
    std::vector<Point> points;  // by id
    double fx = 0, fy = 0;
    double dt = 0;              // t / frame (t = frame / rate_hz), 0 for frame 0
  };
  std::map<uint64_t, Frame> frames_;
  std::vector<Point> desired_;
};

}  // namespace nrmc::foxglove
