#include "rdesign/core/status.h"

#include <array>

namespace rdesign {
namespace {
constexpr std::array<std::string_view, 9> kNames = {
    "OK",       "INVALID_ARGUMENT",   "INFEASIBLE", "DEADLINE_EXCEEDED", "CANCELLED",
    "RESOURCE_EXHAUSTED", "INTERNAL", "UNAVAILABLE", "SHUTTING_DOWN"};
}  // namespace

std::string_view StatusCodeName(StatusCode code) {
  const auto index = static_cast<size_t>(code);
  return index < kNames.size() ? kNames[index] : std::string_view("UNKNOWN");
}

std::optional<StatusCode> StatusCodeFromName(std::string_view name) {
  for (size_t i = 0; i < kNames.size(); ++i) {
    if (kNames[i] == name) return static_cast<StatusCode>(i);
  }
  return std::nullopt;
}

std::string Status::ToString() const {
  std::string text(StatusCodeName(code_));
  if (ok()) return text;
  text += ": ";
  if (!field_path_.empty()) {
    text += field_path_;
    text += ": ";
  }
  text += message_;
  return text;
}

Status Status::WithContext(std::string_view context) const {
  if (ok()) return *this;
  return Status(code_, std::string(context) + ": " + message_, field_path_);
}

}  // namespace rdesign
