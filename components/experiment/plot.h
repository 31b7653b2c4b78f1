// Line plots drawn with OpenCV and written as PNG: the experiment reports'
// figures (error against horizon, against noise, rho against delay, the
// manifold's coefficients against phase, a 3-D curve projected to 2-D).
//
// Axes with tick labels, axis labels, a title, a legend, optional error bars
// and log-scaled y. White background, black axes box, light grey grid at
// "nice" (1/2/5 x 10^n) ticks, series coloured in order from matplotlib's
// tab10 palette (series i gets colour i mod 10). Data ranges include the error
// bars and get 5 % padding; an all-equal range gets +-10 % (+-1 around zero).
// Deterministic output for the same input. Never throws. Not thread-safe
// per Plot object.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "core/status.h"

namespace nrmc {

struct Series {
  std::string label;               // legend entry ("" = not in the legend)
  std::vector<double> x, y;        // same length
  std::vector<double> y_error;     // empty, or same length: symmetric error bars (e.g. +- sd), >= 0
  bool markers = true;             // draw a marker at each point
  bool line = true;                // join the points
  int colour = -1;                 // palette index (tab10); -1: the series' position
};

struct PlotOptions {
  int width = 800, height = 500;   // pixels; 160x120 .. 16384x16384
  std::string title, x_label, y_label;
  bool log_y = false;              // log10 y axis, decade ticks labelled 1e-3 etc. Non-positive
                                   // values are skipped (they break the line); error bars
                                   // reaching <= 0 run off the bottom of the axes.
  bool equal_aspect = false;       // same scale on both axes (for curves in a plane): the
                                   // shorter range is expanded; with log_y, in log10 units
  bool legend_best_corner = true; // false: legend top-right in the axes; true: the corner
                                   // hiding the least data (top-right wins ties)
};

// Fixed axis ranges {lo, hi} (axis space: log10(y) with log_y), used as given,
// without padding; what lies outside is clipped (a strip chart's moving window,
// one scale across frames). Render fails unless lo < hi, both finite.
struct AxisRanges {
  std::optional<std::pair<double, double>> x, y;
};

class Plot {
 public:
  explicit Plot(PlotOptions options);
  // Adds a series (an empty one is allowed and draws nothing). Errors
  // (InvalidArgument, naming the series and point index): x/y size mismatch,
  // error-bar size mismatch, non-finite values, negative error bars. A
  // rejected series is not added.
  Status Add(Series series);
  // Axes fixed to these ranges instead of the data's (padded) ones.
  void SetRanges(AxisRanges ranges) { ranges_ = std::move(ranges); }
  // Draws the figure as CV_8UC3 (BGR), width x height. Errors: no series
  // (FailedPrecondition); no points, no positive y with log_y, a size outside
  // the limits or too small for the labels (InvalidArgument).
  Result<cv::Mat> Render() const;
  // Renders and writes a PNG (cv::imwrite). Errors: as Render; a path not
  // ending in .png (InvalidArgument); the file cannot be written, e.g. its
  // directory is missing (Io, naming the path).
  Status WritePng(const std::string& path) const;

 private:
  PlotOptions options_;
  AxisRanges ranges_;
  std::vector<Series> series_;
};

}  // namespace nrmc
