// Plot: rendering size/type/content, PNG output, log and equal-aspect axes,
// and the errors for bad input.
#include "experiment/plot.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

namespace nrmc {
namespace {

// The first two palette entries (matplotlib tab10 blue and orange), BGR.
const cv::Vec3b kBlue(180, 119, 31);
const cv::Vec3b kOrange(14, 127, 255);

int CountNear(const cv::Mat& img, const cv::Vec3b& colour, int tolerance = 8) {
  int n = 0;
  for (int r = 0; r < img.rows; ++r)
    for (int c = 0; c < img.cols; ++c) {
      const cv::Vec3b p = img.at<cv::Vec3b>(r, c);
      if (std::abs(p[0] - colour[0]) <= tolerance && std::abs(p[1] - colour[1]) <= tolerance &&
          std::abs(p[2] - colour[2]) <= tolerance)
        ++n;
    }
  return n;
}

int CountNonWhite(const cv::Mat& img) {
  int n = 0;
  for (int r = 0; r < img.rows; ++r)
    for (int c = 0; c < img.cols; ++c)
      if (img.at<cv::Vec3b>(r, c) != cv::Vec3b(255, 255, 255)) ++n;
  return n;
}

// Bounding box of the pixels close to `colour` (empty if there are none).
cv::Rect BoundingBoxOf(const cv::Mat& img, const cv::Vec3b& colour) {
  int x0 = img.cols, y0 = img.rows, x1 = -1, y1 = -1;
  for (int r = 0; r < img.rows; ++r)
    for (int c = 0; c < img.cols; ++c) {
      const cv::Vec3b p = img.at<cv::Vec3b>(r, c);
      if (std::abs(p[0] - colour[0]) > 8 || std::abs(p[1] - colour[1]) > 8 || std::abs(p[2] - colour[2]) > 8)
        continue;
      x0 = std::min(x0, c);
      y0 = std::min(y0, r);
      x1 = std::max(x1, c);
      y1 = std::max(y1, r);
    }
  return x1 < 0 ? cv::Rect() : cv::Rect(x0, y0, x1 - x0 + 1, y1 - y0 + 1);
}

std::string TempPath(const std::string& name) { return ::testing::TempDir() + name; }

Plot TwoSeriesPlot() {
  PlotOptions o;
  o.title = "Prediction error against horizon";
  o.x_label = "horizon [frames]";
  o.y_label = "RMS error [px]";
  Plot plot(o);
  Series a, b;
  a.label = "with manifold";
  b.label = "without";
  for (int i = 0; i <= 10; ++i) {
    a.x.push_back(i);
    a.y.push_back(0.5 + 0.1 * i);
    a.y_error.push_back(0.05 + 0.01 * i);
    b.x.push_back(i);
    b.y.push_back(0.5 + 0.02 * i * i);
    b.y_error.push_back(0.1);
  }
  EXPECT_TRUE(plot.Add(a).ok());
  EXPECT_TRUE(plot.Add(b).ok());
  return plot;
}

TEST(PlotTest, TwoSeriesWithErrorBarsRenderToTheConfiguredSize) {
  const Plot plot = TwoSeriesPlot();
  auto img = plot.Render();
  ASSERT_TRUE(img.ok()) << img.status().ToString();
  EXPECT_EQ(img->cols, 800);
  EXPECT_EQ(img->rows, 500);
  EXPECT_EQ(img->type(), CV_8UC3);
  EXPECT_GT(CountNonWhite(*img), 5000);
  EXPECT_GT(CountNear(*img, kBlue), 100);
  EXPECT_GT(CountNear(*img, kOrange), 100);
  // Corners are background; the axes box is black somewhere.
  EXPECT_EQ(img->at<cv::Vec3b>(0, 0), cv::Vec3b(255, 255, 255));
  EXPECT_EQ(img->at<cv::Vec3b>(499, 799), cv::Vec3b(255, 255, 255));
  EXPECT_GT(CountNear(*img, cv::Vec3b(0, 0, 0), 0), 1000);
}

TEST(PlotTest, CustomSizeIsHonoured) {
  PlotOptions o;
  o.width = 320;
  o.height = 240;
  Plot plot(o);
  ASSERT_TRUE(plot.Add({"", {0, 1, 2}, {3, 1, 2}, {}, true, true}).ok());
  auto img = plot.Render();
  ASSERT_TRUE(img.ok()) << img.status().ToString();
  EXPECT_EQ(img->size(), cv::Size(320, 240));
}

TEST(PlotTest, RenderingIsDeterministic) {
  const Plot plot = TwoSeriesPlot();
  auto a = plot.Render();
  auto b = plot.Render();
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(cv::norm(*a, *b, cv::NORM_INF), 0.0);
}

TEST(PlotTest, WritePngProducesAReadablePng) {
  const Plot plot = TwoSeriesPlot();
  const std::string path = TempPath("plot_test_two_series.png");
  const Status st = plot.WritePng(path);
  ASSERT_TRUE(st.ok()) << st.ToString();

  std::ifstream in(path, std::ios::binary);
  ASSERT_TRUE(in.good());
  std::vector<unsigned char> head(8);
  in.read(reinterpret_cast<char*>(head.data()), 8);
  const std::vector<unsigned char> signature = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  EXPECT_EQ(head, signature);

  const cv::Mat back = cv::imread(path, cv::IMREAD_COLOR);
  ASSERT_FALSE(back.empty());
  EXPECT_EQ(back.size(), cv::Size(800, 500));
  auto rendered = plot.Render();
  ASSERT_TRUE(rendered.ok());
  EXPECT_EQ(cv::norm(back, *rendered, cv::NORM_INF), 0.0);  // PNG is lossless
}

TEST(PlotTest, LegendBestCornerMovesTheLegendOffTheData) {
  // Data rising into the top-right corner: a fixed top-right legend sits there,
  // the best-corner legend moves elsewhere.
  PlotOptions o;
  o.legend_best_corner = false;
  Series s;
  s.label = "rising";
  for (int i = 0; i <= 50; ++i) {
    s.x.push_back(i);
    s.y.push_back(i * i);
  }
  Plot top_right(o);
  ASSERT_TRUE(top_right.Add(s).ok());
  o.legend_best_corner = true;
  Plot best(o);
  ASSERT_TRUE(best.Add(s).ok());
  auto a = top_right.Render();
  auto b = best.Render();
  ASSERT_TRUE(a.ok() && b.ok());
  // The legend frame colour (light grey border) appears in the left half only
  // when the legend was moved.
  auto frame_pixels_in_left_half = [](const cv::Mat& img) {
    return CountNear(img(cv::Rect(0, 0, img.cols / 2, img.rows)), cv::Vec3b(190, 190, 190), 0);
  };
  EXPECT_LT(frame_pixels_in_left_half(*a), 20);
  EXPECT_GT(frame_pixels_in_left_half(*b), 100);
}

TEST(PlotTest, FixedRangesClipWhatLiesOutside) {
  // One unlabelled marker series at x = 20: inside a fixed x range [0, 30] it is drawn,
  // outside [0, 10] nothing of its colour is (the data's own range would hold it).
  const auto render = [](std::pair<double, double> x) {
    Plot plot(PlotOptions{});
    EXPECT_TRUE(plot.Add({"", {20, 21}, {5, 5}, {}, true, false, 0}).ok());
    plot.SetRanges({x, std::pair{0.0, 10.0}});
    auto img = plot.Render();
    EXPECT_TRUE(img.ok()) << img.status().ToString();
    return img.ok() ? *img : cv::Mat();
  };
  EXPECT_GT(CountNear(render({0, 30}), kBlue), 10);
  EXPECT_EQ(CountNear(render({0, 10}), kBlue), 0);
  Plot bad(PlotOptions{});
  ASSERT_TRUE(bad.Add({"a", {0, 1}, {0, 1}, {}, true, true, -1}).ok());
  bad.SetRanges({std::pair{1.0, 1.0}, std::nullopt});
  const auto r = bad.Render();
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("x range [1, 1]"), std::string::npos) << r.status().ToString();
}

TEST(PlotTest, LogYSkipsNonPositivePoints) {
  PlotOptions o;
  o.log_y = true;
  o.title = "log";
  Plot plot(o);
  Series s;
  s.label = "decay";
  for (int i = 0; i < 8; ++i) {
    s.x.push_back(i);
    s.y.push_back(std::pow(10.0, -i));
    s.y_error.push_back(0.5 * std::pow(10.0, -i));
  }
  s.y[3] = 0.0;   // skipped, breaks the line
  s.y[5] = -1.0;  // skipped
  ASSERT_TRUE(plot.Add(s).ok());
  auto img = plot.Render();
  ASSERT_TRUE(img.ok()) << img.status().ToString();
  EXPECT_EQ(img->size(), cv::Size(800, 500));
  EXPECT_GT(CountNear(*img, kBlue), 50);
}

TEST(PlotTest, LogYWithinOneDecadeRenders) {
  PlotOptions o;
  o.log_y = true;
  Plot plot(o);
  ASSERT_TRUE(plot.Add({"narrow", {0, 1, 2}, {2.0, 3.0, 4.5}, {}, true, true}).ok());
  auto img = plot.Render();
  ASSERT_TRUE(img.ok()) << img.status().ToString();
}

TEST(PlotTest, LogYRejectsAllNonPositiveData) {
  PlotOptions o;
  o.log_y = true;
  Plot plot(o);
  ASSERT_TRUE(plot.Add({"zeros", {0, 1, 2}, {0.0, -1.0, 0.0}, {}, true, true}).ok());
  auto img = plot.Render();
  ASSERT_FALSE(img.ok());
  EXPECT_EQ(img.status().code(), Code::kInvalidArgument);
  EXPECT_NE(img.status().message().find("positive"), std::string::npos) << img.status().message();
  EXPECT_FALSE(plot.WritePng(TempPath("plot_test_log_zeros.png")).ok());
}

TEST(PlotTest, EqualAspectDrawsACircleRound) {
  Series circle;
  circle.markers = false;  // unlabelled: no legend swatch in the bounding box
  for (int i = 0; i <= 200; ++i) {
    const double t = 2.0 * std::numbers::pi * i / 200.0;
    circle.x.push_back(std::cos(t));
    circle.y.push_back(std::sin(t));
  }
  PlotOptions o;
  o.equal_aspect = true;
  Plot round(o);
  ASSERT_TRUE(round.Add(circle).ok());
  auto img = round.Render();
  ASSERT_TRUE(img.ok()) << img.status().ToString();
  const cv::Rect box = BoundingBoxOf(*img, kBlue);
  EXPECT_NEAR(box.width, box.height, 4) << box;

  o.equal_aspect = false;
  Plot stretched(o);
  ASSERT_TRUE(stretched.Add(circle).ok());
  auto img2 = stretched.Render();
  ASSERT_TRUE(img2.ok());
  const cv::Rect box2 = BoundingBoxOf(*img2, kBlue);
  EXPECT_GT(box2.width, box2.height + 100) << box2;  // 800x500 figure stretches it
}

TEST(PlotTest, DegenerateDataGetsARange) {
  Plot plot({});
  ASSERT_TRUE(plot.Add({"one point", {2.0}, {5.0}, {}, true, true}).ok());
  auto img = plot.Render();
  ASSERT_TRUE(img.ok()) << img.status().ToString();
  EXPECT_GT(CountNear(*img, kBlue), 10);

  Plot zeros({});
  ASSERT_TRUE(zeros.Add({"", {0, 0}, {0, 0}, {}, true, true}).ok());
  EXPECT_TRUE(zeros.Render().ok());
}

TEST(PlotTest, ExtremeButFiniteValuesDoNotCrash) {
  Plot plot({});
  ASSERT_TRUE(plot.Add({"", {-1e308, 1e308}, {1e-300, 1e300}, {}, true, true}).ok());
  auto img = plot.Render();  // either a figure or a clear error, never a crash
  if (!img.ok()) {
    EXPECT_EQ(img.status().code(), Code::kInvalidArgument);
  }

  Plot large({});
  ASSERT_TRUE(large.Add({"", {0, 1e6, 2e6}, {1e-5, 2e-5, 3e-5}, {}, true, true}).ok());
  EXPECT_TRUE(large.Render().ok());
}

TEST(PlotTest, AddRejectsSizeMismatch) {
  Plot plot({});
  ASSERT_TRUE(plot.Add({"ok", {0, 1}, {0, 1}, {}, true, true}).ok());
  const Status st = plot.Add({"rho", {0, 1, 2}, {0, 1}, {}, true, true});
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.code(), Code::kInvalidArgument);
  EXPECT_NE(st.message().find("series 1"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("rho"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("3"), std::string::npos) << st.message();
}

TEST(PlotTest, AddRejectsErrorBarSizeMismatchAndNegativeErrors) {
  Plot plot({});
  const Status mismatch = plot.Add({"e", {0, 1}, {0, 1}, {0.1}, true, true});
  ASSERT_FALSE(mismatch.ok());
  EXPECT_NE(mismatch.message().find("y_error"), std::string::npos) << mismatch.message();

  const Status negative = plot.Add({"e", {0, 1}, {0, 1}, {0.1, -0.2}, true, true});
  ASSERT_FALSE(negative.ok());
  EXPECT_NE(negative.message().find("point 1"), std::string::npos) << negative.message();
}

TEST(PlotTest, AddRejectsNonFiniteValuesNamingThePoint) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  Plot plot({});
  const Status y_nan = plot.Add({"noisy", {0, 1, 2, 3}, {0, 1, nan, 3}, {}, true, true});
  ASSERT_FALSE(y_nan.ok());
  EXPECT_EQ(y_nan.code(), Code::kInvalidArgument);
  EXPECT_NE(y_nan.message().find("point 2"), std::string::npos) << y_nan.message();
  EXPECT_NE(y_nan.message().find("noisy"), std::string::npos) << y_nan.message();
  EXPECT_NE(y_nan.message().find(" y "), std::string::npos) << y_nan.message();

  const Status x_inf = plot.Add({"", {0, inf}, {0, 1}, {}, true, true});
  ASSERT_FALSE(x_inf.ok());
  EXPECT_NE(x_inf.message().find("point 1"), std::string::npos) << x_inf.message();

  const Status e_nan = plot.Add({"", {0, 1}, {0, 1}, {nan, 0}, true, true});
  ASSERT_FALSE(e_nan.ok());
  EXPECT_NE(e_nan.message().find("y_error"), std::string::npos) << e_nan.message();

  // Rejected series are not kept.
  EXPECT_EQ(plot.Render().status().code(), Code::kFailedPrecondition);
}

TEST(PlotTest, RenderWithoutSeriesFails) {
  Plot plot({});
  auto img = plot.Render();
  ASSERT_FALSE(img.ok());
  EXPECT_NE(img.status().message().find("no series"), std::string::npos) << img.status().message();
  EXPECT_FALSE(plot.WritePng(TempPath("plot_test_empty.png")).ok());
}

TEST(PlotTest, RenderWithOnlyEmptySeriesFails) {
  Plot plot({});
  ASSERT_TRUE(plot.Add({"empty", {}, {}, {}, true, true}).ok());
  auto img = plot.Render();
  ASSERT_FALSE(img.ok());
  EXPECT_EQ(img.status().code(), Code::kInvalidArgument);
}

TEST(PlotTest, TooSmallFigureFails) {
  PlotOptions o;
  o.width = 10;
  o.height = 10;
  Plot plot(o);
  ASSERT_TRUE(plot.Add({"", {0, 1}, {0, 1}, {}, true, true}).ok());
  auto img = plot.Render();
  ASSERT_FALSE(img.ok());
  EXPECT_EQ(img.status().code(), Code::kInvalidArgument);
  EXPECT_NE(img.status().message().find("10x10"), std::string::npos) << img.status().message();
}

TEST(PlotTest, WritePngToMissingDirectoryIsAnIoErrorNamingThePath) {
  const Plot plot = TwoSeriesPlot();
  const std::string path = TempPath("plot_test_no_such_dir/sub/figure.png");
  const Status st = plot.WritePng(path);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.code(), Code::kIo);
  EXPECT_NE(st.message().find(path), std::string::npos) << st.message();
}

TEST(PlotTest, WritePngRejectsOtherExtensions) {
  const Plot plot = TwoSeriesPlot();
  const Status st = plot.WritePng(TempPath("plot_test_figure.jpg"));
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.code(), Code::kInvalidArgument);
  EXPECT_FALSE(plot.WritePng("").ok());
}

}  // namespace
}  // namespace nrmc
