// Result tables for experiment reports: one table renders as markdown (for
// the report and the README) and as CSV (for further analysis), plus the
// mean +- sd statistics over seeds that fill them. Not thread-safe.
#pragma once

#include <string>
#include <vector>

#include "core/status.h"

namespace nrmc {

// Mean and sample standard deviation of the finite values; `failed` counts
// the non-finite ones (runs that failed).
struct MeanSd {
  double mean = 0, sd = 0;
  int n = 0, failed = 0;
};
MeanSd Summarize(const std::vector<double>& values);

// "1.23 ± 0.04" with `digits` decimals; "n/a" when nothing finite; notes failures.
std::string FormatMeanSd(const MeanSd& s, int digits);
// A ratio rho as "0.0174 (−35.2 dB)".
std::string FormatRho(double rho);
// "12.3 ± 1.0 dB" of 20 log10 of each value.
std::string FormatDb(const std::vector<double>& rhos);
std::string FormatNumber(double v, int digits);

class Table {
 public:
  Table(std::string title, std::vector<std::string> columns);
  // Errors: a row with the wrong number of cells.
  Status AddRow(std::vector<std::string> cells);
  std::string ToMarkdown() const;
  const std::string& title() const { return title_; }

 private:
  std::string title_;
  std::vector<std::string> columns_;
  std::vector<std::vector<std::string>> rows_;
};

// Writes text to a file. Errors: the file cannot be written (names the path).
Status WriteText(const std::string& path, const std::string& text);

}  // namespace nrmc
