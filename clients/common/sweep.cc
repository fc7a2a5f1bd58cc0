#include "common/sweep.h"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <map>

#include "rdesign/io/design_registry.h"
#include "rdesign/io/json_cursor.h"
#include "rdesign/io/plot.h"

namespace rdesign::sweep {
namespace {

using nlohmann::json;
constexpr std::size_t kMaxJobs = 100000;

StatusOr<double> FiniteNumber(const json& spec, const std::string& key, const std::string& at) {
  if (!spec.contains(key) || !spec[key].is_number()) {
    return InvalidArgument(at + "." + key, "required, a number");
  }
  const double value = spec[key].get<double>();
  if (!std::isfinite(value)) return InvalidArgument(at + "." + key, "must be finite");
  return value;
}

StatusOr<int> Count(const json& spec, const std::string& at, int at_least) {
  if (!spec.contains("count") || !spec["count"].is_number_integer()) {
    return InvalidArgument(at + ".count", "required, an integer");
  }
  const long long count = spec["count"].get<long long>();
  if (count < at_least || count > static_cast<long long>(kMaxJobs)) {
    return InvalidArgument(at + ".count", "must be in [" + std::to_string(at_least) + ", " +
                                              std::to_string(kMaxJobs) + "] (got " +
                                              std::to_string(count) + ")");
  }
  return static_cast<int>(count);
}

StatusOr<bool> LogScale(const json& spec, const std::string& at) {
  if (!spec.contains("scale")) return false;
  if (spec["scale"] == "linear") return false;
  if (spec["scale"] == "log") return true;
  return InvalidArgument(at + ".scale", "must be \"linear\" or \"log\"");
}

StatusOr<std::vector<json>> RangeValues(const json& spec, const std::string& at) {
  if (!spec.is_object()) return InvalidArgument(at, "must be an object {from, to, count}");
  RDESIGN_ASSIGN_OR_RETURN(const double from, FiniteNumber(spec, "from", at));
  RDESIGN_ASSIGN_OR_RETURN(const double to, FiniteNumber(spec, "to", at));
  RDESIGN_ASSIGN_OR_RETURN(const int count, Count(spec, at, 2));
  RDESIGN_ASSIGN_OR_RETURN(const bool log, LogScale(spec, at));
  if (log && !(from > 0 && to > 0)) {
    return InvalidArgument(at + ".scale", "a log range needs from and to > 0");
  }
  std::vector<json> values;
  for (int k = 0; k < count; ++k) {
    const double t = static_cast<double>(k) / (count - 1);
    values.push_back(log ? std::exp(std::log(from) + t * (std::log(to) - std::log(from)))
                         : from + t * (to - from));
  }
  return values;
}

// splitmix64: a fixed, documented generator, so a seed gives the same draws everywhere.
std::uint64_t SplitMix(std::uint64_t* state) {
  std::uint64_t z = (*state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

StatusOr<std::vector<json>> RandomValues(const json& spec, const std::string& at) {
  if (!spec.is_object()) return InvalidArgument(at, "must be an object {low, high, count, seed}");
  RDESIGN_ASSIGN_OR_RETURN(const double low, FiniteNumber(spec, "low", at));
  RDESIGN_ASSIGN_OR_RETURN(const double high, FiniteNumber(spec, "high", at));
  RDESIGN_ASSIGN_OR_RETURN(const int count, Count(spec, at, 1));
  RDESIGN_ASSIGN_OR_RETURN(const bool log, LogScale(spec, at));
  if (!(low < high)) return InvalidArgument(at + ".high", "must be > low");
  if (log && !(low > 0)) return InvalidArgument(at + ".scale", "log draws need low > 0");
  if (!spec.contains("seed") || !spec["seed"].is_number_unsigned()) {
    return InvalidArgument(at + ".seed", "required, an integer >= 0");
  }
  const bool integer = spec.value("integer", false);
  if (spec.contains("integer") && !spec["integer"].is_boolean()) {
    return InvalidArgument(at + ".integer", "must be true or false");
  }
  std::uint64_t state = spec["seed"].get<std::uint64_t>();
  std::vector<json> values;
  for (int k = 0; k < count; ++k) {
    const double u = static_cast<double>(SplitMix(&state) >> 11) * 0x1.0p-53;  // [0, 1)
    const double x = log ? std::exp(std::log(low) + u * (std::log(high) - std::log(low)))
                         : low + u * (high - low);
    if (integer) {
      values.push_back(static_cast<long long>(std::floor(x)));
    } else {
      values.push_back(x);
    }
  }
  return values;
}

StatusOr<Parameter> ReadParameter(const json& spec, const json& base, const std::string& at) {
  if (!spec.is_object()) return InvalidArgument(at, "must be an object {pointer, values|range|random}");
  for (const auto& [key, value] : spec.items()) {
    if (key != "pointer" && key != "values" && key != "range" && key != "random") {
      return InvalidArgument(at + "." + key, "unknown member");
    }
  }
  Parameter p;
  if (!spec.contains("pointer") || !spec["pointer"].is_string()) {
    return InvalidArgument(at + ".pointer", "required, a JSON pointer string");
  }
  p.pointer = spec["pointer"].get<std::string>();
  try {
    if (!base.contains(json::json_pointer(p.pointer)) || p.pointer.empty()) {
      return InvalidArgument(at + ".pointer",
                             "\"" + p.pointer + "\" does not exist in the base request");
    }
  } catch (const json::exception&) {
    return InvalidArgument(at + ".pointer", "\"" + p.pointer + "\" is not a JSON pointer");
  }
  const int given = spec.contains("values") + spec.contains("range") + spec.contains("random");
  if (given != 1) return InvalidArgument(at, "needs exactly one of values, range and random");
  if (spec.contains("values")) {
    if (!spec["values"].is_array() || spec["values"].empty()) {
      return InvalidArgument(at + ".values", "must be a non-empty array");
    }
    p.values.assign(spec["values"].begin(), spec["values"].end());
  } else if (spec.contains("range")) {
    RDESIGN_ASSIGN_OR_RETURN(p.values, RangeValues(spec["range"], at + ".range"));
  } else {
    RDESIGN_ASSIGN_OR_RETURN(p.values, RandomValues(spec["random"], at + ".random"));
  }
  return p;
}

std::size_t PointCount(const Sweep& sweep) {
  if (sweep.zip) return sweep.parameters.front().values.size();
  std::size_t n = 1;
  for (const auto& p : sweep.parameters) n = std::min(n * p.values.size(), kMaxJobs + 1);
  return n;
}

// A value as a table cell: numbers to 10 significant digits, strings as they are.
std::string Cell(const json& value) {
  if (value.is_null()) return "";
  if (value.is_number_float()) {
    char text[40];
    std::snprintf(text, sizeof text, "%.10g", value.get<double>());
    return text;
  }
  return value.is_string() ? value.get<std::string>() : value.dump();
}

std::string CsvField(const std::string& text) {
  if (text.find_first_of(",\"\n") == std::string::npos) return text;
  std::string quoted = "\"";
  for (char c : text) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
  return quoted + "\"";
}

// A figure's file name part: the pointer without its slashes.
std::string StemOf(const std::string& pointer) {
  std::string stem;
  for (char c : pointer.substr(1)) stem += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
  return stem;
}

// `text` shown as it is in gnuplot's enhanced text, where _ ^ { } @ & ~ are markup.
std::string Literal(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (std::string("_^{}@&~").find(c) != std::string::npos) out += '\\';
    out += c;
  }
  return out;
}

}  // namespace

StatusOr<Sweep> ReadSweep(const std::filesystem::path& path) {
  RDESIGN_ASSIGN_OR_RETURN(const json spec, io::ReadJsonFile(path.string()));
  if (!spec.is_object()) return InvalidArgument("$", "must be an object");
  for (const auto& [key, value] : spec.items()) {
    if (key != "kind" && key != "base" && key != "base_file" && key != "parameters" &&
        key != "combine") {
      return InvalidArgument("$." + key, "unknown member");
    }
  }
  Sweep sweep;
  if (!spec.contains("kind") || !spec["kind"].is_string() ||
      io::FindDesignKind(spec["kind"].get<std::string>()) == nullptr) {
    return InvalidArgument("$.kind", "required, one of the request kinds");
  }
  sweep.kind = spec["kind"].get<std::string>();
  if (spec.contains("base") == spec.contains("base_file")) {
    return InvalidArgument("$", "needs exactly one of base and base_file");
  }
  if (spec.contains("base")) {
    sweep.base = spec["base"];
  } else {
    if (!spec["base_file"].is_string()) return InvalidArgument("$.base_file", "must be a string");
    std::filesystem::path file = spec["base_file"].get<std::string>();
    if (file.is_relative()) file = path.parent_path() / file;
    StatusOr<json> base = io::ReadJsonFile(file.string());
    if (!base.ok()) return InvalidArgument("$.base_file", base.status().message());
    sweep.base = std::move(*base);
  }
  if (!sweep.base.is_object()) return InvalidArgument("$.base", "must be an object");
  if (!spec.contains("parameters") || !spec["parameters"].is_array() ||
      spec["parameters"].empty()) {
    return InvalidArgument("$.parameters", "required, a non-empty array");
  }
  for (std::size_t k = 0; k < spec["parameters"].size(); ++k) {
    const std::string at = "$.parameters[" + std::to_string(k) + "]";
    RDESIGN_ASSIGN_OR_RETURN(Parameter p, ReadParameter(spec["parameters"][k], sweep.base, at));
    sweep.parameters.push_back(std::move(p));
  }
  const std::string combine = spec.value("combine", std::string("grid"));
  if (combine != "grid" && combine != "zip") {
    return InvalidArgument("$.combine", "must be \"grid\" or \"zip\"");
  }
  sweep.zip = combine == "zip";
  for (std::size_t k = 1; sweep.zip && k < sweep.parameters.size(); ++k) {
    if (sweep.parameters[k].values.size() != sweep.parameters[0].values.size()) {
      return InvalidArgument("$.parameters[" + std::to_string(k) + "]",
                             "zipped parameters need as many values as the first (" +
                                 std::to_string(sweep.parameters[0].values.size()) + ", got " +
                                 std::to_string(sweep.parameters[k].values.size()) + ")");
    }
  }
  if (PointCount(sweep) > kMaxJobs) {
    return InvalidArgument("$.parameters", "more than " + std::to_string(kMaxJobs) + " jobs");
  }
  return sweep;
}

std::vector<batch::Job> Expand(const Sweep& sweep) {
  const std::size_t n = PointCount(sweep);
  std::vector<batch::Job> jobs;
  for (std::size_t point = 0; point < n; ++point) {
    batch::Job job;
    char id[32];
    std::snprintf(id, sizeof id, "sweep-%05zu", point + 1);
    job.id = id;
    job.kind = sweep.kind;
    job.line = static_cast<int>(point + 1);
    job.request = sweep.base;
    std::size_t rest = point;
    for (std::size_t k = sweep.parameters.size(); k-- > 0;) {
      const Parameter& p = sweep.parameters[k];
      const std::size_t index = sweep.zip ? point : rest % p.values.size();
      rest = sweep.zip ? rest : rest / p.values.size();
      job.request[json::json_pointer(p.pointer)] = p.values[index];
    }
    jobs.push_back(std::move(job));
  }
  return jobs;
}

std::vector<json> PointOf(const Sweep& sweep, const batch::Job& job) {
  std::vector<json> point;
  for (const auto& p : sweep.parameters) point.push_back(job.request.at(json::json_pointer(p.pointer)));
  return point;
}

StatusOr<Table> MakeTable(const Sweep& sweep, const std::vector<batch::Job>& jobs,
                          const std::filesystem::path& outcomes,
                          const std::vector<std::string>& figures) {
  RDESIGN_ASSIGN_OR_RETURN(const auto lines, batch::ReadOutcomes(outcomes));
  Table table;
  std::vector<std::string> header = {"id", "status"};
  for (const auto& p : sweep.parameters) header.push_back(p.pointer);
  header.insert(header.end(), figures.begin(), figures.end());
  table.push_back(std::move(header));
  for (const batch::Job& job : jobs) {
    const auto found = lines.find(job.id);
    const json none;
    const json& line = found == lines.end() ? none : found->second;
    std::vector<std::string> row = {job.id, line.contains("status") ? Cell(line["status"]) : ""};
    for (const json& value : PointOf(sweep, job)) row.push_back(Cell(value));
    for (const auto& f : figures) {
      const bool have = line.contains("figures") && line["figures"].contains(f);
      row.push_back(have ? Cell(line["figures"][f]) : "");
    }
    table.push_back(std::move(row));
  }
  return table;
}

Status WriteCsv(const Table& table, const std::filesystem::path& csv) {
  std::ofstream out(csv);
  for (const auto& row : table) {
    for (std::size_t k = 0; k < row.size(); ++k) out << (k ? "," : "") << CsvField(row[k]);
    out << "\n";
  }
  out.flush();
  if (!out) return Status(StatusCode::kUnavailable, "cannot write " + csv.string(), "--table-file");
  return Status();
}

StatusOr<std::vector<std::filesystem::path>> PlotFigures(
    const Sweep& sweep, const std::vector<batch::Job>& jobs,
    const std::filesystem::path& outcomes, const std::vector<std::string>& figures,
    const std::filesystem::path& directory, const std::string& stem) {
  RDESIGN_ASSIGN_OR_RETURN(const auto lines, batch::ReadOutcomes(outcomes));
  std::vector<std::filesystem::path> files;
  for (const std::string& figure : figures) {
    std::map<std::string, io::Series> by_rest;  // series per combination of the other parameters
    for (const batch::Job& job : jobs) {
      const auto found = lines.find(job.id);
      if (found == lines.end() || !found->second.contains("figures")) continue;
      const json& figures_of_job = found->second["figures"];
      const std::vector<json> point = PointOf(sweep, job);
      if (!figures_of_job.contains(figure) || !figures_of_job[figure].is_number() ||
          !point[0].is_number()) {
        continue;
      }
      std::string rest;
      for (std::size_t k = 1; k < point.size(); ++k) {
        rest += (rest.empty() ? "" : ", ") + sweep.parameters[k].pointer + " = " + Cell(point[k]);
      }
      io::Series& s = by_rest[rest];
      s.label = Literal(rest.empty() ? figure : rest);
      s.style = "linespoints";
      s.x.push_back(point[0].get<double>());
      s.y.push_back(figures_of_job[figure].get<double>());
    }
    if (by_rest.empty()) continue;  // not numeric: the table has it
    io::Panel panel;
    panel.title = Literal(figure + " against " + sweep.parameters[0].pointer);
    panel.x_label = Literal(sweep.parameters[0].pointer);
    panel.y_label = Literal(figure);
    for (auto& [rest, series] : by_rest) panel.series.push_back(std::move(series));
    io::Figure plot;
    plot.title = "sweep of " + sweep.kind;
    plot.panels.push_back(std::move(panel));
    RDESIGN_ASSIGN_OR_RETURN(std::filesystem::path file,
                             io::RenderFigure(plot, directory, stem + "-" + StemOf(figure)));
    files.push_back(std::move(file));
  }
  return files;
}

}  // namespace rdesign::sweep
