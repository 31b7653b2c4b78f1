#include "experiment/table.h"

#include <cmath>
#include <cstdio>
#include <fstream>

namespace nrmc {

MeanSd Summarize(const std::vector<double>& values) {
  MeanSd s;
  double sum = 0, sum2 = 0;
  for (double v : values) {
    if (!std::isfinite(v)) {
      ++s.failed;
      continue;
    }
    sum += v;
    ++s.n;
  }
  if (s.n == 0) return s;
  s.mean = sum / s.n;
  for (double v : values)
    if (std::isfinite(v)) sum2 += (v - s.mean) * (v - s.mean);
  s.sd = s.n > 1 ? std::sqrt(sum2 / (s.n - 1)) : 0.0;
  return s;
}

std::string FormatNumber(double v, int digits) {
  if (!std::isfinite(v)) return "n/a";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  return buf;
}

std::string FormatMeanSd(const MeanSd& s, int digits) {
  if (s.n == 0) return "n/a" + (s.failed ? " (" + std::to_string(s.failed) + " failed)" : std::string());
  std::string out = FormatNumber(s.mean, digits) + " ± " + FormatNumber(s.sd, digits);
  if (s.failed) out += " (" + std::to_string(s.failed) + " failed)";
  return out;
}

std::string FormatRho(double rho) {
  if (!std::isfinite(rho) || rho <= 0) return "n/a";
  return FormatNumber(rho, 4) + " (" + FormatNumber(20 * std::log10(rho), 1) + " dB)";
}

std::string FormatDb(const std::vector<double>& rhos) {
  std::vector<double> db;
  for (double r : rhos) db.push_back(std::isfinite(r) && r > 0 ? 20 * std::log10(r) : std::nan(""));
  return FormatMeanSd(Summarize(db), 1) + " dB";
}

Table::Table(std::string title, std::vector<std::string> columns)
    : title_(std::move(title)), columns_(std::move(columns)) {}

Status Table::AddRow(std::vector<std::string> cells) {
  if (cells.size() != columns_.size())
    return Status::InvalidArgument("table '" + title_ + "': row has " + std::to_string(cells.size()) +
                                   " cells, expected " + std::to_string(columns_.size()));
  rows_.push_back(std::move(cells));
  return Status::Ok();
}

std::string Table::ToMarkdown() const {
  auto line = [](const std::vector<std::string>& cells) {
    std::string s = "|";
    for (const auto& c : cells) s += " " + c + " |";
    return s + "\n";
  };
  std::string md = line(columns_);
  md += "|";
  for (size_t i = 0; i < columns_.size(); ++i) md += " --- |";
  md += "\n";
  for (const auto& r : rows_) md += line(r);
  return md;
}

Status WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  out.close();
  if (!out) return Status::Io("cannot write " + path);
  return Status::Ok();
}

}  // namespace nrmc
