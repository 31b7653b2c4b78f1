// Flag values of nrmc-record and nrmc-replay: numbers and topic names, each
// rejected with the flag and the reason (usage errors, exit 2).
#pragma once

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "core/status.h"
#include "runtime/participant.h"
#include "runtime/raw_topic.h"

namespace nrmc::recorder::cli {

// Seconds > 0 (>= 0 with allow_zero).
inline Result<double> Seconds(const std::string& flag, const std::string& v, bool allow_zero = false) {
  char* end = nullptr;
  errno = 0;
  const double d = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || errno != 0 || !std::isfinite(d) || d < 0 || (d == 0 && !allow_zero))
    return Status::InvalidArgument(flag + " " + v + ": not a number of seconds " + (allow_zero ? ">= 0" : "> 0"));
  return d;
}

inline Result<uint32_t> Domain(const std::string& v) {
  char* end = nullptr;
  errno = 0;
  const long d = std::strtol(v.c_str(), &end, 10);
  if (v.empty() || *end != '\0' || errno != 0 || d < 0 || d > static_cast<long>(runtime::kMaxDomainId))
    return Status::InvalidArgument("--domain " + v + ": not an integer in [0, " + std::to_string(runtime::kMaxDomainId) +
                                   "]");
  return static_cast<uint32_t>(d);
}

// All topic names, for error messages.
inline std::string TopicList() {
  std::string all;
  for (const runtime::TopicInfo& t : runtime::KnownTopics()) all += std::string(all.empty() ? "" : ", ") + t.name;
  return all;
}

inline Status KnownTopic(const std::string& flag, const std::string& name) {
  if (runtime::FindTopic(name) == nullptr)
    return Status::InvalidArgument(flag + " " + name + ": not a topic of the graph (known: " + TopicList() + ")");
  return Status::Ok();
}

// The value after flag args[*i] (advancing *i). Error: the flag is last.
inline Result<std::string> Value(const std::vector<std::string>& args, size_t* i) {
  if (*i + 1 >= args.size()) return Status::InvalidArgument(args[*i] + " needs a value");
  return args[++*i];
}

// Adds topic `name` (given with `flag`) to `list` once. Error: not a topic of the graph.
inline Status AddTopic(const std::string& flag, const std::string& name, std::vector<std::string>* list) {
  NRMC_RETURN_IF_ERROR(KnownTopic(flag, name));
  if (std::find(list->begin(), list->end(), name) == list->end()) list->push_back(name);
  return Status::Ok();
}

// DDS Security for this process's participants when `dir` is given (--security DIR):
// the credentials of `identity` in it, checked (runtime::UseSecurity). Error: the bad file.
inline Status Security(const std::string& dir, const std::string& identity) {
  return dir.empty() ? Status::Ok() : runtime::UseSecurity(dir, identity);
}

}  // namespace nrmc::recorder::cli
