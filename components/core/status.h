// Status and Result<T>: recoverable errors as values that carry their reason.
//
// Every fallible core function returns Status or Result<T>; the message names
// what was wrong and where (LevelDB's Status, std::expected's shape). Neither
// type throws. Thread-compatible: distinct objects may be used concurrently.
#pragma once

#include <cassert>
#include <optional>
#include <string>
#include <utility>

namespace nrmc {

enum class Code { kOk = 0, kInvalidArgument, kFailedPrecondition, kNotFound, kInternal, kIo };

class [[nodiscard]] Status {
 public:
  Status() = default;
  static Status Ok() { return {}; }
  static Status InvalidArgument(std::string m) { return {Code::kInvalidArgument, std::move(m)}; }
  static Status FailedPrecondition(std::string m) { return {Code::kFailedPrecondition, std::move(m)}; }
  static Status NotFound(std::string m) { return {Code::kNotFound, std::move(m)}; }
  static Status Internal(std::string m) { return {Code::kInternal, std::move(m)}; }
  static Status Io(std::string m) { return {Code::kIo, std::move(m)}; }

  bool ok() const { return code_ == Code::kOk; }
  Code code() const { return code_; }
  const std::string& message() const { return message_; }
  // Returns a copy whose message is "context: message" (for adding where).
  Status WithContext(const std::string& context) const {
    return ok() ? *this : Status(code_, context + ": " + message_);
  }
  std::string ToString() const;

 private:
  Status(Code c, std::string m) : code_(c), message_(std::move(m)) {}
  Code code_ = Code::kOk;
  std::string message_;
};

// A value or the Status explaining why there is none.
template <typename T>
class [[nodiscard]] Result {
 public:
  using value_type = T;
  Result(T value) : value_(std::move(value)) {}                  // NOLINT: implicit by design
  // An OK status carries no value: it becomes an error in every build type
  // (not an assert that release builds skip).
  Result(Status status) : status_(std::move(status)) {  // NOLINT: implicit by design
    if (status_.ok()) status_ = Status::Internal("a Result was built from an OK status (no value)");
  }
  bool ok() const { return value_.has_value(); }
  const Status& status() const { return status_; }
  T& value() & { assert(ok()); return *value_; }
  const T& value() const& { assert(ok()); return *value_; }
  T&& value() && { assert(ok()); return std::move(*value_); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

 private:
  std::optional<T> value_;
  Status status_;
};

inline std::string Status::ToString() const {
  switch (code_) {
    case Code::kOk: return "OK";
    case Code::kInvalidArgument: return "invalid argument: " + message_;
    case Code::kFailedPrecondition: return "failed precondition: " + message_;
    case Code::kNotFound: return "not found: " + message_;
    case Code::kInternal: return "internal: " + message_;
    case Code::kIo: return "io: " + message_;
  }
  return message_;
}

}  // namespace nrmc

// Propagates a non-OK Status from the enclosing function.
#define NRMC_RETURN_IF_ERROR(expr)            \
  do {                                        \
    ::nrmc::Status _nrmc_st = (expr);         \
    if (!_nrmc_st.ok()) return _nrmc_st;      \
  } while (0)

#define NRMC_CONCAT_INNER(a, b) a##b
#define NRMC_CONCAT(a, b) NRMC_CONCAT_INNER(a, b)
// Declares `lhs` from a Result's value or returns its Status.
#define NRMC_ASSIGN_OR_RETURN(lhs, expr) \
  NRMC_ASSIGN_OR_RETURN_IMPL(NRMC_CONCAT(_nrmc_r, __LINE__), lhs, expr)
#define NRMC_ASSIGN_OR_RETURN_IMPL(tmp, lhs, expr) \
  auto tmp = (expr);                               \
  if (!tmp.ok()) return tmp.status();              \
  lhs = std::move(tmp).value()
