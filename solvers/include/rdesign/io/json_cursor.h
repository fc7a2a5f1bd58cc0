// Reading and validating JSON requests with the JSON path of every offending value.
//
// A JsonCursor is a view of one value at one path. All cursors made from one root share an
// error sink that keeps the *first* error only: once it is set, every read returns a neutral
// value (0, "", empty) and records nothing, so parsers read straight through without checking
// after each field, and the caller gets exactly one clear message:
//
//   JsonCursor root = JsonCursor::Root(request);
//   JsonCursor leg = root.Member("plant").Member("legs").Element(0);
//   double r = leg.Member("R").AsNumber(NumberRule::Positive());
//   leg.ExpectOnlyKeys({"KT", "L", "R", ...});
//   RDESIGN_RETURN_IF_ERROR(root.status());
//
// Parsed values must not be used for computation before status() is checked.
#pragma once

#include <cstdint>
#include <initializer_list>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "rdesign/core/frequency.h"
#include "rdesign/core/status.h"

namespace rdesign::io {

// Bounds on a number; every number must be finite in any case (NaN and +-inf are rejected).
struct NumberRule {
  std::optional<double> greater_than;
  std::optional<double> at_least;
  std::optional<double> less_than;
  std::optional<double> at_most;
  bool nonzero = false;

  static NumberRule Any() { return {}; }
  static NumberRule Positive() {
    NumberRule rule;
    rule.greater_than = 0.0;
    return rule;
  }
  static NumberRule NonNegative() {
    NumberRule rule;
    rule.at_least = 0.0;
    return rule;
  }
  static NumberRule NonZero() {
    NumberRule rule;
    rule.nonzero = true;
    return rule;
  }
  static NumberRule Between(double lo, double hi) {
    NumberRule rule;
    rule.at_least = lo;
    rule.at_most = hi;
    return rule;
  }
  static NumberRule Fraction() { return Between(0.0, 1.0); }
};

class JsonCursor {
 public:
  // The root of a request ("$"). `document` must outlive every cursor made from it.
  static JsonCursor Root(const nlohmann::json& document);

  const std::string& path() const { return path_; }
  bool ok() const;
  Status status() const;
  // True when this cursor points at a value (not missing, no error so far).
  bool valid() const { return value_ != nullptr && ok(); }
  const nlohmann::json* raw() const { return value_; }

  bool IsObject() const { return valid() && value_->is_object(); }
  bool IsArray() const { return valid() && value_->is_array(); }
  bool IsString() const { return valid() && value_->is_string(); }
  bool IsNumber() const { return valid() && value_->is_number(); }
  bool Has(std::string_view key) const;

  // A required object member; records "missing required key" when absent.
  JsonCursor Member(std::string_view key) const;
  // An optional object member; nullopt when absent (or after an error).
  std::optional<JsonCursor> OptionalMember(std::string_view key) const;
  // Array element; the array must have been sized with Size()/ExpectSize().
  JsonCursor Element(size_t index) const;
  // Array size (records an error if this is not an array).
  size_t Size() const;
  // Records an error unless this is an array of `min_size` to `max_size` elements.
  size_t ExpectArraySize(size_t min_size, size_t max_size = SIZE_MAX) const;

  double AsNumber(const NumberRule& rule = NumberRule::Any()) const;
  // An integer in [min, max]; 3.0 is accepted, 3.5 is not.
  int64_t AsInteger(int64_t min, int64_t max) const;
  bool AsBool() const;
  std::string AsString() const;
  // A string that must be one of `allowed`; the message lists them.
  std::string AsEnum(std::initializer_list<std::string_view> allowed) const;
  // A 1-D array of numbers, each checked with `rule` (paths name the element).
  std::vector<double> AsNumberArray(const NumberRule& rule, size_t min_size = 0,
                                    size_t max_size = SIZE_MAX) const;
  std::vector<std::string> AsStringArray(size_t min_size = 0, size_t max_size = SIZE_MAX) const;

  // Records "unknown key" for the first member not in `allowed` (typos must not be ignored).
  void ExpectOnlyKeys(std::initializer_list<std::string_view> allowed) const;
  void ExpectOnlyKeys(const std::vector<std::string>& allowed) const;

  // Records an INVALID_ARGUMENT at this path (first error wins).
  void Fail(std::string message) const;
  // Records an error at this path with another code (INFEASIBLE, ...).
  void FailWithCode(StatusCode code, std::string message) const;
  // Records `message` at this path unless `condition`; returns `condition` (or false after an
  // earlier error).
  bool Require(bool condition, std::string message) const;

  std::string ChildPath(std::string_view key) const;
  std::string ElementPath(size_t index) const;

 private:
  struct Sink;
  JsonCursor(const nlohmann::json* value, std::string path, std::shared_ptr<Sink> sink)
      : value_(value), path_(std::move(path)), sink_(std::move(sink)) {}
  bool CheckType(bool condition, std::string_view expected) const;

  const nlohmann::json* value_;
  std::string path_;
  std::shared_ptr<Sink> sink_;
};

// Formats a number for messages: shortest round-trip form.
std::string FormatNumber(double value);

// The check JsonCursor::AsNumber applies, for a number that comes from elsewhere (a command-line
// option, with its flag as `field_path`): OK when `value` is finite and obeys `rule`, else
// INVALID_ARGUMENT at `field_path` with AsNumber's message ("must be >= 0 (got -1)").
Status CheckNumber(std::string field_path, double value, const NumberRule& rule);

// The shared `frequencies_rad_s` form: an explicit strictly increasing array of positive
// numbers, or {"min", "max", "count", "spacing": "log"|"linear"}.
std::vector<double> ReadFrequencyGrid(const JsonCursor& cursor, size_t min_count = 2);

// The `frd/1` form (issue 2): {"format": "frd/1", "inputs", "outputs", "frequencies_rad_s",
// "experiments": [{"id", "amplitude"?, "re": [n][outputs][inputs], "im": [...]}]}.
FrequencyResponseData ReadFrd(const JsonCursor& cursor);
nlohmann::json WriteFrd(const FrequencyResponseData& data);

// Parses text as JSON; a syntax error becomes INVALID_ARGUMENT with the byte offset.
StatusOr<nlohmann::json> ParseJsonText(std::string_view text, std::string_view source_name);
// Reads and parses a file (UNAVAILABLE-free: a missing file is INVALID_ARGUMENT naming it).
StatusOr<nlohmann::json> ReadJsonFile(const std::string& path);

// The JSON path of an RFC 6901 pointer: "$.plant.legs[0].R" for "/plant/legs/0/R" ("$" for "").
std::string JsonPointerToPath(const std::string& pointer);

}  // namespace rdesign::io
