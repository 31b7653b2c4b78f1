// foxglove/views: the bytes of the view messages as Foxglove's schemas lay
// them out (XCDR1 little-endian, decoded here by hand): the image, the
// camera pose (T_wc = T_cw^-1 as a unit quaternion), the feature and
// prediction annotations (pixel origin + 0.5, s + lead + s_obj' dt), the
// residual. Third-party decoding of the same messages: tests/recorder
// (RecorderMcapJudgeTest). No DDS.
#include "foxglove/views.h"

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace nrmc::foxglove {
namespace {

// Reads XCDR1 little-endian values, aligned from the payload's start (after the 4-byte header).
struct Reader {
  const std::string& b;
  size_t at = 4;
  template <typename T>
  T Get() {
    while ((at - 4) % sizeof(T) != 0) ++at;
    T v;
    std::memcpy(&v, b.data() + at, sizeof(T));
    at += sizeof(T);
    return v;
  }
  std::string String() {
    const uint32_t n = Get<uint32_t>();
    std::string s = b.substr(at, n - 1);
    at += n;
    return s;
  }
};

nrmc_camera_Image* MakeImage() {
  static nrmc_camera_Image im{};
  im.stamps.capture_ns = 12'345'678'901;
  im.width = 4;
  im.height = 3;
  for (int i = 0; i < 12; ++i) im.pixels[i] = static_cast<uint8_t>(10 + i);
  // T_cw: a rotation of 90 degrees about z, then t = (1, 2, 3).
  const double R[9] = {0, -1, 0, 1, 0, 0, 0, 0, 1};
  std::memcpy(im.state.pose.rotation, R, sizeof(R));
  im.state.pose.translation[0] = 1;
  im.state.pose.translation[1] = 2;
  im.state.pose.translation[2] = 3;
  return &im;
}

TEST(FoxgloveViewsTest, RawImageAndFrameTransform) {
  ViewConverter c;
  std::vector<ViewMessage> out;
  c.OnImage(*MakeImage(), &out);
  ASSERT_EQ(out.size(), 2u);
  ASSERT_EQ(out[0].view, ViewId::kImage);
  const std::string& img = out[0].cdr;
  EXPECT_EQ(img.substr(0, 4), std::string("\x00\x01\x00\x00", 4)) << "CDR_LE";
  Reader r{img};
  EXPECT_EQ(r.Get<uint32_t>(), 12u);           // timestamp.sec
  EXPECT_EQ(r.Get<uint32_t>(), 345'678'901u);  // timestamp.nsec
  EXPECT_EQ(r.String(), "camera");
  EXPECT_EQ(r.Get<uint32_t>(), 4u);
  EXPECT_EQ(r.Get<uint32_t>(), 3u);
  EXPECT_EQ(r.String(), "mono8");
  EXPECT_EQ(r.Get<uint32_t>(), 4u);   // step
  EXPECT_EQ(r.Get<uint32_t>(), 12u);  // data length
  for (int i = 0; i < 12; ++i) EXPECT_EQ(static_cast<uint8_t>(img[r.at + i]), 10 + i);
  EXPECT_EQ(img.size(), r.at + 12);

  ASSERT_EQ(out[1].view, ViewId::kPose);
  Reader p{out[1].cdr};
  p.Get<uint32_t>();
  p.Get<uint32_t>();
  EXPECT_EQ(p.String(), "world");
  EXPECT_EQ(p.String(), "camera");
  // T_wc: R^T = rotation of -90 degrees about z; t_wc = -R^T t = -(2, -1, 3).
  const double tx = p.Get<double>(), ty = p.Get<double>(), tz = p.Get<double>();
  EXPECT_DOUBLE_EQ(tx, -2);
  EXPECT_DOUBLE_EQ(ty, 1);
  EXPECT_DOUBLE_EQ(tz, -3);
  const double qx = p.Get<double>(), qy = p.Get<double>(), qz = p.Get<double>(), qw = p.Get<double>();
  EXPECT_NEAR(qx, 0, 1e-15);
  EXPECT_NEAR(qy, 0, 1e-15);
  EXPECT_NEAR(qz, -std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(qw, std::sqrt(0.5), 1e-15);
}

TEST(FoxgloveViewsTest, FeaturesDesiredAndPredictedPoints) {
  ViewConverter c;
  std::vector<nrmc_vision_Feature> pts = {{0, 100, 50, true, true}, {1, 200, 60, false, true}, {2, 0, 0, false, false}};
  nrmc_vision_Features f{};
  f.stamps.capture_ns = 7;
  f.state.frame = 10;
  f.state.t = 0.1;  // dt = t / frame = 0.01
  f.state.intrinsics.fx = 800;
  f.state.intrinsics.fy = 400;
  f.points._buffer = pts.data();
  f.points._length = f.points._maximum = 3;
  c.OnDesired(f);
  std::vector<ViewMessage> out;
  c.OnFeatures(f, &out);
  ASSERT_EQ(out.size(), 1u);
  Reader a{out[0].cdr};
  EXPECT_EQ(a.Get<uint32_t>(), 0u);  // circles
  EXPECT_EQ(a.Get<uint32_t>(), 2u);  // tracked, desired
  a.Get<uint32_t>();
  a.Get<uint32_t>();
  EXPECT_EQ(a.Get<uint32_t>(), 1u);  // POINTS
  ASSERT_EQ(a.Get<uint32_t>(), 2u);  // the valid features
  EXPECT_EQ(a.Get<double>(), 100.5);
  EXPECT_EQ(a.Get<double>(), 50.5);
  EXPECT_EQ(a.Get<double>(), 200.5);
  EXPECT_EQ(a.Get<double>(), 60.5);

  std::vector<double> ff = {1, 2, 3, 4, 5, 6}, lead = {0.001, 0.002, 0.003, 0.004, 0.005, 0.006};
  nrmc_control_Prediction pr{};
  pr.frame = 10;
  pr.usable = true;
  pr.stamps.capture_ns = 7;
  pr.feedforward._buffer = ff.data();
  pr.feedforward._length = 6;
  pr.object_lead._buffer = lead.data();
  pr.object_lead._length = 6;
  out.clear();
  c.OnPrediction(pr, &out);
  ASSERT_EQ(out.size(), 1u);
  Reader q{out[0].cdr};
  q.Get<uint32_t>();
  EXPECT_EQ(q.Get<uint32_t>(), 1u);
  q.Get<uint32_t>();
  q.Get<uint32_t>();
  q.Get<uint32_t>();
  ASSERT_EQ(q.Get<uint32_t>(), 2u);
  EXPECT_NEAR(q.Get<double>(), 100 + 800 * (0.001 + 1 * 0.01) + 0.5, 1e-12);
  EXPECT_NEAR(q.Get<double>(), 50 + 400 * (0.002 + 2 * 0.01) + 0.5, 1e-12);
  EXPECT_NEAR(q.Get<double>(), 200 + 800 * (0.003 + 3 * 0.01) + 0.5, 1e-12);
  EXPECT_NEAR(q.Get<double>(), 60 + 400 * (0.004 + 4 * 0.01) + 0.5, 1e-12);
  // The geometry other pictures of the run draw (nrmc-record video) is the views' less 0.5 px.
  const std::vector<OverlayPoint> tracked = ViewConverter::Tracked(f), desired = c.Desired();
  ASSERT_EQ(tracked.size(), 2u);
  EXPECT_EQ(tracked[1].u, 200);
  EXPECT_EQ(tracked[1].v, 60);
  EXPECT_FALSE(tracked[1].measured);
  ASSERT_EQ(desired.size(), 3u);  // s_d whole, as the view carries it
  const auto predicted = c.Predicted(pr);
  ASSERT_TRUE(predicted.has_value());
  ASSERT_EQ(predicted->size(), 2u);
  EXPECT_NEAR((*predicted)[1].u, 200 + 800 * (0.003 + 3 * 0.01), 1e-12);
  EXPECT_NEAR((*predicted)[1].v, 60 + 400 * (0.004 + 4 * 0.01), 1e-12);
  // Only kept, no view message, when there is nowhere to put it.
  f.state.frame = 12;
  c.OnFeatures(f, nullptr);
  pr.frame = 12;
  EXPECT_TRUE(c.Predicted(pr).has_value());
  // A prediction of a frame whose features were not seen gives nothing.
  pr.frame = 11;
  out.clear();
  c.OnPrediction(pr, &out);
  EXPECT_TRUE(out.empty());
  EXPECT_FALSE(c.Predicted(pr).has_value());
  pr.frame = 10;
  pr.usable = false;
  EXPECT_FALSE(c.Predicted(pr).has_value());
}

TEST(FoxgloveViewsTest, ResidualAndSchemas) {
  nrmc_camera_GroundTruth g{};
  g.frame = 5;
  g.t = 0.05;
  g.phase = nrmc_common_PHASE_CANCELLING;
  g.residual_px = 1.25;
  g.passive_px = 4.5;
  ViewConverter c;
  std::vector<ViewMessage> out;
  c.OnGroundTruth(g, &out);
  ASSERT_EQ(out.size(), 1u);
  Reader r{out[0].cdr};
  EXPECT_EQ(r.Get<uint64_t>(), 5u);
  EXPECT_EQ(r.Get<double>(), 0.05);
  EXPECT_EQ(r.Get<uint8_t>(), 1u);
  EXPECT_EQ(r.Get<double>(), 1.25);
  EXPECT_EQ(r.Get<double>(), 4.5);
  ASSERT_EQ(Views().size(), 5u);
  for (const ViewInfo& v : Views()) {
    const std::string text = v.schema_text;
    const std::string type = std::string(v.schema_name).substr(std::string(v.schema_name).rfind(':') + 1);
    EXPECT_NE(text.find("struct " + type + " {"), std::string::npos) << v.schema_name;
    EXPECT_EQ(text.find("#include"), std::string::npos) << v.schema_name;
  }
}

}  // namespace
}  // namespace nrmc::foxglove
