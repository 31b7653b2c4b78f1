#include "core/json.h"

#include <cmath>
#include <cstdio>

namespace nrmc {
namespace {
std::string Number(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.10g", v);
  return buf;
}
}  // namespace

std::string JsonEscape(const std::string& s) {
  std::string out;
  for (const char ch : s) {
    const unsigned char c = static_cast<unsigned char>(ch);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += ch;
    } else if (c < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\u%04x", c);
      out += buf;
    } else {
      out += ch;
    }
  }
  return out;
}

JsonObject& JsonObject::Add(const std::string& key, double value) {
  entries_.push_back({key, Number(value), {}, false});
  return *this;
}
JsonObject& JsonObject::Add(const std::string& key, int value) {
  entries_.push_back({key, std::to_string(value), {}, false});
  return *this;
}
JsonObject& JsonObject::Add(const std::string& key, const std::string& value) {
  entries_.push_back({key, "\"" + JsonEscape(value) + "\"", {}, false});
  return *this;
}
JsonObject& JsonObject::Add(const std::string& key, const std::vector<double>& values) {
  std::string raw = "[";
  for (size_t i = 0; i < values.size(); ++i) raw += (i ? ", " : "") + Number(values[i]);
  entries_.push_back({key, raw + "]", {}, false});
  return *this;
}
JsonObject& JsonObject::Add(const std::string& key, const JsonObject& object) {
  entries_.push_back({key, "", object.entries_, true});
  return *this;
}

void JsonObject::Write(const std::vector<Entry>& entries, int indent, int level, std::string* out) {
  const std::string pad(static_cast<size_t>(indent * (level + 1)), ' ');
  *out += "{\n";
  for (size_t i = 0; i < entries.size(); ++i) {
    *out += pad + "\"" + JsonEscape(entries[i].key) + "\": ";
    if (entries[i].is_object) {
      Write(entries[i].object, indent, level + 1, out);
    } else {
      *out += entries[i].raw;
    }
    *out += i + 1 < entries.size() ? ",\n" : "\n";
  }
  *out += std::string(static_cast<size_t>(indent * level), ' ') + "}";
}

std::string JsonObject::ToString(int indent) const {
  std::string out;
  Write(entries_, indent, 0, &out);
  return out;
}

}  // namespace nrmc
