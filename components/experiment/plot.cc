// Line plots drawn with OpenCV (see plot.h).
//
// Rendering works in "axis space": x as given, y as given or log10(y). The
// data ranges (error bars included) get 5 % padding, "nice" 1/2/5 x 10^n ticks
// (decades on a log axis) and a layout whose margins are measured from the
// actual tick-label and axis-label text, so nothing overlaps at any figure size
// that leaves room for an axes box. Everything OpenCV might throw is caught
// and returned as a Status.
#include "experiment/plot.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <limits>
#include <string>
#include <system_error>
#include <tuple>
#include <utility>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace nrmc {
namespace {

// ---- Style ------------------------------------------------------------------

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr double kTickFontScale = 0.5;
constexpr double kLabelFontScale = 0.6;
constexpr double kTitleFontScale = 0.6;
constexpr int kTextThickness = 1;

const cv::Scalar kWhite(255, 255, 255);
const cv::Scalar kBlack(0, 0, 0);
const cv::Scalar kGrid(225, 225, 225);
const cv::Scalar kLegendBorder(190, 190, 190);

// matplotlib's tab10, as BGR.
constexpr std::array<std::array<unsigned char, 3>, 10> kPalette = {{
    {180, 119, 31},   // blue    #1f77b4
    {14, 127, 255},   // orange  #ff7f0e
    {44, 160, 44},    // green   #2ca02c
    {40, 39, 214},    // red     #d62728
    {189, 103, 148},  // purple  #9467bd
    {75, 86, 140},    // brown   #8c564b
    {194, 119, 227},  // pink    #e377c2
    {127, 127, 127},  // grey    #7f7f7f
    {34, 189, 188},   // olive   #bcbd22
    {207, 190, 23},   // cyan    #17becf
}};

cv::Scalar SeriesColour(size_t index) {
  const auto& c = kPalette[index % kPalette.size()];
  return cv::Scalar(c[0], c[1], c[2]);
}

constexpr int kLineThickness = 2;
constexpr int kMarkerRadius = 3;
constexpr int kErrorCapHalfWidth = 4;
constexpr int kMajorTickLength = 5;
constexpr int kMinorTickLength = 3;
constexpr int kPad = 10;  // outer margin and gap between text blocks

constexpr int kMinWidth = 160, kMinHeight = 120, kMaxSide = 16384;
constexpr int kMinAxesSide = 40;  // smallest axes box worth drawing
constexpr int kMaxTicks = 200;

// Sub-pixel drawing: OpenCV's `shift` argument takes coordinates in 1/16 px.
constexpr int kShift = 4;
constexpr double kSubPixel = 1 << kShift;

// ---- Small helpers ------------------------------------------------------------

std::string FormatNumber(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

struct TextBox {
  cv::Size size;  // width and cap height
  int baseline = 0;
};

TextBox MeasureText(const std::string& text, double scale) {
  TextBox box;
  box.size = cv::getTextSize(text, kFont, scale, kTextThickness, &box.baseline);
  return box;
}

// Text and font scale that fit in `max_width` px: the scale shrinks to no
// less than 2/3 of `scale`, then the text is cut and ends in "..".
std::pair<std::string, double> FitText(std::string text, double scale, int max_width) {
  const double min_scale = scale * 2.0 / 3.0;
  double s = scale;
  while (s > min_scale && MeasureText(text, s).size.width > max_width) s = std::max(min_scale, s - 0.05);
  if (MeasureText(text, s).size.width <= max_width) return {text, s};
  while (!text.empty() && MeasureText(text + "..", s).size.width > max_width) text.pop_back();
  return {text.empty() ? text : text + "..", s};
}

// Draws text with its baseline at `baseline_y`, horizontally centred on
// `center_x` (align = 0), left-aligned at it (align = -1) or right-aligned
// (align = +1). Keeps the text inside the image where it can.
void PutText(cv::Mat& img, const std::string& text, int anchor_x, int baseline_y, int align,
             double scale) {
  if (text.empty()) return;
  const TextBox box = MeasureText(text, scale);
  int x = anchor_x;
  if (align == 0) x -= box.size.width / 2;
  if (align > 0) x -= box.size.width;
  x = std::max(0, std::min(x, img.cols - box.size.width));
  cv::putText(img, text, cv::Point(x, baseline_y), kFont, scale, kBlack, kTextThickness, cv::LINE_AA);
}

// Draws text reading bottom-to-top, centred on `center`: rendered upright into
// a white scratch image, rotated 90 degrees counter-clockwise and darkened
// onto the canvas (min), so whatever is already drawn there survives.
void PutRotatedText(cv::Mat& img, const std::string& text, cv::Point center, double scale) {
  if (text.empty()) return;
  const TextBox box = MeasureText(text, scale);
  cv::Mat upright(box.size.height + box.baseline + 4, box.size.width + 4, CV_8UC3, kWhite);
  cv::putText(upright, text, cv::Point(2, 2 + box.size.height), kFont, scale, kBlack, kTextThickness,
              cv::LINE_AA);
  cv::Mat rotated;
  cv::rotate(upright, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
  const cv::Rect dst(center.x - rotated.cols / 2, center.y - rotated.rows / 2, rotated.cols,
                     rotated.rows);
  const cv::Rect clipped = dst & cv::Rect(0, 0, img.cols, img.rows);
  if (clipped.empty()) return;
  cv::Mat src = rotated(cv::Rect(clipped.x - dst.x, clipped.y - dst.y, clipped.width, clipped.height));
  cv::Mat target = img(clipped);
  cv::min(target, src, target);
}

// ---- Ranges and ticks --------------------------------------------------------

struct Range {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void Add(double v) {
    if (!std::isfinite(v)) return;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  bool empty() const { return !(lo <= hi); }
  double span() const { return hi - lo; }
};

// Pads by 5 % per side; a (numerically) degenerate range becomes centre +- 1
// decade on a log axis, centre +- 10 % for a non-zero centre, else +- 1.
Status PadRange(Range& r, const std::string& axis, bool log_axis) {
  const double span = r.span();
  if (!std::isfinite(span)) return Status::InvalidArgument(axis + " data range is too large to plot");
  const double magnitude = std::max(std::abs(r.lo), std::abs(r.hi));
  if (span <= magnitude * 1e-12) {
    const double c = 0.5 * (r.lo + r.hi);
    const double half = log_axis ? 1.0 : (c != 0.0 ? 0.1 * std::abs(c) : 1.0);
    r.lo = c - half;
    r.hi = c + half;
  } else {
    r.lo -= 0.05 * span;
    r.hi += 0.05 * span;
  }
  if (!std::isfinite(r.lo) || !std::isfinite(r.hi) || !std::isfinite(r.span()))
    return Status::InvalidArgument(axis + " data range is too large to plot");
  return Status::Ok();
}

struct Ticks {
  std::vector<double> major;        // axis-space positions
  std::vector<std::string> labels;  // one per major tick
  std::vector<double> minor;        // axis-space positions, unlabelled
};

// The 1, 2, 5 or 10 times a power of ten nearest to raw on a log scale (the
// thresholds are the geometric midpoints), so the tick count stays close to
// the target instead of up to halving or doubling it.
double NiceStep(double raw) {
  const double e = std::floor(std::log10(raw));
  const double p = std::pow(10.0, e);
  const double f = raw / p;
  const double nice = f < std::sqrt(2.0) ? 1.0 : f < std::sqrt(10.0) ? 2.0 : f < std::sqrt(50.0) ? 5.0 : 10.0;
  return nice * p;
}

// The next coarser nice step: 1 -> 2 -> 5 -> 10.
double NextNiceStep(double step) { return NiceStep(step * 1.5); }

// Compact scientific form: 1.5e6, -2e-4.
std::string FormatScientific(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*e", std::clamp(digits, 0, 12), v);
  std::string s(buf);
  const size_t e = s.find('e');
  if (e == std::string::npos) return s;
  std::string mantissa = s.substr(0, e);
  const int exponent = std::atoi(s.c_str() + e + 1);
  if (mantissa.find('.') != std::string::npos) {
    while (!mantissa.empty() && mantissa.back() == '0') mantissa.pop_back();
    if (!mantissa.empty() && mantissa.back() == '.') mantissa.pop_back();
  }
  return mantissa + "e" + std::to_string(exponent);
}

std::string FormatLinearTick(double v, double step, double magnitude) {
  if (std::abs(v) < step * 1e-6) return "0";
  const int step_exponent = static_cast<int>(std::floor(std::log10(step) + 1e-9));
  if (magnitude >= 1e5 || step < 1e-3) {
    const int v_exponent = static_cast<int>(std::floor(std::log10(std::abs(v))));
    return FormatScientific(v, v_exponent - step_exponent);
  }
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", std::clamp(-step_exponent, 0, 12), v);
  return buf;
}

Ticks LinearTicks(double lo, double hi, double step) {
  Ticks t;
  const double magnitude = std::max(std::abs(lo), std::abs(hi));
  const double first = std::ceil(lo / step - 1e-9);
  for (int i = 0; i < kMaxTicks; ++i) {
    const double v = (first + i) * step;
    if (v > hi + step * 1e-9) break;
    t.major.push_back(v);
    t.labels.push_back(FormatLinearTick(v, step, magnitude));
  }
  return t;
}

// Widest label (or tallest, for a vertical axis) in pixels.
int LabelExtent(const Ticks& t, bool vertical) {
  int extent = 0;
  for (const auto& label : t.labels) {
    const TextBox box = MeasureText(label, kTickFontScale);
    extent = std::max(extent, vertical ? box.size.height + box.baseline : box.size.width);
  }
  return extent;
}

// Smallest pixel distance between neighbouring major ticks.
double TickSpacingPx(const Ticks& t, double lo, double hi, int length_px) {
  double spacing = std::numeric_limits<double>::infinity();
  for (size_t i = 1; i < t.major.size(); ++i)
    spacing = std::min(spacing, (t.major[i] - t.major[i - 1]) / (hi - lo) * length_px);
  return spacing;
}

// Nice linear ticks, about one per `px_per_tick`, coarsened until the labels
// leave a gap of `min_gap` px between them.
Ticks ChooseLinearTicks(double lo, double hi, int length_px, int px_per_tick, bool vertical) {
  const int target = std::max(2, length_px / px_per_tick);
  double step = NiceStep((hi - lo) / target);
  Ticks t = LinearTicks(lo, hi, step);
  for (int attempt = 0; attempt < 8 && t.major.size() > 2; ++attempt) {
    const int gap = vertical ? 6 : 14;
    if (TickSpacingPx(t, lo, hi, length_px) >= LabelExtent(t, vertical) + gap) break;
    step = NextNiceStep(step);
    t = LinearTicks(lo, hi, step);
  }
  return t;
}

std::string DecadeLabel(int exponent) { return "1e" + std::to_string(exponent); }

// Ticks for a log10 axis; lo and hi are exponents. Decades when at least two
// fit; otherwise 1/2/5 (then 1..9) times a power of ten; as a last resort
// nice linear ticks in value space.
Ticks ChooseLogTicks(double lo, double hi, int length_px, int px_per_tick) {
  Ticks t;
  // Doubles hold 10^-324 .. 10^308; equal_aspect may stretch the range beyond.
  lo = std::clamp(lo, -330.0, 330.0);
  hi = std::clamp(hi, -330.0, 330.0);
  const int target = std::max(2, length_px / px_per_tick);
  const int first = static_cast<int>(std::ceil(lo - 1e-9));
  const int last = static_cast<int>(std::floor(hi + 1e-9));
  const int decades = last - first + 1;
  if (decades >= 2) {
    const int stride = std::max(1, (decades + target - 1) / target);
    const int start = static_cast<int>(std::ceil(static_cast<double>(first) / stride)) * stride;
    for (int e = start; e <= last && static_cast<int>(t.major.size()) < kMaxTicks; e += stride) {
      t.major.push_back(e);
      t.labels.push_back(DecadeLabel(e));
    }
    if (stride == 1) {  // unlabelled 2..9 x 10^e ticks
      for (int e = first - 1; e <= last; ++e)
        for (int m = 2; m <= 9; ++m) {
          const double v = e + std::log10(static_cast<double>(m));
          if (v >= lo && v <= hi) t.minor.push_back(v);
        }
    }
    return t;
  }
  for (const std::vector<int>& mantissas : {std::vector<int>{1, 2, 5}, std::vector<int>{1, 2, 3, 4, 5, 6, 7, 8, 9}}) {
    Ticks m;
    for (int e = first - 1; e <= last; ++e)
      for (int mant : mantissas) {
        const double v = e + std::log10(static_cast<double>(mant));
        if (v < lo - 1e-9 || v > hi + 1e-9) continue;
        m.major.push_back(v);
        // Plain numbers near 1 (2, 30, 0.05), compact scientific otherwise.
        m.labels.push_back(e >= -3 && e <= 4    ? FormatNumber(mant * std::pow(10.0, e))
                           : mant == 1          ? DecadeLabel(e)
                                                : std::to_string(mant) + "e" + std::to_string(e));
      }
    if (m.major.size() >= 2 && static_cast<int>(m.major.size()) <= 2 * target) return m;
  }
  const double vlo = std::pow(10.0, lo), vhi = std::pow(10.0, hi);
  const Ticks lin = LinearTicks(vlo, vhi, NiceStep((vhi - vlo) / target));
  for (size_t i = 0; i < lin.major.size(); ++i) {
    if (lin.major[i] <= 0.0) continue;
    t.major.push_back(std::log10(lin.major[i]));
    t.labels.push_back(lin.labels[i]);
  }
  return t;
}

// ---- Layout ------------------------------------------------------------------

struct Layout {
  cv::Rect axes;  // the axes box; data map onto its border pixels inclusive
  Range x, y;     // axis-space ranges
  Ticks x_ticks, y_ticks;
};

// Expands the shorter range so one data unit spans the same pixels on both axes.
void EqualiseAspect(Range& x, Range& y, const cv::Size& axes_px) {
  const double ux = x.span() / std::max(1, axes_px.width - 1);
  const double uy = y.span() / std::max(1, axes_px.height - 1);
  if (ux > uy) {
    const double c = 0.5 * (y.lo + y.hi), half = 0.5 * ux * (axes_px.height - 1);
    y.lo = c - half;
    y.hi = c + half;
  } else {
    const double c = 0.5 * (x.lo + x.hi), half = 0.5 * uy * (axes_px.width - 1);
    x.lo = c - half;
    x.hi = c + half;
  }
}

constexpr int kXPxPerTick = 100, kYPxPerTick = 60;

Ticks MakeYTicks(const PlotOptions& o, const Range& y, int length_px) {
  return o.log_y ? ChooseLogTicks(y.lo, y.hi, length_px, kYPxPerTick)
                 : ChooseLinearTicks(y.lo, y.hi, length_px, kYPxPerTick, /*vertical=*/true);
}

Result<Layout> ComputeLayout(const PlotOptions& o, const Range& data_x, const Range& data_y) {
  const TextBox tick_box = MeasureText("0123456789", kTickFontScale);
  const int tick_text_h = tick_box.size.height + tick_box.baseline;
  const TextBox title_box = MeasureText(o.title, kTitleFontScale);
  const TextBox xlabel_box = MeasureText(o.x_label, kLabelFontScale);
  const TextBox ylabel_box = MeasureText(o.y_label, kLabelFontScale);

  const int top = o.title.empty() ? 2 * kPad
                                  : kPad + title_box.size.height + title_box.baseline + kPad;
  int bottom = kMajorTickLength + 4 + tick_text_h + kPad;
  if (!o.x_label.empty()) bottom += xlabel_box.size.height + xlabel_box.baseline + 4;
  const int right = 2 * kPad + 5;
  const int left_fixed = kPad + (o.y_label.empty() ? 0 : ylabel_box.size.height + ylabel_box.baseline + 4 + kPad) +
                         kMajorTickLength + 6;

  const int axes_h = o.height - top - bottom;
  auto too_small = [&] {
    return Status::InvalidArgument("figure " + std::to_string(o.width) + "x" + std::to_string(o.height) +
                                   " is too small for its title, labels and ticks");
  };
  if (axes_h < kMinAxesSide) return too_small();

  Layout l;
  l.x = data_x;
  l.y = data_y;
  int left = left_fixed;
  // Equal aspect couples the ranges to the axes size, which depends on the
  // width of the y tick labels: iterate to a fixed point (the widest margin wins).
  for (int iteration = 0; iteration < (o.equal_aspect ? 4 : 1); ++iteration) {
    Range y = data_y, x = data_x;
    if (o.equal_aspect && iteration > 0)
      EqualiseAspect(x, y, cv::Size(o.width - left - right, axes_h));
    const Ticks yt = MakeYTicks(o, y, axes_h);
    left = std::max(left, left_fixed + LabelExtent(yt, /*vertical=*/false));
  }
  const int axes_w = o.width - left - right;
  if (axes_w < kMinAxesSide) return too_small();
  l.axes = cv::Rect(left, top, axes_w, axes_h);
  if (o.equal_aspect) EqualiseAspect(l.x, l.y, l.axes.size());
  l.y_ticks = MakeYTicks(o, l.y, axes_h);
  l.x_ticks = ChooseLinearTicks(l.x.lo, l.x.hi, axes_w, kXPxPerTick, /*vertical=*/false);
  return l;
}

// ---- Drawing -----------------------------------------------------------------

class Mapper {
 public:
  explicit Mapper(const Layout& l) : l_(l) {}
  // Pixel coordinates relative to the axes box's top-left corner.
  double Px(double x) const { return Clamp((x - l_.x.lo) / l_.x.span() * (l_.axes.width - 1)); }
  double Py(double y) const { return Clamp((l_.y.hi - y) / l_.y.span() * (l_.axes.height - 1)); }
  // Fixed-point point for drawing with kShift.
  static cv::Point Fixed(double px, double py) {
    return cv::Point(static_cast<int>(std::lround(px * kSubPixel)), static_cast<int>(std::lround(py * kSubPixel)));
  }

 private:
  static double Clamp(double v) { return std::isfinite(v) ? std::clamp(v, -1e5, 1e5) : 0.0; }
  const Layout& l_;
};

void DrawMarker(cv::Mat& img, cv::Point fixed_center, const cv::Scalar& colour) {
  cv::circle(img, fixed_center, static_cast<int>(kMarkerRadius * kSubPixel), colour, cv::FILLED, cv::LINE_AA,
             kShift);
}

void DrawSeries(cv::Mat& area, const Series& s, const cv::Scalar& colour, const PlotOptions& o,
                const Mapper& map) {
  const size_t n = s.x.size();
  auto usable = [&](size_t i) { return !o.log_y || s.y[i] > 0.0; };
  auto ty = [&](double y) { return o.log_y ? std::log10(y) : y; };

  if (!s.y_error.empty()) {
    for (size_t i = 0; i < n; ++i) {
      if (!usable(i) || s.y_error[i] <= 0.0) continue;
      const double px = map.Px(s.x[i]);
      const double top = map.Py(ty(s.y[i] + s.y_error[i]));
      const double low = s.y[i] - s.y_error[i];
      // On a log axis an error bar reaching zero or below runs off the bottom.
      const double bottom = (o.log_y && low <= 0.0) ? area.rows + 10.0 : map.Py(ty(low));
      cv::line(area, Mapper::Fixed(px, top), Mapper::Fixed(px, bottom), colour, 1, cv::LINE_AA, kShift);
      for (double cap_y : {top, bottom})
        cv::line(area, Mapper::Fixed(px - kErrorCapHalfWidth, cap_y), Mapper::Fixed(px + kErrorCapHalfWidth, cap_y),
                 colour, 1, cv::LINE_AA, kShift);
    }
  }
  if (s.line) {
    // Skipped points (non-positive on a log axis) break the line.
    std::vector<cv::Point> run;
    auto flush = [&] {
      if (run.size() >= 2) cv::polylines(area, run, /*isClosed=*/false, colour, kLineThickness, cv::LINE_AA, kShift);
      run.clear();
    };
    for (size_t i = 0; i < n; ++i) {
      if (!usable(i)) {
        flush();
        continue;
      }
      run.push_back(Mapper::Fixed(map.Px(s.x[i]), map.Py(ty(s.y[i]))));
    }
    flush();
  }
  if (s.markers) {
    for (size_t i = 0; i < n; ++i)
      if (usable(i)) DrawMarker(area, Mapper::Fixed(map.Px(s.x[i]), map.Py(ty(s.y[i]))), colour);
  }
}

void DrawAxes(cv::Mat& img, const Layout& l) {
  const Mapper map(l);
  const cv::Rect& a = l.axes;
  const int x1 = a.x + a.width - 1, y1 = a.y + a.height - 1;
  auto ix = [&](double v) { return a.x + static_cast<int>(std::lround(map.Px(v))); };
  auto iy = [&](double v) { return a.y + static_cast<int>(std::lround(map.Py(v))); };

  cv::rectangle(img, cv::Point(a.x, a.y), cv::Point(x1, y1), kBlack, 1, cv::LINE_8);
  const TextBox digit = MeasureText("0", kTickFontScale);
  for (size_t i = 0; i < l.x_ticks.major.size(); ++i) {
    const int x = ix(l.x_ticks.major[i]);
    cv::line(img, cv::Point(x, y1), cv::Point(x, y1 + kMajorTickLength), kBlack, 1, cv::LINE_8);
    PutText(img, l.x_ticks.labels[i], x, y1 + kMajorTickLength + 4 + digit.size.height, 0, kTickFontScale);
  }
  for (size_t i = 0; i < l.y_ticks.major.size(); ++i) {
    const int y = iy(l.y_ticks.major[i]);
    cv::line(img, cv::Point(a.x - kMajorTickLength, y), cv::Point(a.x, y), kBlack, 1, cv::LINE_8);
    PutText(img, l.y_ticks.labels[i], a.x - kMajorTickLength - 5, y + digit.size.height / 2, +1, kTickFontScale);
  }
  for (double v : l.y_ticks.minor) {
    const int y = iy(v);
    cv::line(img, cv::Point(a.x - kMinorTickLength, y), cv::Point(a.x, y), kBlack, 1, cv::LINE_8);
  }
}

void DrawGrid(cv::Mat& img, const Layout& l) {
  const Mapper map(l);
  const cv::Rect& a = l.axes;
  for (double v : l.x_ticks.major) {
    const int x = a.x + static_cast<int>(std::lround(map.Px(v)));
    cv::line(img, cv::Point(x, a.y), cv::Point(x, a.y + a.height - 1), kGrid, 1, cv::LINE_8);
  }
  for (double v : l.y_ticks.major) {
    const int y = a.y + static_cast<int>(std::lround(map.Py(v)));
    cv::line(img, cv::Point(a.x, y), cv::Point(a.x + a.width - 1, y), kGrid, 1, cv::LINE_8);
  }
}

// Pixels in `r` that something other than the background or grid was drawn on.
int InkIn(const cv::Mat& img, const cv::Rect& r) {
  int ink = 0;
  const cv::Vec3b white(255, 255, 255), grid(static_cast<unsigned char>(kGrid[0]),
                                             static_cast<unsigned char>(kGrid[1]),
                                             static_cast<unsigned char>(kGrid[2]));
  for (int y = r.y; y < r.y + r.height; ++y)
    for (int x = r.x; x < r.x + r.width; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      if (p != white && p != grid) ++ink;
    }
  return ink;
}

// Legend box inside the axes: swatch + label per labelled series, in the
// order added. Top-right, or with best_corner the corner hiding the least
// drawn data (ties go to top-right, top-left, bottom-right, bottom-left).
// Like matplotlib's frame (alpha 0.8) it lets covered data show faintly.
void DrawLegend(cv::Mat& img, const Layout& l, const std::vector<Series>& series, bool best_corner) {
  std::vector<size_t> entries;
  int label_w = 0;
  for (size_t i = 0; i < series.size(); ++i) {
    if (series[i].label.empty()) continue;
    entries.push_back(i);
    label_w = std::max(label_w, MeasureText(series[i].label, kTickFontScale).size.width);
  }
  if (entries.empty()) return;
  const TextBox text = MeasureText("Ag", kTickFontScale);
  const int row_h = std::max(text.size.height + text.baseline, 2 * kMarkerRadius + 2) + 6;
  constexpr int kSwatch = 26, kInner = 8, kInset = 8;
  const cv::Rect& a = l.axes;
  const int w = std::min(kInner + kSwatch + 6 + label_w + kInner, a.width - 2);
  const int h = std::min(kInner + static_cast<int>(entries.size()) * row_h - 6 + kInner, a.height - 2);
  const int left = std::max(a.x + 1, a.x + kInset), right = std::max(a.x + 1, a.x + a.width - kInset - w);
  const int top = std::max(a.y + 1, a.y + kInset), bottom = std::max(a.y + 1, a.y + a.height - kInset - h);
  cv::Rect box(right, top, w, h);
  if (best_corner) {
    int least = InkIn(img, box);
    for (const cv::Rect& candidate : {cv::Rect(left, top, w, h), cv::Rect(right, bottom, w, h),
                                      cv::Rect(left, bottom, w, h)}) {
      const int ink = InkIn(img, candidate);
      if (ink < least) {
        least = ink;
        box = candidate;
      }
    }
  }
  cv::Mat frame = img(box);
  frame.convertTo(frame, -1, 0.2, 0.8 * 255.0);
  cv::rectangle(img, box, kLegendBorder, 1, cv::LINE_8);
  for (size_t row = 0; row < entries.size(); ++row) {
    const Series& s = series[entries[row]];
    const cv::Scalar colour = SeriesColour(s.colour >= 0 ? static_cast<size_t>(s.colour) : entries[row]);
    const int top = box.y + kInner + static_cast<int>(row) * row_h;
    const double cy = top + (row_h - 6) / 2.0;
    const double sx0 = box.x + kInner, sx1 = sx0 + kSwatch;
    if (s.line)
      cv::line(img, Mapper::Fixed(sx0, cy), Mapper::Fixed(sx1, cy), colour, kLineThickness, cv::LINE_AA, kShift);
    if (s.markers) DrawMarker(img, Mapper::Fixed(0.5 * (sx0 + sx1), cy), colour);
    if (!s.line && !s.markers) {  // error bars only: a small bar with caps
      const double cx = 0.5 * (sx0 + sx1), half = (row_h - 6) / 2.0;
      cv::line(img, Mapper::Fixed(cx, cy - half), Mapper::Fixed(cx, cy + half), colour, 1, cv::LINE_AA, kShift);
      for (double y : {cy - half, cy + half})
        cv::line(img, Mapper::Fixed(cx - kErrorCapHalfWidth, y), Mapper::Fixed(cx + kErrorCapHalfWidth, y), colour,
                 1, cv::LINE_AA, kShift);
    }
    PutText(img, s.label, static_cast<int>(sx1) + 6,
            static_cast<int>(std::lround(cy)) + text.size.height / 2, -1, kTickFontScale);
  }
}

Result<cv::Mat> RenderFigure(const PlotOptions& o, const AxisRanges& fixed, const std::vector<Series>& series) {
  if (o.width < kMinWidth || o.height < kMinHeight || o.width > kMaxSide || o.height > kMaxSide)
    return Status::InvalidArgument("figure size " + std::to_string(o.width) + "x" + std::to_string(o.height) +
                                   " is outside " + std::to_string(kMinWidth) + "x" + std::to_string(kMinHeight) +
                                   " .. " + std::to_string(kMaxSide) + "x" + std::to_string(kMaxSide));
  if (series.empty()) return Status::FailedPrecondition("nothing to plot: no series were added");

  Range x, y;
  size_t points = 0;
  for (const Series& s : series) {
    for (size_t i = 0; i < s.x.size(); ++i) {
      ++points;
      const double yi = s.y[i];
      if (o.log_y && yi <= 0.0) continue;
      x.Add(s.x[i]);
      y.Add(o.log_y ? std::log10(yi) : yi);
      if (s.y_error.empty()) continue;
      const double hi = yi + s.y_error[i], lo = yi - s.y_error[i];
      if (o.log_y) {
        y.Add(std::log10(hi));
        if (lo > 0.0) y.Add(std::log10(lo));
      } else {
        if (!std::isfinite(hi) || !std::isfinite(lo))
          return Status::InvalidArgument("y data range with error bars is too large to plot");
        y.Add(hi);
        y.Add(lo);
      }
    }
  }
  if (points == 0) return Status::InvalidArgument("nothing to plot: every series is empty");
  if (x.empty() || y.empty()) {
    return Status::InvalidArgument("log_y: no positive y values to plot (all " + std::to_string(points) +
                                   " points are <= 0)");
  }
  NRMC_RETURN_IF_ERROR(PadRange(x, "x", false));
  NRMC_RETURN_IF_ERROR(PadRange(y, o.log_y ? "log10(y)" : "y", o.log_y));
  for (auto [given, range, axis] : {std::tuple{&fixed.x, &x, "x range"}, std::tuple{&fixed.y, &y, "y range"}}) {
    if (!given->has_value()) continue;
    const auto [lo, hi] = **given;
    if (!std::isfinite(lo) || !std::isfinite(hi) || !(lo < hi))
      return Status::InvalidArgument(std::string(axis) + " [" + FormatNumber(lo) + ", " + FormatNumber(hi) +
                                     "] is not a finite range with lo < hi");
    range->lo = lo;
    range->hi = hi;
  }

  NRMC_ASSIGN_OR_RETURN(const Layout layout, ComputeLayout(o, x, y));

  cv::Mat img(o.height, o.width, CV_8UC3, kWhite);
  DrawGrid(img, layout);
  cv::Mat area = img(layout.axes);  // drawing into the view clips to the axes box
  const Mapper map(layout);
  for (size_t i = 0; i < series.size(); ++i)
    DrawSeries(area, series[i], SeriesColour(series[i].colour >= 0 ? static_cast<size_t>(series[i].colour) : i), o, map);
  DrawLegend(img, layout, series, o.legend_best_corner);
  DrawAxes(img, layout);

  // Titles and labels too long for their space shrink, then get cut.
  const cv::Rect& a = layout.axes;
  if (!o.title.empty()) {
    const auto [text, scale] = FitText(o.title, kTitleFontScale, o.width - 2 * kPad);
    const TextBox full = MeasureText(o.title, kTitleFontScale);
    PutText(img, text, a.x + a.width / 2, kPad + full.size.height, 0, scale);
  }
  if (!o.x_label.empty()) {
    const auto [text, scale] = FitText(o.x_label, kLabelFontScale, o.width - 2 * kPad);
    const TextBox full = MeasureText(o.x_label, kLabelFontScale);
    PutText(img, text, a.x + a.width / 2, o.height - kPad - full.baseline, 0, scale);
  }
  if (!o.y_label.empty()) {
    const auto [text, scale] = FitText(o.y_label, kLabelFontScale, a.height);
    const TextBox full = MeasureText(o.y_label, kLabelFontScale);
    const int thickness = full.size.height + full.baseline + 4;  // the rotated label's width
    PutRotatedText(img, text, cv::Point(kPad + thickness / 2, a.y + a.height / 2), scale);
  }
  return img;
}

bool HasPngExtension(const std::string& path) {
  const std::string ext = std::filesystem::path(path).extension().string();
  if (ext.size() != 4) return false;
  std::string lower;
  for (char c : ext) lower.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  return lower == ".png";
}

}  // namespace

Plot::Plot(PlotOptions options) : options_(std::move(options)) {}

Status Plot::Add(Series series) {
  const std::string where =
      "series " + std::to_string(series_.size()) + (series.label.empty() ? "" : " ('" + series.label + "')");
  const size_t n = series.y.size();
  if (series.x.size() != n)
    return Status::InvalidArgument(where + ": x has " + std::to_string(series.x.size()) + " values but y has " +
                                   std::to_string(n));
  if (!series.y_error.empty() && series.y_error.size() != n)
    return Status::InvalidArgument(where + ": y_error has " + std::to_string(series.y_error.size()) +
                                   " values but y has " + std::to_string(n) + " (must be empty or the same length)");
  for (size_t i = 0; i < n; ++i) {
    const std::string point = where + ": point " + std::to_string(i);
    if (!std::isfinite(series.x[i]))
      return Status::InvalidArgument(point + " has non-finite x (" + FormatNumber(series.x[i]) + ")");
    if (!std::isfinite(series.y[i]))
      return Status::InvalidArgument(point + " has non-finite y (" + FormatNumber(series.y[i]) + ")");
    if (!series.y_error.empty()) {
      const double e = series.y_error[i];
      if (!std::isfinite(e))
        return Status::InvalidArgument(point + " has non-finite y_error (" + FormatNumber(e) + ")");
      if (e < 0.0)
        return Status::InvalidArgument(point + " has negative y_error (" + FormatNumber(e) +
                                       "); error bars are half-widths >= 0");
    }
  }
  series_.push_back(std::move(series));
  return Status::Ok();
}

Result<cv::Mat> Plot::Render() const {
  try {
    return RenderFigure(options_, ranges_, series_);
  } catch (const cv::Exception& e) {
    return Status::Internal(std::string("OpenCV failed while drawing the plot: ") + e.what());
  } catch (const std::exception& e) {
    return Status::Internal(std::string("drawing the plot failed: ") + e.what());
  }
}

Status Plot::WritePng(const std::string& path) const {
  if (path.empty()) return Status::InvalidArgument("WritePng: empty path");
  if (!HasPngExtension(path))
    return Status::InvalidArgument("WritePng: '" + path + "' does not end in .png");
  NRMC_ASSIGN_OR_RETURN(const cv::Mat img, Render());

  std::error_code ec;
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  if (!parent.empty() && !std::filesystem::is_directory(parent, ec))
    return Status::Io("cannot write '" + path + "': directory '" + parent.string() + "' does not exist");
  bool written = false;
  std::string detail;
  try {
    written = cv::imwrite(path, img, {cv::IMWRITE_PNG_COMPRESSION, 9});  // figures are committed: keep them small
  } catch (const cv::Exception& e) {
    detail = std::string(": ") + e.what();
  } catch (const std::exception& e) {
    detail = std::string(": ") + e.what();
  }
  if (!written) return Status::Io("cannot write PNG '" + path + "'" + (detail.empty() ? " (not writable?)" : detail));
  return Status::Ok();
}

}  // namespace nrmc
