// Status and StatusOr<T>: the error values that cross module and service boundaries.
//
// Modelled on absl::Status, with one addition: `field_path`, the JSON path of the input value
// that caused an INVALID_ARGUMENT (e.g. "$.plant.legs[0].R"), so every surface (CLI, service
// reply) can name the offending field. Asserts are kept for broken invariants only.
#pragma once

#include <cassert>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>

namespace rdesign {

// The codes map one to one onto the service reply's status code (idl/ keeps the same numbers).
enum class StatusCode : int {
  kOk = 0,
  kInvalidArgument = 1,    // the request is malformed or out of the documented domain
  kInfeasible = 2,         // well-formed, but no design satisfies the stated conditions
  kDeadlineExceeded = 3,   // the per-request deadline passed before a result was found
  kCancelled = 4,          // the caller cancelled
  kResourceExhausted = 5,  // queue full or similar: retry later
  kInternal = 6,           // a bug or a numerical failure that should not happen
  kUnavailable = 7,        // a dependency (service, plotting tool) is not reachable
  kShuttingDown = 8,       // the service is stopping and rejected the request
};

std::string_view StatusCodeName(StatusCode code);
// Inverse of StatusCodeName; nullopt for an unknown name.
std::optional<StatusCode> StatusCodeFromName(std::string_view name);

class [[nodiscard]] Status {
 public:
  Status() = default;  // OK
  Status(StatusCode code, std::string message, std::string field_path = {})
      : code_(code), message_(std::move(message)), field_path_(std::move(field_path)) {}

  static Status Ok() { return Status(); }

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  const std::string& field_path() const { return field_path_; }

  // "INVALID_ARGUMENT: $.plant.legs[0].R: must be > 0 (got -1)".
  std::string ToString() const;

  // Returns a copy with `context` prepended to the message ("while fitting W_c: ...").
  Status WithContext(std::string_view context) const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
  std::string field_path_;
};

inline Status InvalidArgument(std::string field_path, std::string message) {
  return Status(StatusCode::kInvalidArgument, std::move(message), std::move(field_path));
}
inline Status Infeasible(std::string message) {
  return Status(StatusCode::kInfeasible, std::move(message));
}
inline Status InternalError(std::string message) {
  return Status(StatusCode::kInternal, std::move(message));
}
inline Status Cancelled(std::string message) {
  return Status(StatusCode::kCancelled, std::move(message));
}
inline Status DeadlineExceeded(std::string message) {
  return Status(StatusCode::kDeadlineExceeded, std::move(message));
}
inline Status Unavailable(std::string message) {
  return Status(StatusCode::kUnavailable, std::move(message));
}

// Holds either a value or a non-OK Status.
template <typename T>
class [[nodiscard]] StatusOr {
 public:
  StatusOr(T value) : data_(std::move(value)) {}  // NOLINT: implicit like absl::StatusOr
  StatusOr(Status status) : data_(std::move(status)) {  // NOLINT
    assert(!std::get<Status>(data_).ok() && "StatusOr built from an OK status has no value");
  }

  bool ok() const { return std::holds_alternative<T>(data_); }
  Status status() const { return ok() ? Status() : std::get<Status>(data_); }

  const T& value() const& {
    assert(ok());
    return std::get<T>(data_);
  }
  T& value() & {
    assert(ok());
    return std::get<T>(data_);
  }
  T&& value() && {
    assert(ok());
    return std::get<T>(std::move(data_));
  }
  const T& operator*() const& { return value(); }
  T& operator*() & { return value(); }
  const T* operator->() const { return &value(); }
  T* operator->() { return &value(); }

 private:
  std::variant<T, Status> data_;
};

}  // namespace rdesign

#define RDESIGN_STATUS_CONCAT_INNER(a, b) a##b
#define RDESIGN_STATUS_CONCAT(a, b) RDESIGN_STATUS_CONCAT_INNER(a, b)

// Returns from the enclosing function if `expr` (a Status) is not OK.
#define RDESIGN_RETURN_IF_ERROR(expr)                 \
  do {                                                \
    ::rdesign::Status rdesign_status_ = (expr);       \
    if (!rdesign_status_.ok()) return rdesign_status_; \
  } while (false)

// `lhs = value of expr` (a StatusOr), or returns its Status.
#define RDESIGN_ASSIGN_OR_RETURN(lhs, expr) \
  RDESIGN_ASSIGN_OR_RETURN_IMPL(RDESIGN_STATUS_CONCAT(rdesign_statusor_, __LINE__), lhs, expr)
#define RDESIGN_ASSIGN_OR_RETURN_IMPL(tmp, lhs, expr) \
  auto tmp = (expr);                                  \
  if (!tmp.ok()) return tmp.status();                 \
  lhs = std::move(tmp).value()
