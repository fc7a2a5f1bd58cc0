#include "rdesign/io/json_cursor.h"

#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

namespace rdesign::io {

struct JsonCursor::Sink {
  Status first_error;
  void Record(Status status) {
    if (first_error.ok()) first_error = std::move(status);
  }
};

namespace {
std::string TypeName(const nlohmann::json& value) {
  if (value.is_number()) return "number";
  return value.type_name();
}

// JSON path member syntax: `.key` for identifiers, `["key"]` otherwise.
bool IsIdentifier(std::string_view key) {
  if (key.empty()) return false;
  for (char c : key) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_')) return false;
  }
  return !std::isdigit(static_cast<unsigned char>(key.front()));
}
}  // namespace

std::string FormatNumber(double value) {
  if (std::isnan(value)) return "NaN";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  char buffer[64];
  auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  return std::string(buffer, result.ptr);
}

JsonCursor JsonCursor::Root(const nlohmann::json& document) {
  return JsonCursor(&document, "$", std::make_shared<Sink>());
}

bool JsonCursor::ok() const { return sink_->first_error.ok(); }
Status JsonCursor::status() const { return sink_->first_error; }

std::string JsonCursor::ChildPath(std::string_view key) const {
  if (IsIdentifier(key)) return path_ + "." + std::string(key);
  return path_ + "[\"" + std::string(key) + "\"]";
}

std::string JsonCursor::ElementPath(size_t index) const {
  return path_ + "[" + std::to_string(index) + "]";
}

void JsonCursor::Fail(std::string message) const {
  FailWithCode(StatusCode::kInvalidArgument, std::move(message));
}

void JsonCursor::FailWithCode(StatusCode code, std::string message) const {
  sink_->Record(Status(code, std::move(message), path_));
}

bool JsonCursor::Require(bool condition, std::string message) const {
  if (!ok()) return false;
  if (!condition) Fail(std::move(message));
  return condition;
}

bool JsonCursor::CheckType(bool condition, std::string_view expected) const {
  if (!ok() || value_ == nullptr) return false;
  if (!condition) {
    Fail("expected " + std::string(expected) + ", got " + TypeName(*value_));
  }
  return condition;
}

bool JsonCursor::Has(std::string_view key) const {
  return valid() && value_->is_object() && value_->contains(key);
}

JsonCursor JsonCursor::Member(std::string_view key) const {
  const std::string child = ChildPath(key);
  if (!ok() || value_ == nullptr) return JsonCursor(nullptr, child, sink_);
  if (!CheckType(value_->is_object(), "an object")) return JsonCursor(nullptr, child, sink_);
  auto it = value_->find(key);
  if (it == value_->end()) {
    sink_->Record(InvalidArgument(child, "missing required key \"" + std::string(key) + "\""));
    return JsonCursor(nullptr, child, sink_);
  }
  return JsonCursor(&*it, child, sink_);
}

std::optional<JsonCursor> JsonCursor::OptionalMember(std::string_view key) const {
  if (!ok() || value_ == nullptr) return std::nullopt;
  if (!CheckType(value_->is_object(), "an object")) return std::nullopt;
  auto it = value_->find(key);
  if (it == value_->end()) return std::nullopt;
  return JsonCursor(&*it, ChildPath(key), sink_);
}

size_t JsonCursor::Size() const {
  if (!CheckType(value_ != nullptr && value_->is_array(), "an array")) return 0;
  return value_->size();
}

size_t JsonCursor::ExpectArraySize(size_t min_size, size_t max_size) const {
  const size_t size = Size();
  if (!ok()) return 0;
  if (size < min_size || size > max_size) {
    std::string expected = min_size == max_size ? std::to_string(min_size)
                           : max_size == SIZE_MAX
                               ? "at least " + std::to_string(min_size)
                               : std::to_string(min_size) + " to " + std::to_string(max_size);
    Fail("expected an array of " + expected + " elements, got " + std::to_string(size));
    return 0;
  }
  return size;
}

JsonCursor JsonCursor::Element(size_t index) const {
  const std::string child = ElementPath(index);
  if (!ok() || value_ == nullptr || !value_->is_array() || index >= value_->size()) {
    if (ok() && value_ != nullptr) {
      Fail("array has no element " + std::to_string(index));
    }
    return JsonCursor(nullptr, child, sink_);
  }
  return JsonCursor(&(*value_)[index], child, sink_);
}

namespace {
// What is wrong with `v` under `rule`, or nothing.
std::optional<std::string> NumberRuleViolation(double v, const NumberRule& rule) {
  if (!std::isfinite(v)) return "must be a finite number, got " + FormatNumber(v);
  const std::string got = " (got " + FormatNumber(v) + ")";
  if (rule.greater_than && !(v > *rule.greater_than)) {
    return "must be > " + FormatNumber(*rule.greater_than) + got;
  }
  if (rule.at_least && !(v >= *rule.at_least)) {
    return "must be >= " + FormatNumber(*rule.at_least) + got;
  }
  if (rule.less_than && !(v < *rule.less_than)) {
    return "must be < " + FormatNumber(*rule.less_than) + got;
  }
  if (rule.at_most && !(v <= *rule.at_most)) {
    return "must be <= " + FormatNumber(*rule.at_most) + got;
  }
  if (rule.nonzero && v == 0.0) return "must be nonzero";
  return std::nullopt;
}
}  // namespace

double JsonCursor::AsNumber(const NumberRule& rule) const {
  if (!CheckType(value_ != nullptr && value_->is_number(), "a number")) return 0.0;
  const double v = value_->get<double>();
  if (std::optional<std::string> violation = NumberRuleViolation(v, rule)) {
    Fail(*std::move(violation));
    return 0.0;
  }
  return ok() ? v : 0.0;
}

Status CheckNumber(std::string field_path, double value, const NumberRule& rule) {
  if (std::optional<std::string> violation = NumberRuleViolation(value, rule)) {
    return InvalidArgument(std::move(field_path), *std::move(violation));
  }
  return Status::Ok();
}

int64_t JsonCursor::AsInteger(int64_t min, int64_t max) const {
  if (!CheckType(value_ != nullptr && value_->is_number(), "an integer")) return 0;
  if (value_->is_number_integer()) {
    if (value_->is_number_unsigned() &&
        value_->get<uint64_t>() > static_cast<uint64_t>(INT64_MAX)) {
      Fail("integer out of range");
      return 0;
    }
    const int64_t v = value_->get<int64_t>();
    if (v < min || v > max) {
      Fail("must be an integer in [" + std::to_string(min) + ", " + std::to_string(max) +
           "] (got " + std::to_string(v) + ")");
      return 0;
    }
    return v;
  }
  const double d = value_->get<double>();
  if (!std::isfinite(d) || std::floor(d) != d) {
    Fail("must be an integer, got " + FormatNumber(d));
    return 0;
  }
  if (d < static_cast<double>(min) || d > static_cast<double>(max)) {
    Fail("must be an integer in [" + std::to_string(min) + ", " + std::to_string(max) +
         "] (got " + FormatNumber(d) + ")");
    return 0;
  }
  return static_cast<int64_t>(d);
}

bool JsonCursor::AsBool() const {
  if (!CheckType(value_ != nullptr && value_->is_boolean(), "true or false")) return false;
  return value_->get<bool>();
}

std::string JsonCursor::AsString() const {
  if (!CheckType(value_ != nullptr && value_->is_string(), "a string")) return {};
  return value_->get<std::string>();
}

std::string JsonCursor::AsEnum(std::initializer_list<std::string_view> allowed) const {
  std::string value = AsString();
  if (!ok()) return {};
  for (auto a : allowed) {
    if (a == value) return value;
  }
  std::string list;
  for (auto a : allowed) list += (list.empty() ? "\"" : ", \"") + std::string(a) + "\"";
  Fail("must be one of " + list + " (got \"" + value + "\")");
  return {};
}

std::vector<double> JsonCursor::AsNumberArray(const NumberRule& rule, size_t min_size,
                                              size_t max_size) const {
  const size_t size = ExpectArraySize(min_size, max_size);
  std::vector<double> values;
  if (!ok()) return values;
  values.reserve(size);
  for (size_t i = 0; i < size && ok(); ++i) values.push_back(Element(i).AsNumber(rule));
  if (!ok()) values.clear();
  return values;
}

std::vector<std::string> JsonCursor::AsStringArray(size_t min_size, size_t max_size) const {
  const size_t size = ExpectArraySize(min_size, max_size);
  std::vector<std::string> values;
  for (size_t i = 0; i < size && ok(); ++i) values.push_back(Element(i).AsString());
  if (!ok()) values.clear();
  return values;
}

void JsonCursor::ExpectOnlyKeys(std::initializer_list<std::string_view> allowed) const {
  std::vector<std::string> keys(allowed.begin(), allowed.end());
  ExpectOnlyKeys(keys);
}

void JsonCursor::ExpectOnlyKeys(const std::vector<std::string>& allowed) const {
  if (!CheckType(value_ != nullptr && value_->is_object(), "an object")) return;
  for (auto it = value_->begin(); it != value_->end(); ++it) {
    bool known = false;
    for (const auto& a : allowed) known = known || a == it.key();
    if (!known) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      sink_->Record(InvalidArgument(ChildPath(it.key()), "unknown key \"" + it.key() +
                                                             "\" (allowed here: " + list + ")"));
      return;
    }
  }
}

std::vector<double> ReadFrequencyGrid(const JsonCursor& cursor, size_t min_count) {
  std::vector<double> grid;
  if (!cursor.valid()) return grid;
  if (cursor.IsArray()) {
    grid = cursor.AsNumberArray(NumberRule::Positive(), min_count);
    for (size_t i = 1; i < grid.size() && cursor.ok(); ++i) {
      cursor.Element(i).Require(grid[i] > grid[i - 1],
                                "frequencies must be strictly increasing (" +
                                    FormatNumber(grid[i]) + " follows " +
                                    FormatNumber(grid[i - 1]) + ")");
    }
    if (!cursor.ok()) grid.clear();
    return grid;
  }
  if (!cursor.IsObject()) {
    cursor.Fail("expected an array of frequencies or {\"min\", \"max\", \"count\", \"spacing\"}");
    return grid;
  }
  cursor.ExpectOnlyKeys({"min", "max", "count", "spacing"});
  const double min = cursor.Member("min").AsNumber(NumberRule::Positive());
  const JsonCursor max_cursor = cursor.Member("max");
  const double max = max_cursor.AsNumber(NumberRule::Positive());
  const int64_t count =
      cursor.Member("count").AsInteger(static_cast<int64_t>(min_count), 1000000);
  std::string spacing = "log";
  if (auto s = cursor.OptionalMember("spacing")) spacing = s->AsEnum({"log", "linear"});
  if (!cursor.ok()) return grid;
  if (!max_cursor.Require(max > min, "must be greater than min (" + FormatNumber(min) + ")")) {
    return grid;
  }
  return MakeFrequencyGrid(min, max, static_cast<int>(count),
                           spacing == "log" ? GridSpacing::kLog : GridSpacing::kLinear);
}

FrequencyResponseData ReadFrd(const JsonCursor& cursor) {
  FrequencyResponseData data;
  if (!cursor.valid()) return data;
  cursor.ExpectOnlyKeys({"format", "inputs", "outputs", "frequencies_rad_s", "experiments"});
  cursor.Member("format").AsEnum({"frd/1"});
  data.inputs = cursor.Member("inputs").AsStringArray(1);
  data.outputs = cursor.Member("outputs").AsStringArray(1);
  data.frequencies_rad_s = ReadFrequencyGrid(cursor.Member("frequencies_rad_s"), 1);
  const JsonCursor experiments = cursor.Member("experiments");
  const size_t num_experiments = experiments.ExpectArraySize(1);
  const size_t n = data.frequencies_rad_s.size();
  const size_t rows = data.outputs.size();
  const size_t cols = data.inputs.size();
  for (size_t k = 0; k < num_experiments && cursor.ok(); ++k) {
    const JsonCursor e = experiments.Element(k);
    e.ExpectOnlyKeys({"id", "amplitude", "re", "im"});
    FrdExperiment experiment;
    experiment.id = e.Member("id").AsString();
    if (auto a = e.OptionalMember("amplitude")) experiment.amplitude = a->AsNumber(NumberRule::Positive());
    const JsonCursor re = e.Member("re");
    const JsonCursor im = e.Member("im");
    re.ExpectArraySize(n, n);
    im.ExpectArraySize(n, n);
    experiment.response.assign(n, Eigen::MatrixXcd::Zero(rows, cols));
    for (size_t i = 0; i < n && cursor.ok(); ++i) {
      const JsonCursor re_i = re.Element(i);
      const JsonCursor im_i = im.Element(i);
      re_i.ExpectArraySize(rows, rows);
      im_i.ExpectArraySize(rows, rows);
      for (size_t r = 0; r < rows && cursor.ok(); ++r) {
        const auto re_row = re_i.Element(r).AsNumberArray(NumberRule::Any(), cols, cols);
        const auto im_row = im_i.Element(r).AsNumberArray(NumberRule::Any(), cols, cols);
        for (size_t c = 0; c < cols && cursor.ok(); ++c) {
          experiment.response[i](r, c) = {re_row[c], im_row[c]};
        }
      }
    }
    data.experiments.push_back(std::move(experiment));
  }
  if (!cursor.ok()) return {};
  return data;
}

nlohmann::json WriteFrd(const FrequencyResponseData& data) {
  nlohmann::json out;
  out["format"] = "frd/1";
  out["inputs"] = data.inputs;
  out["outputs"] = data.outputs;
  out["frequencies_rad_s"] = data.frequencies_rad_s;
  nlohmann::json experiments = nlohmann::json::array();
  for (const auto& e : data.experiments) {
    nlohmann::json item;
    item["id"] = e.id;
    if (e.amplitude) item["amplitude"] = *e.amplitude;
    nlohmann::json re = nlohmann::json::array();
    nlohmann::json im = nlohmann::json::array();
    for (const auto& m : e.response) {
      nlohmann::json re_m = nlohmann::json::array();
      nlohmann::json im_m = nlohmann::json::array();
      for (Eigen::Index r = 0; r < m.rows(); ++r) {
        nlohmann::json re_row = nlohmann::json::array();
        nlohmann::json im_row = nlohmann::json::array();
        for (Eigen::Index c = 0; c < m.cols(); ++c) {
          re_row.push_back(m(r, c).real());
          im_row.push_back(m(r, c).imag());
        }
        re_m.push_back(std::move(re_row));
        im_m.push_back(std::move(im_row));
      }
      re.push_back(std::move(re_m));
      im.push_back(std::move(im_m));
    }
    item["re"] = std::move(re);
    item["im"] = std::move(im);
    experiments.push_back(std::move(item));
  }
  out["experiments"] = std::move(experiments);
  return out;
}

StatusOr<nlohmann::json> ParseJsonText(std::string_view text, std::string_view source_name) {
  // Bounded nesting (issue 6, found by tests/fuzz): no request is deeper than a few levels, and
  // the recursive walks after parsing (the IDL codec, validators) must not overflow the stack on
  // a hostile document. 256 matches the IDL decoder's bound, so what parses also travels.
  constexpr int kMaxDepth = 256;
  int depth = 0;
  bool in_string = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') ++i;
      else if (c == '"') in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxDepth) {
        return InvalidArgument("$", std::string(source_name) + " nests arrays/objects deeper than " +
                                        std::to_string(kMaxDepth) + " levels (at byte " +
                                        std::to_string(i) + ")");
      }
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  try {
    return nlohmann::json::parse(text.begin(), text.end());
  } catch (const nlohmann::json::exception& error) {
    return InvalidArgument("$", std::string(source_name) + " is not valid JSON: " +
                                    error.what());
  }
}

StatusOr<nlohmann::json> ReadJsonFile(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) return InvalidArgument("$", "cannot open request file \"" + path + "\"");
  std::ostringstream text;
  text << file.rdbuf();
  return ParseJsonText(text.str(), path);
}

std::string JsonPointerToPath(const std::string& pointer) {
  std::string path = "$";
  std::size_t i = 0;
  while (i < pointer.size()) {
    // pointer[i] == '/'
    std::size_t end = pointer.find('/', i + 1);
    if (end == std::string::npos) end = pointer.size();
    std::string token = pointer.substr(i + 1, end - i - 1);
    std::string unescaped;
    for (std::size_t k = 0; k < token.size(); ++k) {
      if (token[k] == '~' && k + 1 < token.size()) {
        unescaped += token[k + 1] == '1' ? '/' : '~';
        ++k;
      } else {
        unescaped += token[k];
      }
    }
    const bool index =
        !unescaped.empty() && unescaped.find_first_not_of("0123456789") == std::string::npos;
    path += index ? "[" + unescaped + "]" : "." + unescaped;
    i = end;
  }
  return path;
}

}  // namespace rdesign::io
