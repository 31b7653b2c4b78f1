// A minimal JSON object writer for run summaries (numbers, strings, arrays of
// numbers, nested objects). Non-finite numbers are written as null, so the
// output is always valid JSON. Not thread-safe.
#pragma once

#include <string>
#include <vector>

namespace nrmc {

class JsonObject {
 public:
  JsonObject& Add(const std::string& key, double value);
  JsonObject& Add(const std::string& key, int value);
  JsonObject& Add(const std::string& key, const std::string& value);
  JsonObject& Add(const std::string& key, const char* value) { return Add(key, std::string(value)); }
  JsonObject& Add(const std::string& key, const std::vector<double>& values);
  JsonObject& Add(const std::string& key, const JsonObject& object);
  // The object as text, indented by `indent` spaces per level.
  std::string ToString(int indent = 2) const;

 private:
  struct Entry {
    std::string key;
    std::string raw;            // scalar or array, already serialised
    std::vector<Entry> object;  // nested object when is_object
    bool is_object = false;
  };
  static void Write(const std::vector<Entry>& entries, int indent, int level, std::string* out);
  std::vector<Entry> entries_;
};

// Escapes a string for a JSON string literal (without the quotes).
std::string JsonEscape(const std::string& s);

}  // namespace nrmc
