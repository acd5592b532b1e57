#pragma once
// Status and Expected<T>: how every library function in Stevedore reports bad input.
// Libraries never print, throw across a layer boundary or exit; they return one of these and
// the edge (CLI, gRPC, Modbus) maps the code to its own vocabulary.

#include <cassert>
#include <string>
#include <utility>
#include <variant>

namespace stevedore {

enum class StatusCode {
  kOk = 0,
  kInvalidArgument,     ///< the caller's input is malformed (bad file, bad parameter)
  kNotFound,            ///< a named file, method or field does not exist
  kFailedPrecondition,  ///< input is well formed but unusable here (e.g. no colour for a colour
                        ///< method)
  kOutOfRange,          ///< a value is outside its documented range
  kDataLoss,            ///< truncated or corrupted data
  kResourceExhausted,   ///< a size limit was hit
  kUnavailable,         ///< a device or peer cannot be reached
  kDeadlineExceeded,    ///< a timeout
  kCancelled,
  kInternal,  ///< a bug: an invariant failed
};

const char* StatusCodeName(StatusCode code);

class [[nodiscard]] Status {
 public:
  Status() = default;  ///< OK
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}

  static Status Ok() { return {}; }
  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  /// "INVALID_ARGUMENT: scan.ply: header says 10 vertices, file ends after 7"
  std::string ToString() const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

inline Status InvalidArgument(std::string m) {
  return {StatusCode::kInvalidArgument, std::move(m)};
}
inline Status NotFound(std::string m) { return {StatusCode::kNotFound, std::move(m)}; }
inline Status FailedPrecondition(std::string m) {
  return {StatusCode::kFailedPrecondition, std::move(m)};
}
inline Status OutOfRange(std::string m) { return {StatusCode::kOutOfRange, std::move(m)}; }
inline Status DataLoss(std::string m) { return {StatusCode::kDataLoss, std::move(m)}; }
inline Status ResourceExhausted(std::string m) {
  return {StatusCode::kResourceExhausted, std::move(m)};
}
inline Status Internal(std::string m) { return {StatusCode::kInternal, std::move(m)}; }

/// A value or a non-OK Status (C++23 std::expected is not in GCC 12).
template <typename T>
class [[nodiscard]] Expected {
 public:
  Expected(T value) : v_(std::move(value)) {}        // NOLINT: implicit by design
  Expected(Status status) : v_(std::move(status)) {  // NOLINT: implicit by design
    assert(!std::get<Status>(v_).ok() && "Expected built from an OK status carries no value");
  }
  bool ok() const { return std::holds_alternative<T>(v_); }
  explicit operator bool() const { return ok(); }
  const Status& status() const {
    static const Status kOkStatus;
    return ok() ? kOkStatus : std::get<Status>(v_);
  }
  T& value() & {
    assert(ok());
    return std::get<T>(v_);
  }
  const T& value() const& {
    assert(ok());
    return std::get<T>(v_);
  }
  T&& value() && {
    assert(ok());
    return std::get<T>(std::move(v_));
  }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }

 private:
  std::variant<T, Status> v_;
};

/// A stage's Result (a struct with a `status` member) holding only the error `s`: how a stage
/// that returns its Result by value reports bad input before it does any work.
template <typename Result>
Result Failed(Status s) {
  Result r;
  r.status = std::move(s);
  return r;
}

}  // namespace stevedore
