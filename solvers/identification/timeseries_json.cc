#include "rdesign/identification/timeseries_json.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <optional>
#include <set>
#include <sstream>

namespace rdesign::identification {
namespace {

using io::JsonCursor;
using io::NumberRule;

// An N x width matrix from [N][width] numbers; a ragged row is named.
Eigen::MatrixXd ReadSamples(const JsonCursor& cursor, size_t width) {
  const size_t rows = cursor.ExpectArraySize(2);
  Eigen::MatrixXd out(static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(width));
  for (size_t r = 0; r < rows && cursor.ok(); ++r) {
    const std::vector<double> row = cursor.Element(r).AsNumberArray(NumberRule::Any(), width, width);
    for (size_t c = 0; c < row.size(); ++c) {
      out(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = row[c];
    }
  }
  return cursor.ok() ? out : Eigen::MatrixXd();
}

// The number of samples before `start_s`, or -1 after recording an error at `where`.
Eigen::Index SamplesBefore(const JsonCursor& where, double start_s, double sample_time_s,
                           Eigen::Index samples) {
  const double steps = start_s / sample_time_s;
  const double whole = std::round(steps);
  if (std::abs(steps - whole) > 1e-6 * std::max(1.0, whole)) {
    where.Fail("must be a whole number of sample times (" + io::FormatNumber(steps) + " of " +
               io::FormatNumber(sample_time_s) + " s)");
    return -1;
  }
  if (whole > static_cast<double>(samples - 2)) {
    where.Fail("leaves fewer than 2 of the " + std::to_string(samples) + " samples");
    return -1;
  }
  return static_cast<Eigen::Index>(whole);
}

std::map<std::string, std::string> ReadUnits(const JsonCursor& units, const TimeSeries& series) {
  std::map<std::string, std::string> out;
  if (!units.IsObject()) {
    units.Fail("expected an object {channel: unit}");
    return out;
  }
  std::set<std::string> channels(series.inputs.begin(), series.inputs.end());
  channels.insert(series.outputs.begin(), series.outputs.end());
  for (const auto& item : units.raw()->items()) {
    const JsonCursor unit = units.Member(item.key());
    if (!unit.Require(channels.count(item.key()) > 0, "is not a channel of inputs or outputs")) break;
    out[item.key()] = unit.AsString();
  }
  return out;
}

// `series_start` is the series' start_s, where it states one.
TimeSeriesExperiment ReadExperiment(const JsonCursor& e, const TimeSeries& series,
                                    const std::optional<JsonCursor>& series_start) {
  e.ExpectOnlyKeys({"id", "amplitude", "start_s", "u", "y"});
  TimeSeriesExperiment out;
  out.id = e.Member("id").AsString();
  if (auto a = e.OptionalMember("amplitude")) out.amplitude = a->AsNumber(NumberRule::Positive());
  out.u = ReadSamples(e.Member("u"), series.inputs.size());
  out.y = ReadSamples(e.Member("y"), series.outputs.size());
  std::optional<JsonCursor> start = e.OptionalMember("start_s");
  if (!start) start = series_start;
  if (!start || !e.ok()) return out;
  const double start_s = start->AsNumber(NumberRule::NonNegative());
  if (!e.ok() || start_s == 0.0) return out;
  const Eigen::Index drop = SamplesBefore(*start, start_s, series.sample_time_s, out.u.rows());
  if (drop < 0) return out;
  out.start_s = static_cast<double>(drop) * series.sample_time_s;
  out.u = out.u.bottomRows(out.u.rows() - drop).eval();
  // y may have another length: ValidateTimeSeries names it afterwards.
  out.y = out.y.bottomRows(out.y.rows() - std::min(drop, out.y.rows())).eval();
  return out;
}

// Fields separated by commas, semicolons or tabs (spaces around them trimmed), or by spaces
// alone when the line has none of those. Whitespace (tabs too) at the end of a line is no field.
std::vector<std::string> SplitFields(std::string line) {
  line.erase(line.find_last_not_of(" \t\r") + 1);
  const bool delimited = line.find_first_of(",;\t") != std::string::npos;
  std::vector<std::string> fields;
  std::string field;
  std::istringstream in(line);
  if (!delimited) {
    while (in >> field) fields.push_back(field);
    return fields;
  }
  for (char ch : line) {
    if (ch == ',' || ch == ';' || ch == '\t') {
      fields.push_back(field);
      field.clear();
    } else {
      field.push_back(ch);
    }
  }
  fields.push_back(field);
  for (std::string& f : fields) {
    const size_t first = f.find_first_not_of(' ');
    f = first == std::string::npos ? std::string() : f.substr(first, f.find_last_not_of(' ') - first + 1);
  }
  return fields;
}

// Column index of every name in `names` in the header, or an error naming the missing one.
StatusOr<std::vector<size_t>> Columns(const std::vector<std::string>& header,
                                      const std::vector<std::string>& names, int line,
                                      const std::string& path) {
  std::vector<size_t> out;
  for (const std::string& name : names) {
    const auto it = std::find(header.begin(), header.end(), name);
    if (it == header.end()) {
      return InvalidArgument(path, "line " + std::to_string(line) + ": the header names no column \"" +
                                       name + "\"");
    }
    if (std::find(it + 1, header.end(), name) != header.end()) {
      return InvalidArgument(path, "line " + std::to_string(line) + ": the header names \"" + name +
                                       "\" twice");
    }
    out.push_back(static_cast<size_t>(it - header.begin()));
  }
  return out;
}

// What ValidateTimeSeries checks, recorded at the cursors (so that every error of the reader
// reaches the caller through the cursors' sink): channel names, sample counts, ids.
void CheckRead(const JsonCursor& cursor, const TimeSeries& series) {
  std::set<std::string> names;
  for (const char* key : {"inputs", "outputs"}) {
    const JsonCursor list = cursor.Member(key);
    const std::vector<std::string>& channels = std::string(key) == "inputs" ? series.inputs : series.outputs;
    for (size_t i = 0; i < channels.size() && cursor.ok(); ++i) {
      list.Element(i).Require(!channels[i].empty(), "must not be empty");
      list.Element(i).Require(names.insert(channels[i]).second,
                              "channel \"" + channels[i] + "\" is named twice");
    }
  }
  const JsonCursor experiments = cursor.Member("experiments");
  std::set<std::string> ids;
  for (size_t k = 0; k < series.experiments.size() && cursor.ok(); ++k) {
    const TimeSeriesExperiment& e = series.experiments[k];
    experiments.Element(k).Member("y").Require(
        e.y.rows() == e.u.rows(), "has " + std::to_string(e.y.rows()) + " samples, u has " +
                                      std::to_string(e.u.rows()));
    experiments.Element(k).Member("id").Require(ids.insert(e.id).second,
                                                "\"" + e.id + "\" names two experiments");
  }
}

// The parsed rows as a log; the time column's steps checked.
StatusOr<CsvTimeSeries> AssembleCsvLog(const std::vector<double>& t, const std::vector<int>& lines,
                                       const std::vector<std::vector<double>>& u_rows,
                                       const std::vector<std::vector<double>>& y_rows,
                                       bool no_header, const std::string& path) {
  if (no_header) return InvalidArgument(path, "no header line (naming t and the channels)");
  if (t.size() < 2) return InvalidArgument(path, "fewer than 2 samples");
  const StatusOr<double> step =
      UniformSampleTime(t, [&](size_t i) { return "line " + std::to_string(lines[i]); });
  if (!step.ok()) {
    return InvalidArgument(path, step.status().field_path() + ": " + step.status().message());
  }
  CsvTimeSeries out;
  out.sample_time_s = *step;
  out.start_time_s = t.front();
  const Eigen::Index inputs = u_rows.front().size(), outputs = y_rows.front().size();
  out.u.resize(static_cast<Eigen::Index>(t.size()), inputs);
  out.y.resize(static_cast<Eigen::Index>(t.size()), outputs);
  for (size_t r = 0; r < t.size(); ++r) {
    for (Eigen::Index c = 0; c < inputs; ++c) out.u(r, c) = u_rows[r][c];
    for (Eigen::Index c = 0; c < outputs; ++c) out.y(r, c) = y_rows[r][c];
  }
  return out;
}

}  // namespace

StatusOr<TimeSeries> ReadTimeSeries(const JsonCursor& cursor) {
  TimeSeries series;
  series.source = cursor.path();
  if (!cursor.IsObject()) {
    cursor.Fail("expected a timeseries/1 object");
    return cursor.status();
  }
  cursor.ExpectOnlyKeys({"format", "sample_time_s", "inputs", "outputs", "units", "start_s",
                         "experiments"});
  cursor.Member("format").AsEnum({"timeseries/1"});
  series.sample_time_s = cursor.Member("sample_time_s").AsNumber(NumberRule::Positive());
  series.inputs = cursor.Member("inputs").AsStringArray(1);
  series.outputs = cursor.Member("outputs").AsStringArray(1);
  const std::optional<JsonCursor> start = cursor.OptionalMember("start_s");
  if (auto units = cursor.OptionalMember("units")) series.units = ReadUnits(*units, series);
  const JsonCursor experiments = cursor.Member("experiments");
  const size_t count = experiments.ExpectArraySize(1);
  for (size_t k = 0; k < count && cursor.ok(); ++k) {
    series.experiments.push_back(ReadExperiment(experiments.Element(k), series, start));
  }
  CheckRead(cursor, series);
  RDESIGN_RETURN_IF_ERROR(cursor.status());
  // Everything ValidateTimeSeries checks was checked above at its cursor; this is the backstop.
  RDESIGN_RETURN_IF_ERROR(ValidateTimeSeries(series));
  return series;
}

StatusOr<TimeSeries> ReadTimeSeriesCsvSource(const JsonCursor& cursor, const ReadSourceFile& read_file) {
  TimeSeries series;
  series.source = cursor.path();
  cursor.ExpectOnlyKeys({"format", "file", "content", "text", "columns", "inputs", "outputs", "id",
                         "amplitude", "start_s", "sample_time_s", "units"});
  cursor.Member("format").AsEnum({"timeseries/1"});
  series.inputs = cursor.Member("inputs").AsStringArray(1);
  series.outputs = cursor.Member("outputs").AsStringArray(1);
  TimeSeriesExperiment e;
  if (auto id = cursor.OptionalMember("id")) e.id = id->AsString();
  if (auto a = cursor.OptionalMember("amplitude")) e.amplitude = a->AsNumber(NumberRule::Positive());
  if (auto units = cursor.OptionalMember("units")) series.units = ReadUnits(*units, series);
  if (cursor.Has("text") && cursor.Has("file")) cursor.Member("text").Fail("give either file or text, not both");
  CsvColumns columns;
  if (auto names = cursor.OptionalMember("columns")) {
    columns.names = names->AsStringArray(1);
    const bool timed = std::find(columns.names.begin(), columns.names.end(), "t") != columns.names.end();
    if (!timed && cursor.ok()) {
      const JsonCursor step = cursor.Member("sample_time_s");  // required: the rows carry no time
      columns.sample_time_s = step.AsNumber(NumberRule::Positive());
    }
  }
  RDESIGN_RETURN_IF_ERROR(cursor.status());
  const JsonCursor data = cursor.Has("text") ? cursor.Member("text") : cursor.Member("file");
  std::optional<std::string> text;
  if (cursor.Has("text")) {
    text = data.AsString();
  } else {
    const std::string file = data.AsString();
    if (cursor.ok()) text = read_file(cursor, file);
  }
  RDESIGN_RETURN_IF_ERROR(cursor.status());
  if (!text) return InternalError("the reader of " + data.path() + " gave no bytes and no error");
  auto log = ParseTimeSeriesCsv(*text, series.inputs, series.outputs, data.path(), columns);
  if (!log.ok()) data.Fail(log.status().message());
  RDESIGN_RETURN_IF_ERROR(cursor.status());
  series.sample_time_s = log->sample_time_s;
  if (auto stated = cursor.OptionalMember("sample_time_s")) {
    const double t = stated->AsNumber(NumberRule::Positive());
    stated->Require(!cursor.ok() || std::abs(t - log->sample_time_s) <= 1e-3 * t,
                    "differs from the time column's " + io::FormatNumber(log->sample_time_s) + " s");
  }
  Eigen::Index drop = 0;
  if (auto start = cursor.OptionalMember("start_s")) {
    const double start_s = start->AsNumber(NumberRule::NonNegative());
    if (cursor.ok()) drop = SamplesBefore(*start, start_s, log->sample_time_s, log->u.rows());
  }
  RDESIGN_RETURN_IF_ERROR(cursor.status());
  e.source = data.path();
  e.start_s = static_cast<double>(drop) * log->sample_time_s;
  e.u = log->u.bottomRows(log->u.rows() - drop);
  e.y = log->y.bottomRows(log->y.rows() - drop);
  series.experiments.push_back(std::move(e));
  RDESIGN_RETURN_IF_ERROR(ValidateTimeSeries(series));
  return series;
}

StatusOr<CsvTimeSeries> ParseTimeSeriesCsv(std::string_view text,
                                           const std::vector<std::string>& inputs,
                                           const std::vector<std::string>& outputs,
                                           const std::string& path, const CsvColumns& columns) {
  const bool headerless = !columns.names.empty();
  std::istringstream in{std::string(text)};
  std::string line;
  int line_number = 0;
  std::vector<size_t> t_column, u_columns, y_columns;
  size_t width = 0;
  std::vector<double> t;
  std::vector<int> lines;
  std::vector<std::vector<double>> u_rows, y_rows;
  // The columns' names: the header line's, or the stated ones.
  const auto name_columns = [&](const std::vector<std::string>& names) -> Status {
    width = names.size();
    const bool timed = std::find(names.begin(), names.end(), "t") != names.end();
    if (timed || !headerless) {
      RDESIGN_ASSIGN_OR_RETURN(t_column, Columns(names, {"t"}, line_number, path));
    }
    RDESIGN_ASSIGN_OR_RETURN(u_columns, Columns(names, inputs, line_number, path));
    RDESIGN_ASSIGN_OR_RETURN(y_columns, Columns(names, outputs, line_number, path));
    return Status::Ok();
  };
  if (headerless) {
    if (!(columns.sample_time_s > 0.0) &&
        std::find(columns.names.begin(), columns.names.end(), "t") == columns.names.end()) {
      return InvalidArgument(path, "columns without \"t\" need sample_time_s");
    }
    RDESIGN_RETURN_IF_ERROR(name_columns(columns.names));
  }
  while (std::getline(in, line)) {
    ++line_number;
    const std::vector<std::string> fields = SplitFields(line);
    if (fields.empty() || (fields.size() == 1 && fields[0].empty()) || fields[0].rfind('#', 0) == 0) {
      continue;
    }
    if (width == 0) {  // the header
      RDESIGN_RETURN_IF_ERROR(name_columns(fields));
      continue;
    }
    const std::string where = "line " + std::to_string(line_number);
    if (fields.size() != width) {
      return InvalidArgument(path, where + ": " + std::to_string(fields.size()) + " fields, " +
                                       (headerless ? "columns names " : "the header has ") +
                                       std::to_string(width));
    }
    std::vector<double> row(width);
    for (size_t k = 0; k < width; ++k) {
      char* end = nullptr;
      row[k] = std::strtod(fields[k].c_str(), &end);
      if (fields[k].empty() || *end != '\0' || !std::isfinite(row[k])) {
        return InvalidArgument(path, where + ", column " + std::to_string(k + 1) +
                                         ": not a finite number (\"" + fields[k] + "\")");
      }
    }
    t.push_back(t_column.empty() ? static_cast<double>(t.size()) * columns.sample_time_s
                                 : row[t_column[0]]);
    lines.push_back(line_number);
    std::vector<double> u, y;
    for (size_t c : u_columns) u.push_back(row[c]);
    for (size_t c : y_columns) y.push_back(row[c]);
    u_rows.push_back(std::move(u));
    y_rows.push_back(std::move(y));
  }
  return AssembleCsvLog(t, lines, u_rows, y_rows, width == 0, path);
}

StatusOr<EstimationOptions> ReadEstimationOptions(const JsonCursor& cursor) {
  EstimationOptions o;
  if (!cursor.IsObject()) {
    cursor.Fail("expected an object of estimation options");
    return cursor.status();
  }
  cursor.ExpectOnlyKeys({"method", "detrend", "welch", "periodic", "excitation_floor",
                         "min_coherence", "min_snr", "min_input_independence", "band_rad_s",
                         "distortion_bands"});
  if (auto m = cursor.OptionalMember("method")) {
    const std::string v = m->AsEnum({"auto", "welch", "periodic"});
    o.method = v == "welch" ? EstimationMethod::kWelch
               : v == "periodic" ? EstimationMethod::kPeriodic
                                 : EstimationMethod::kAuto;
  }
  if (auto d = cursor.OptionalMember("detrend")) {
    const std::string v = d->AsEnum({"none", "mean", "linear", "drift"});
    o.detrend = v == "none" ? Detrend::kNone
                : v == "linear" ? Detrend::kLinear
                : v == "drift"  ? Detrend::kDrift
                                : Detrend::kMean;
  }
  if (auto w = cursor.OptionalMember("welch")) {
    w->ExpectOnlyKeys({"segment_samples", "overlap", "bin_stride"});
    if (auto s = w->OptionalMember("segment_samples")) o.welch.segment_samples = static_cast<int>(s->AsInteger(0, 100000000));
    if (auto v = w->OptionalMember("overlap")) o.welch.overlap = v->AsNumber();
    if (auto v = w->OptionalMember("bin_stride")) o.welch.bin_stride = static_cast<int>(v->AsInteger(1, 8));
  }
  if (auto p = cursor.OptionalMember("periodic")) {
    p->ExpectOnlyKeys({"period_samples", "period_tolerance", "discard_periods"});
    if (auto s = p->OptionalMember("period_samples")) o.periodic.period_samples = static_cast<int>(s->AsInteger(0, 100000000));
    if (auto v = p->OptionalMember("period_tolerance")) o.periodic.period_tolerance = v->AsNumber();
    if (auto d = p->OptionalMember("discard_periods")) {
      o.periodic.discard_periods = d->IsString() && d->AsEnum({"auto"}) == "auto"
                                       ? -1
                                       : static_cast<int>(d->AsInteger(0, 100000000));
    }
  }
  if (auto v = cursor.OptionalMember("excitation_floor")) o.excitation_floor = v->AsNumber();
  if (auto v = cursor.OptionalMember("min_coherence")) o.min_coherence = v->AsNumber();
  if (auto v = cursor.OptionalMember("min_snr")) o.min_snr = v->AsNumber();
  if (auto v = cursor.OptionalMember("min_input_independence")) o.min_input_independence = v->AsNumber();
  if (auto b = cursor.OptionalMember("band_rad_s")) {
    const std::vector<double> band = b->AsNumberArray(NumberRule::NonNegative(), 2, 2);
    if (band.size() == 2) {
      o.min_frequency_rad_s = band[0];
      o.max_frequency_rad_s = band[1];
    }
  }
  if (auto v = cursor.OptionalMember("distortion_bands")) o.distortion_bands = static_cast<int>(v->AsInteger(1, 100));
  RDESIGN_RETURN_IF_ERROR(cursor.status());
  const Status valid = o.Validate();
  if (!valid.ok()) {
    std::string field = valid.field_path();
    if (field == "min_frequency_rad_s") field = "band_rad_s[0]";
    if (field == "max_frequency_rad_s") field = "band_rad_s[1]";
    return InvalidArgument(cursor.path() + "." + field, valid.message());
  }
  return o;
}

namespace {

nlohmann::json Levels(const Eigen::VectorXd& levels) {
  nlohmann::json out = nlohmann::json::array();
  for (Eigen::Index o = 0; o < levels.size(); ++o) {
    if (std::isfinite(levels[o])) {
      out.push_back(levels[o]);
    } else {
      out.push_back(nullptr);
    }
  }
  return out;
}

nlohmann::json ExperimentReportToJson(const ExperimentEstimate& r) {
  nlohmann::json e;
  e["id"] = r.id;
  e["method"] = std::string(EstimationMethodName(r.method));
  e["samples_used"] = r.samples_used;
  e["samples_skipped"] = r.samples_skipped;
  if (r.method == EstimationMethod::kPeriodic) {
    e["period_samples"] = r.period_samples;
    e["periods"] = r.periods;
    e["antiperiodic"] = r.antiperiodic;
    e["half_periods"] = r.half_periods;
    e["transient_periods"] = r.transient_periods;
    e["period_mismatch"] = r.period_mismatch;
    e["odd_multisine"] = r.odd_multisine;
    nlohmann::json bands = nlohmann::json::array();
    for (const DistortionBand& b : r.distortion) {
      bands.push_back({{"band_rad_s", {b.min_rad_s, b.max_rad_s}},
                       {"excited_lines", b.excited_lines},
                       {"odd_detection_lines", b.odd_detection_lines},
                       {"even_lines", b.even_lines},
                       {"excited_level", Levels(b.excited_level)},
                       {"odd_level", Levels(b.odd_level)},
                       {"even_level", Levels(b.even_level)},
                       {"noise_level", Levels(b.noise_level)}});
    }
    e["distortion"] = bands;
  } else {
    e["segment_samples"] = r.segment_samples;
    e["segments"] = r.segments;
    e["effective_segments"] = r.effective_segments;
  }
  e["usable_frequencies"] = r.usable_count;
  e["usable_band_rad_s"] = {r.usable_min_rad_s, r.usable_max_rad_s};
  return e;
}

}  // namespace

nlohmann::json EstimateReportToJson(const EstimatedResponse& estimate) {
  nlohmann::json out;
  out["summary"] = estimate.summary;
  out["outputs"] = estimate.data.outputs;  // the order of every level array
  nlohmann::json experiments = nlohmann::json::array();
  for (const ExperimentEstimate& r : estimate.experiments) experiments.push_back(ExperimentReportToJson(r));
  out["experiments"] = experiments;
  return out;
}

StatusOr<ExcitationRequest> ReadExcitationRequest(const nlohmann::json& request) {
  const JsonCursor root = JsonCursor::Root(request);
  if (!request.is_object()) return InvalidArgument("$", "the request must be a JSON object");
  root.ExpectOnlyKeys({"version", "signal", "band_rad_s", "sample_time_s", "samples_per_period",
                       "periods", "duration_s", "amplitude", "seed", "detection_group", "sweep",
                       "crest_factor_iterations", "input"});
  if (auto v = root.OptionalMember("version")) v->AsInteger(1, 1);
  ExcitationRequest out;
  ExcitationOptions& o = out.options;
  const std::string signal = root.Member("signal").AsEnum({"odd_multisine", "chirp"});
  o.signal = signal == "chirp" ? ExcitationSignal::kChirp : ExcitationSignal::kOddMultisine;
  const std::vector<double> band = root.Member("band_rad_s").AsNumberArray(NumberRule::Any(), 2, 2);
  if (band.size() == 2) {
    o.min_frequency_rad_s = band[0];
    o.max_frequency_rad_s = band[1];
  }
  o.sample_time_s = root.Member("sample_time_s").AsNumber(NumberRule::Positive());
  constexpr int64_t kMaxSamples = 100000000;
  if (auto v = root.OptionalMember("samples_per_period")) {
    o.samples_per_period = static_cast<int>(v->AsInteger(4, kMaxSamples));
  }
  if (auto v = root.OptionalMember("periods")) o.periods = static_cast<int>(v->AsInteger(1, 100000));
  if (auto v = root.OptionalMember("duration_s")) o.duration_s = v->AsNumber(NumberRule::Positive());
  if (auto v = root.OptionalMember("amplitude")) o.amplitude = v->AsNumber(NumberRule::Positive());
  if (auto v = root.OptionalMember("seed")) o.seed = static_cast<uint64_t>(v->AsInteger(0, int64_t{1} << 53));
  if (auto v = root.OptionalMember("detection_group")) {
    o.detection_group = static_cast<int>(v->AsInteger(0, 1000));
  }
  if (auto v = root.OptionalMember("sweep")) {
    if (o.signal != ExcitationSignal::kChirp) {
      v->Fail("only for a chirp");
    } else {
      o.sweep = v->AsEnum({"logarithmic", "linear"}) == "linear" ? ChirpSweep::kLinear
                                                                 : ChirpSweep::kLogarithmic;
    }
  }
  if (auto v = root.OptionalMember("crest_factor_iterations")) {
    o.crest_factor_iterations = static_cast<int>(v->AsInteger(0, 100000));
  }
  if (auto v = root.OptionalMember("input")) {
    out.input = v->AsString();
    if (root.ok() && (out.input.empty() || out.input == "t" ||
                      out.input.find_first_of(",; \t\r\n#\"") != std::string::npos)) {
      v->Fail("must be a non-empty column name other than t, without separators or quotes");
    }
  }
  RDESIGN_RETURN_IF_ERROR(root.status());
  if (Status valid = o.Validate(); !valid.ok()) {
    return InvalidArgument("$." + valid.field_path(), valid.message());
  }
  return out;
}

std::string ExcitationToCsv(const Excitation& excitation, const std::string& input) {
  std::ostringstream out;
  out.precision(17);
  out << "t," << input << "\n";
  for (Eigen::Index n = 0; n < excitation.u.size(); ++n) {
    out << n * excitation.sample_time_s << "," << excitation.u[n] << "\n";
  }
  return out.str();
}

nlohmann::json ExcitationReportToJson(const Excitation& excitation, const ExcitationOptions& options) {
  const double period_s = excitation.samples_per_period * excitation.sample_time_s;
  nlohmann::json out = {
      {"signal", options.signal == ExcitationSignal::kChirp ? "chirp" : "odd_multisine"},
      {"sample_time_s", excitation.sample_time_s},
      {"samples_per_period", excitation.samples_per_period},
      {"periods", excitation.periods},
      {"samples", excitation.u.size()},
      {"duration_s", excitation.u.size() * excitation.sample_time_s},
      {"peak", excitation.peak},
      {"rms", excitation.rms},
      {"crest_factor", excitation.crest_factor},
      {"line_spacing_rad_s", 2.0 * M_PI / period_s},
      {"excited_lines", excitation.excited_lines},
      {"excited_frequencies_rad_s", excitation.excited_frequencies_rad_s}};
  if (options.signal == ExcitationSignal::kOddMultisine) {
    out["detection_lines"] = excitation.detection_lines;
    out["line_amplitude"] = excitation.line_amplitude;
  }
  return out;
}

}  // namespace rdesign::identification
