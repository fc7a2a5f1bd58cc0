#include "rdesign/diagnosis/diagnosis_json.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <iomanip>
#include <limits>
#include <sstream>
#include <system_error>

#include "rdesign/arm/arm_json.h"
#include "rdesign/diagnosis/plant_nominals.h"
#include "rdesign/diagnosis/time_domain_check.h"
#include "rdesign/identification/timeseries_json.h"
#include "rdesign/io/json_cursor.h"
#include "rdesign/io/plot.h"
#include "rdesign/stewart/stewart_json.h"

namespace rdesign::diagnosis {
namespace {

// Payloads of the arm's model set when a request names none: 9 x {EI_lo, EI_hi} arms, a cheap
// envelope (placement's default of 33 is for its worst case over the set); a request may ask
// for up to 101.
constexpr int kDiagnosisArmGridPoints = 9;


using io::JsonCursor;
using io::NumberRule;
using nlohmann::json;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::vector<std::string> DefaultNames(const std::string& stem, size_t count) {
  if (count == 1) return {stem};
  std::vector<std::string> names;
  for (size_t k = 0; k < count; ++k) names.push_back(stem + std::to_string(k + 1));
  return names;
}

TransferFunction ReadTransferFunction(const JsonCursor& num_cursor, const JsonCursor& den_cursor) {
  const std::vector<double> num = num_cursor.AsNumberArray(NumberRule::Any(), 1);
  const std::vector<double> den = den_cursor.AsNumberArray(NumberRule::Any(), 1);
  if (!den_cursor.ok()) return {};
  bool zero = true;
  for (double d : den) zero = zero && d == 0.0;
  if (zero) {
    den_cursor.Fail("the denominator must not be zero");
    return {};
  }
  TransferFunction tf{Polynomial(num), Polynomial(den)};
  if (!tf.IsProper()) num_cursor.Fail("the transfer function must be proper (deg num <= deg den)");
  return tf;
}

// `{num, den}` (SISO) or `{matrix: [[{num, den}, ...], ...]}` in `object` (other keys are the
// caller's to check); nullopt after an error recorded in the cursor.
std::optional<TransferMatrix> ReadTransferMatrix(const JsonCursor& object) {
  std::optional<TransferMatrix> matrix;
  if (!object.Has("matrix")) {
    TransferFunction tf = ReadTransferFunction(object.Member("num"), object.Member("den"));
    if (!object.ok()) return std::nullopt;
    matrix.emplace(1, 1);
    matrix->at(0, 0) = tf;
    return matrix;
  }
  if (object.Has("num") || object.Has("den")) {
    object.Member("matrix").Fail("give either num/den (SISO) or matrix, not both");
    return std::nullopt;
  }
  const JsonCursor rows = object.Member("matrix");
  const size_t n_rows = rows.ExpectArraySize(1, 16);
  size_t n_cols = 0;
  for (size_t r = 0; r < n_rows && object.ok(); ++r) {
    const JsonCursor row = rows.Element(r);
    const size_t c_count = row.ExpectArraySize(1, 16);
    if (r == 0) {
      n_cols = c_count;
      matrix.emplace(static_cast<int>(n_rows), static_cast<int>(n_cols));
    } else if (c_count != n_cols) {
      row.Fail("every row must have " + std::to_string(n_cols) + " entries (got " +
               std::to_string(c_count) + ")");
    }
    for (size_t c = 0; c < c_count && object.ok(); ++c) {
      const JsonCursor entry = row.Element(c);
      entry.ExpectOnlyKeys({"num", "den"});
      TransferFunction tf = ReadTransferFunction(entry.Member("num"), entry.Member("den"));
      if (object.ok()) matrix->at(static_cast<int>(r), static_cast<int>(c)) = tf;
    }
  }
  if (!object.ok()) return std::nullopt;
  return matrix;
}

// The nominal; a transfer_function nominal's matrix also goes to `rational` (the closed-loop
// poles need it).
std::optional<NominalModel> ReadNominal(const JsonCursor& root,
                                        std::optional<TransferMatrix>* rational) {
  const JsonCursor nominal = root.Member("nominal");
  const std::string type =
      nominal.Member("type").AsEnum({"transfer_function", "stewart_dido", "flexible_arm"});
  const auto uncertainty = root.OptionalMember("uncertainty");
  if (!root.ok()) return std::nullopt;
  if (type == "transfer_function") {
    nominal.ExpectOnlyKeys({"type", "num", "den", "matrix", "inputs", "outputs", "outputs_measure"});
    std::optional<TransferMatrix> matrix = ReadTransferMatrix(nominal);
    if (!root.ok()) return std::nullopt;
    std::vector<std::string> outputs = DefaultNames("y", matrix->rows());
    std::vector<std::string> inputs = DefaultNames("u", matrix->cols());
    if (auto o = nominal.OptionalMember("outputs")) {
      outputs = o->AsStringArray(matrix->rows(), matrix->rows());
    }
    if (auto i = nominal.OptionalMember("inputs")) {
      inputs = i->AsStringArray(matrix->cols(), matrix->cols());
    }
    double relative = 0.0;
    if (uncertainty) {
      uncertainty->ExpectOnlyKeys({"relative"});
      relative = uncertainty->Member("relative").AsNumber(NumberRule{std::nullopt, 0.0, 1.0});
    }
    std::vector<bool> velocity_outputs;
    if (auto m = nominal.OptionalMember("outputs_measure")) {
      const int rows = static_cast<int>(matrix->rows());
      m->ExpectArraySize(rows, rows);
      for (int k = 0; k < rows && root.ok(); ++k) {
        velocity_outputs.push_back(m->Element(k).AsEnum({"position", "velocity"}) == "velocity");
      }
    }
    if (!root.ok()) return std::nullopt;
    *rational = matrix;
    NominalModel model = MakeTransferFunctionNominal(*matrix, outputs, inputs, relative);
    model.velocity_outputs = std::move(velocity_outputs);
    return model;
  }
  if (type == "stewart_dido") {
    const stewart::DidoPlant plant = stewart::ReadStewartPlant(nominal);
    std::optional<stewart::PerturbationSpec> spec;
    if (uncertainty) spec = stewart::ReadPerturbationSpec(*uncertainty);
    if (!root.ok()) return std::nullopt;
    return MakeStewartNominal(plant, spec);
  }
  // flexible_arm
  nominal.ExpectOnlyKeys({"type", "arm", "modes"});
  const arm::ArmParameters arm = arm::ReadFlexibleArm(nominal.Member("arm"));
  const int modes = static_cast<int>(nominal.Member("modes").AsInteger(1, 8));
  std::optional<arm::ArmUncertainty> range;
  if (uncertainty) {
    uncertainty->ExpectOnlyKeys({"tip_mass", "EI", "grid_points"});
    arm::ArmUncertainty u;
    u.tip_mass_lo = u.tip_mass_hi = arm.tip_mass;
    u.EI_lo = u.EI_hi = arm.EI;
    u.grid_points = kDiagnosisArmGridPoints;
    if (auto m = uncertainty->OptionalMember("tip_mass")) {
      std::tie(u.tip_mass_lo, u.tip_mass_hi) = arm::ReadInterval(*m, NumberRule::NonNegative());
    }
    if (auto e = uncertainty->OptionalMember("EI")) {
      std::tie(u.EI_lo, u.EI_hi) = arm::ReadInterval(*e, NumberRule::Positive());
    }
    if (auto g = uncertainty->OptionalMember("grid_points")) {
      u.grid_points = static_cast<int>(g->AsInteger(2, 101));
    }
    if (root.ok()) {
      if (Status s = u.Validate(arm); !s.ok()) {
        uncertainty->Fail(s.message());
        return std::nullopt;
      }
    }
    range = u;
  }
  if (!root.ok()) return std::nullopt;
  auto model = MakeArmNominal(arm, modes, range);
  if (!model.ok()) {
    nominal.Fail(model.status().message());
    return std::nullopt;
  }
  return *model;
}

std::string PoleText(std::complex<double> pole) {
  std::ostringstream out;
  out.precision(6);
  out << pole.real();
  if (pole.imag() != 0.0) out << (pole.imag() > 0 ? " + " : " - ") << std::abs(pole.imag()) << "j";
  return out.str();
}

struct Controller {
  TransferMatrix matrix;
  std::vector<std::complex<double>> closed_loop_poles;
};

// `loop.controller`: proper, shaped plant inputs x plant outputs, and stabilising the nominal
// loop; nullopt after an error recorded at the cursor (at `nominal_cursor` for the plant's).
std::optional<Controller> ReadStabilisingController(const JsonCursor& cursor,
                                                    const JsonCursor& nominal_cursor,
                                                    const TransferMatrix& plant) {
  cursor.ExpectOnlyKeys({"num", "den", "matrix"});
  std::optional<TransferMatrix> controller = ReadTransferMatrix(cursor);
  if (!controller) return std::nullopt;
  if (controller->rows() != plant.cols() || controller->cols() != plant.rows()) {
    cursor.Fail("the controller maps the " + std::to_string(plant.rows()) +
                " output error(s) to the " + std::to_string(plant.cols()) +
                " plant input(s): it must be " + std::to_string(plant.cols()) + " x " +
                std::to_string(plant.rows()) + " (got " + std::to_string(controller->rows()) +
                " x " + std::to_string(controller->cols()) + ")");
    return std::nullopt;
  }
  auto poles = ClosedLoopPoles(plant, *controller);
  if (!poles.ok()) {
    (poles.status().field_path() == "nominal" ? nominal_cursor : cursor)
        .Fail(poles.status().message());
    return std::nullopt;
  }
  if (!AllPolesStable(*poles)) {
    std::string unstable;
    for (const auto& p : *poles) {
      if (!AllPolesStable({p})) unstable += (unstable.empty() ? "" : ", ") + PoleText(p);
    }
    cursor.Fail("does not stabilise the nominal loop (unity feedback): closed-loop pole(s) at " +
                unstable + " (the roots of the closed-loop characteristic polynomial must have "
                "negative real parts)");
    return std::nullopt;
  }
  return Controller{std::move(*controller), std::move(*poles)};
}

// The references' names: `loop.references`, else "r" for one output and "r_<output>" for
// several; distinct.
std::vector<std::string> ReadReferences(const JsonCursor& loop, const NominalModel& nominal) {
  std::vector<std::string> names;
  for (const auto& output : nominal.outputs) {
    names.push_back(nominal.num_outputs() == 1 ? "r" : "r_" + output);
  }
  if (auto given = loop.OptionalMember("references")) {
    names = given->AsStringArray(nominal.outputs.size(), nominal.outputs.size());
    for (size_t k = 0; k < names.size() && loop.ok(); ++k) {
      for (size_t j = 0; j < k; ++j) {
        if (names[j] == names[k]) given->Element(k).Fail("repeats references[" + std::to_string(j) + "]");
      }
    }
  }
  return names;
}

// `loop`: the controller, checked to stabilise the nominal loop, and what the data are. For
// closed-loop data the loop goes into `nominal` (whose response stays the plant's). nullopt
// after an error recorded in the cursor.
std::optional<LoopReport> ReadLoop(const JsonCursor& loop, const JsonCursor& nominal_cursor,
                                   const std::optional<TransferMatrix>& plant,
                                   NominalModel* nominal) {
  loop.ExpectOnlyKeys({"controller", "measured", "references"});
  const std::string measured = loop.Member("measured").AsEnum({"closed_loop", "plant"});
  const JsonCursor controller_cursor = loop.Member("controller");
  if (!loop.ok()) return std::nullopt;
  if (!plant) {
    loop.Fail("a loop needs a transfer_function nominal: its closed-loop poles decide whether "
              "the controller stabilises it (the " + nominal->type +
              " nominal is known by its frequency response only)");
    return std::nullopt;
  }
  std::optional<Controller> controller =
      ReadStabilisingController(controller_cursor, nominal_cursor, *plant);
  if (!controller) return std::nullopt;
  LoopReport report{measured == "closed_loop", controller->closed_loop_poles};
  if (!report.closed_loop) {
    if (loop.Has("references")) loop.Member("references").Fail("only for closed_loop data");
    return loop.ok() ? std::optional<LoopReport>(report) : std::nullopt;
  }
  if (plant->rows() != plant->cols()) {
    loop.Member("measured").Fail("closed_loop data need a square plant (as many inputs as "
                                 "outputs); this one has " + std::to_string(plant->rows()) +
                                 " outputs and " + std::to_string(plant->cols()) + " inputs");
    return std::nullopt;
  }
  FeedbackLoop feedback;
  feedback.references = ReadReferences(loop, *nominal);
  if (!loop.ok()) return std::nullopt;
  auto shared = std::make_shared<const TransferMatrix>(std::move(controller->matrix));
  feedback.controller = [shared](double omega) { return shared->AtFrequency(omega); };
  nominal->loop = std::move(feedback);
  return report;
}

// Closed-loop data must carry the loop's channels as they are: every output and reference,
// in order (the loop cannot be cut to a subset of its channels).
Status CheckLoopChannels(const NominalModel& nominal, const FrequencyResponseData& data,
                         const std::string& base) {
  auto check = [&](const std::vector<std::string>& have, const std::vector<std::string>& want,
                   const std::string& key, const std::string& what) -> Status {
    std::string list;
    for (const auto& n : want) list += (list.empty() ? "" : ", ") + n;
    for (size_t k = 0; k < std::max(have.size(), want.size()); ++k) {
      if (k < have.size() && k < want.size() && have[k] == want[k]) continue;
      return InvalidArgument(base + "." + key + "[" + std::to_string(std::min(k, have.size())) + "]",
                             "closed-loop data need the " + what + " " + list +
                                 ", in this order");
    }
    return Status::Ok();
  };
  RDESIGN_RETURN_IF_ERROR(check(data.outputs, nominal.outputs, "outputs", "outputs"));
  return check(data.inputs, nominal.loop->references, "inputs", "references (loop.references)");
}

std::vector<std::string> SplitFields(const std::string& line) {
  std::vector<std::string> fields;
  std::string current;
  for (char ch : line) {
    if (ch == ',' || ch == ';' || ch == '\t' || ch == ' ') {
      if (!current.empty()) fields.push_back(current);
      current.clear();
    } else if (ch != '\r') {
      current.push_back(ch);
    }
  }
  if (!current.empty()) fields.push_back(current);
  return fields;
}

// Data files must be regular files of bounded size (a request must not make the process read
// a device, a FIFO or gigabytes).
constexpr std::uintmax_t kMaxDataFileBytes = 64u << 20;

bool InsideDirectory(const std::string& path, const std::string& directory) {
  if (directory == "/") return true;
  return path.size() > directory.size() && path.compare(0, directory.size(), directory) == 0 &&
         path[directory.size()] == '/';
}

std::optional<std::string> RealPath(const std::string& path) {
  char* resolved = ::realpath(path.c_str(), nullptr);
  if (resolved == nullptr) return std::nullopt;
  std::string out(resolved);
  std::free(resolved);
  return out;
}

// The bytes of the data file `file` (named at `file_cursor`), read as `access` allows; nullopt
// with the cursor's error otherwise. The one reader of data files: `run`, `validate` and the
// client's embedding all come here.
std::optional<std::string> ReadDataFile(const JsonCursor& file_cursor, const std::string& file,
                                        const DataFileAccess& access) {
  std::string path = file;
  bool inside_only = false;
  std::string directory;
  switch (access.mode) {
    case DataFileAccess::Mode::kAnyPath:
      break;
    case DataFileAccess::Mode::kRefuse:
      file_cursor.Fail(
          "this service reads no data files: embed the data in the request (the rdesign client "
          "does so; {\"file\": NAME, \"content\": BYTES}), or start rdesignd with --data-dir");
      return std::nullopt;
    case DataFileAccess::Mode::kInsideDirectory: {
      auto real_directory = RealPath(access.directory);
      if (!real_directory) {
        file_cursor.FailWithCode(StatusCode::kInternal,
                                 "the service's data directory cannot be resolved");
        return std::nullopt;
      }
      directory = *real_directory;
      if (!file.empty() && file[0] != '/') path = directory + "/" + file;
      // Not found and outside the directory read alike: no probing of the host's files.
      auto real = RealPath(path);
      if (!real || !InsideDirectory(*real, directory)) {
        file_cursor.Fail("\"" + file +
                         "\" is not a readable regular file inside the service's data directory "
                         "(relative paths are resolved against it)");
        return std::nullopt;
      }
      path = *real;
      inside_only = true;
      break;
    }
  }
  const std::string not_regular =
      "\"" + file +
      (inside_only ? "\" is not a readable regular file inside the service's data directory "
                     "(relative paths are resolved against it)"
                   : "\" is not a readable regular file (relative paths are resolved against the "
                     "working directory)");
  // O_NONBLOCK: opening a FIFO does not wait for a writer (fstat then refuses it). Inside the
  // data directory the resolved path has no symbolic link left, and none may appear since.
  const int fd =
      ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | (inside_only ? O_NOFOLLOW : 0));
  if (fd < 0) {
    file_cursor.Fail(not_regular);
    return std::nullopt;
  }
  struct FdCloser {
    int fd;
    ~FdCloser() { ::close(fd); }
  } closer{fd};
  struct stat info {};
  if (::fstat(fd, &info) != 0 || !S_ISREG(info.st_mode)) {
    file_cursor.Fail(not_regular);
    return std::nullopt;
  }
  if (static_cast<std::uintmax_t>(info.st_size) > kMaxDataFileBytes) {
    file_cursor.Fail("\"" + file + "\" is larger than 64 MiB");
    return std::nullopt;
  }
  if (inside_only) {
    // What was opened, not what the name meant a moment ago (a directory renamed meanwhile).
    auto opened = RealPath("/proc/self/fd/" + std::to_string(fd));
    if (opened && !InsideDirectory(*opened, directory)) {
      file_cursor.Fail(not_regular);
      return std::nullopt;
    }
  }
  std::string bytes;
  bytes.reserve(static_cast<size_t>(info.st_size));
  char buffer[1 << 16];
  while (true) {
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n == 0) break;
    if (n < 0) {
      if (errno == EINTR) continue;
      file_cursor.Fail("cannot read \"" + file + "\"");
      return std::nullopt;
    }
    bytes.append(buffer, static_cast<size_t>(n));
    if (bytes.size() > kMaxDataFileBytes) {
      file_cursor.Fail("\"" + file + "\" is larger than 64 MiB");
      return std::nullopt;
    }
  }
  return bytes;
}

// The data of a source that names a file: its embedded `content` if the client sent it (then
// no file is touched), else the file read as `access` allows.
std::optional<std::string> SourceBytes(const JsonCursor& m, const std::string& file,
                                       const DataFileAccess& access) {
  if (auto content = m.OptionalMember("content")) {
    std::string bytes = content->AsString();
    if (!m.ok()) return std::nullopt;
    if (bytes.size() > kMaxDataFileBytes) {
      content->Fail("is larger than 64 MiB");
      return std::nullopt;
    }
    return bytes;
  }
  return ReadDataFile(m.Member("file"), file, access);
}

// One measured source: a frequency response, or a logged run to estimate one from.
struct MeasuredPart {
  std::optional<FrequencyResponseData> frd;
  std::optional<identification::TimeSeries> log;
};

bool IsTimeSeriesFormat(const JsonCursor& m) {
  return m.IsObject() && m.Has("format") && m.Member("format").IsString() &&
         m.Member("format").AsString() == "timeseries/1";
}

// A logged run: inline timeseries/1 or its CSV form (`file` or `text`). Every error is in the
// cursors' sink.
std::optional<MeasuredPart> ReadTimeSeriesSource(const JsonCursor& m, const DataFileAccess& access) {
  const auto read_file = [&access](const JsonCursor& source, const std::string& file) {
    return SourceBytes(source, file, access);
  };
  auto series = m.Has("file") || m.Has("text")
                    ? identification::ReadTimeSeriesCsvSource(m, read_file)
                    : identification::ReadTimeSeries(m);
  if (!series.ok()) {
    if (m.ok()) m.Fail(series.status().ToString());  // a broken invariant of the reader
    return std::nullopt;
  }
  return MeasuredPart{std::nullopt, std::move(*series)};
}

// `{"file": PATH}`: an frd/1 or a timeseries/1 JSON file.
std::optional<MeasuredPart> ReadJsonFileSource(const JsonCursor& m, const std::string& file,
                                               const DataFileAccess& access) {
  m.ExpectOnlyKeys({"file", "content"});
  if (!m.ok()) return std::nullopt;
  auto bytes = SourceBytes(m, file, access);
  if (!bytes) return std::nullopt;
  auto doc = io::ParseJsonText(*bytes, file);
  if (!doc.ok()) {
    m.Member("file").Fail(doc.status().message());
    return std::nullopt;
  }
  const JsonCursor inner = JsonCursor::Root(*doc);
  MeasuredPart part;
  if (IsTimeSeriesFormat(inner)) {
    auto series = identification::ReadTimeSeries(inner);
    if (series.ok()) {
      // Named in messages as the file reference, then the path inside the file.
      for (size_t i = 0; i < series->experiments.size(); ++i) {
        series->experiments[i].source =
            m.ChildPath("file") + ":" + identification::ExperimentPath(*series, i);
      }
      part.log = std::move(*series);
    }
  } else {
    part.frd = io::ReadFrd(inner);
  }
  if (!inner.ok()) {
    m.Member("file").Fail("in \"" + file + "\" at " + inner.status().field_path() + ": " +
                          inner.status().message());
    return std::nullopt;
  }
  return part;
}

std::optional<MeasuredPart> ReadMeasuredSource(const JsonCursor& m,
                                               const DataFileAccess& access) {
  if (IsTimeSeriesFormat(m)) return ReadTimeSeriesSource(m, access);
  if (!m.IsObject()) {
    m.Fail("expected an frd/1 object, {\"file\": PATH} or a CSV source");
    return std::nullopt;
  }
  const bool is_csv_format =
      m.Has("format") && m.Member("format").IsString() && m.Member("format").AsString() == "csv";
  std::string file;
  if (m.Has("file")) file = m.Member("file").AsString();
  if (m.Has("content") && !m.Has("file")) {
    m.Member("content").Fail("holds the bytes of `file`: give the file's name too");
    return std::nullopt;
  }
  const bool csv =
      is_csv_format ||
      (!file.empty() && file.size() > 4 &&
       (file.substr(file.size() - 4) == ".csv" || file.substr(file.size() - 4) == ".CSV"));
  if (!m.ok()) return std::nullopt;
  if (csv) {
    m.ExpectOnlyKeys({"format", "file", "content", "text", "layout", "frequency_unit", "gain_unit",
                      "phase_unit", "input", "output", "amplitude"});
    CsvLayout layout;
    if (auto l = m.OptionalMember("layout")) {
      const std::string v = l->AsEnum({"auto", "rows", "columns"});
      layout.orientation = v == "rows"      ? CsvLayout::Orientation::kRows
                           : v == "columns" ? CsvLayout::Orientation::kColumns
                                            : CsvLayout::Orientation::kAuto;
    }
    if (auto f = m.OptionalMember("frequency_unit"))
      layout.frequency_in_hz = f->AsEnum({"rad/s", "hz"}) == "hz";
    if (auto g = m.OptionalMember("gain_unit"))
      layout.gain_in_db = g->AsEnum({"linear", "db"}) == "db";
    if (auto p = m.OptionalMember("phase_unit"))
      layout.phase_in_degrees = p->AsEnum({"rad", "deg"}) == "deg";
    if (auto i = m.OptionalMember("input")) layout.input = i->AsString();
    if (auto o = m.OptionalMember("output")) layout.output = o->AsString();
    if (auto a = m.OptionalMember("amplitude"))
      layout.amplitude = a->AsNumber(NumberRule::Positive());
    std::string text;
    std::string where;
    if (m.Has("text")) {
      if (!file.empty()) {
        m.Member("text").Fail("give either file or text, not both");
        return std::nullopt;
      }
      text = m.Member("text").AsString();
      where = m.ChildPath("text");
    } else {
      if (file.empty()) m.Member("file");  // records the missing key
      if (!m.ok()) return std::nullopt;
      auto bytes = SourceBytes(m, file, access);
      if (!bytes) return std::nullopt;
      text = std::move(*bytes);
      where = m.ChildPath("file");
    }
    if (!m.ok()) return std::nullopt;
    auto data = ParseGainPhaseCsv(text, layout, where);
    if (!data.ok()) {
      m.Fail(data.status().message());
      return std::nullopt;
    }
    return MeasuredPart{std::move(*data), std::nullopt};
  }
  if (!file.empty()) return ReadJsonFileSource(m, file, access);
  FrequencyResponseData data = io::ReadFrd(m);
  if (!m.ok()) return std::nullopt;
  return MeasuredPart{std::move(data), std::nullopt};
}

// Adds the logged run `part`, read at `where`, to `merged` (channels and sample time must
// agree); each experiment keeps the path it was read at.
void MergeLog(identification::TimeSeries part, const JsonCursor& where,
              std::optional<identification::TimeSeries>* merged) {
  for (size_t i = 0; i < part.experiments.size(); ++i) {
    part.experiments[i].source = identification::ExperimentPath(part, i);
  }
  if (!*merged) {
    *merged = std::move(part);
    return;
  }
  identification::TimeSeries& m = **merged;
  if (!where.Require(part.inputs == m.inputs && part.outputs == m.outputs,
                     "channels differ from those of measured[0]")) {
    return;
  }
  if (!where.Require(std::abs(part.sample_time_s - m.sample_time_s) <= 1e-9 * m.sample_time_s,
                     "sample time " + io::FormatNumber(part.sample_time_s) +
                         " s differs from measured[0]'s " + io::FormatNumber(m.sample_time_s) +
                         " s")) {
    return;
  }
  for (auto& e : part.experiments) m.experiments.push_back(std::move(e));
  m.units.insert(part.units.begin(), part.units.end());
}

// Measured data as read: frequency responses, or logged runs still to be estimated.
struct MeasuredData {
  FrequencyResponseData frd;
  std::optional<identification::TimeSeries> log;
};

// `measured` (or `validation`, the same forms): one source or an array of them.
std::optional<MeasuredData> ReadMeasured(const JsonCursor& m, const DataFileAccess& access) {
  if (!m.valid()) return std::nullopt;
  const bool array = m.IsArray();
  const size_t count = array ? m.ExpectArraySize(1, 64) : 1;
  std::optional<FrequencyResponseData> merged;
  std::optional<identification::TimeSeries> log;
  for (size_t k = 0; k < count && m.ok(); ++k) {
    const JsonCursor source = array ? m.Element(k) : m;
    auto part = ReadMeasuredSource(source, access);
    if (!part) return std::nullopt;
    if (!source.Require(k == 0 || part->log.has_value() == log.has_value(),
                        "mixes a logged run (timeseries/1) with frequency-response data: "
                        "estimate them apart")) {
      return std::nullopt;
    }
    if (part->log) {
      MergeLog(std::move(*part->log), source, &log);
      continue;
    }
    if (!merged) {
      merged = std::move(part->frd);
      continue;
    }
    if (part->frd->inputs != merged->inputs || part->frd->outputs != merged->outputs) {
      source.Fail("channels differ from those of measured[0]");
      return std::nullopt;
    }
    const auto& w = part->frd->frequencies_rad_s;
    if (w.size() != merged->frequencies_rad_s.size()) {
      source.Fail("has " + std::to_string(w.size()) + " frequencies, measured[0] has " +
                  std::to_string(merged->frequencies_rad_s.size()));
      return std::nullopt;
    }
    for (size_t i = 0; i < w.size(); ++i) {
      const double a = w[i];
      const double b = merged->frequencies_rad_s[i];
      if (std::abs(a - b) > 1e-9 * std::max(std::abs(a), std::abs(b))) {
        source.Fail("frequency " + std::to_string(i) + " differs from measured[0]");
        return std::nullopt;
      }
    }
    for (auto& e : part->frd->experiments) merged->experiments.push_back(std::move(e));
  }
  if (!m.ok()) return std::nullopt;
  MeasuredData out;
  if (log) {
    log->source = m.path();
    out.log = std::move(log);
  } else {
    out.frd = std::move(*merged);
  }
  return out;
}

// `validation`: logged runs on the data's channels, in their order.
StatusOr<identification::TimeSeries> ReadValidation(const JsonCursor& v,
                                                    const FrequencyResponseData& data,
                                                    const DataFileAccess& access) {
  auto read = ReadMeasured(v, access);
  RDESIGN_RETURN_IF_ERROR(v.status());
  if (!read || !read->log) {
    return InvalidArgument(v.path(), "must be logged runs (timeseries/1): the check simulates "
                                     "the models on their inputs");
  }
  const std::string base = v.IsArray() ? v.ElementPath(0) : v.path();
  if (read->log->inputs != data.inputs) {
    return InvalidArgument(base + ".inputs", "must be the data's inputs, in their order");
  }
  if (read->log->outputs != data.outputs) {
    return InvalidArgument(base + ".outputs", "must be the data's outputs, in their order");
  }
  return std::move(*read->log);
}

DiagnosisOptions ReadOptions(const JsonCursor& root) {
  DiagnosisOptions options;
  const auto o = root.OptionalMember("options");
  if (!o) return options;
  // "estimation" (a logged run's frequency-response estimate) is read with the data.
  o->ExpectOnlyKeys({"effects", "split", "gap_threshold_sigma", "min_band_points",
                     "assumed_noise_relative", "noise_floor_fraction", "huber_scale_sigma",
                     "min_shrink_pct", "ambiguity_delta_bic", "max_iterations", "min_snr",
                     "max_effects", "estimation"});
  if (auto e = o->OptionalMember("effects")) {
    const std::vector<std::string> names = e->AsStringArray(1, 32);
    for (size_t k = 0; k < names.size() && root.ok(); ++k) {
      auto effect = EffectFromName(names[k]);
      if (!effect) {
        std::string known;
        for (Effect x : AllEffects())
          known += (known.empty() ? "" : ", ") + std::string(EffectName(x));
        e->Element(k).Fail("unknown effect \"" + names[k] + "\" (known: " + known + ")");
        break;
      }
      for (Effect seen : options.effects) {
        if (seen == *effect) e->Element(k).Fail("effect \"" + names[k] + "\" is listed twice");
      }
      options.effects.push_back(*effect);
    }
  }
  if (auto s = o->OptionalMember("split")) {
    s->ExpectOnlyKeys({"method", "holdout_fraction", "seed", "cv_folds"});
    if (auto m = s->OptionalMember("method")) {
      const std::string method = m->AsEnum({"interleaved", "random", "block"});
      options.split = method == "random"  ? SplitMethod::kRandom
                      : method == "block" ? SplitMethod::kBlock
                                          : SplitMethod::kInterleaved;
    }
    if (auto f = s->OptionalMember("holdout_fraction"))
      options.holdout_fraction = f->AsNumber(NumberRule::Between(0.1, 0.5));
    if (auto k = s->OptionalMember("cv_folds"))
      options.cv_folds = static_cast<int>(k->AsInteger(2, 10));
    if (auto seed = s->OptionalMember("seed"))
      options.seed = static_cast<uint64_t>(seed->AsInteger(0, int64_t{1} << 53));
  }
  if (auto v = o->OptionalMember("gap_threshold_sigma"))
    options.gap_threshold_sigma = v->AsNumber(NumberRule::Positive());
  if (auto v = o->OptionalMember("min_band_points"))
    options.min_band_points = static_cast<int>(v->AsInteger(1, 1000));
  if (auto v = o->OptionalMember("assumed_noise_relative")) {
    options.assumed_noise_relative = v->AsNumber(NumberRule{0.0, std::nullopt, 1.0, std::nullopt});
  }
  if (auto v = o->OptionalMember("noise_floor_fraction")) {
    options.noise_floor_fraction = v->AsNumber(NumberRule{std::nullopt, 0.0, 1.0, std::nullopt});
  }
  if (auto v = o->OptionalMember("huber_scale_sigma"))
    options.huber_scale_sigma = v->AsNumber(NumberRule::Positive());
  if (auto v = o->OptionalMember("min_shrink_pct")) {
    options.min_shrink_pct = v->AsNumber(NumberRule{0.0, std::nullopt, 100.0, std::nullopt});
  }
  if (auto v = o->OptionalMember("ambiguity_delta_bic"))
    options.ambiguity_delta_bic = v->AsNumber(NumberRule::NonNegative());
  if (auto v = o->OptionalMember("min_snr"))
    options.min_snr = v->AsNumber(NumberRule::NonNegative());
  if (auto v = o->OptionalMember("max_iterations"))
    options.max_iterations = static_cast<int>(v->AsInteger(1, 10000));
  if (auto v = o->OptionalMember("max_effects"))
    options.max_effects = static_cast<int>(v->AsInteger(1, 3));
  if (root.ok()) {
    if (Status s = options.Validate(); !s.ok()) o->Member(s.field_path()).Fail(s.message());
  }
  return options;
}

json ComplexArrays(const std::vector<Eigen::MatrixXcd>& values, int r, int c) {
  json re = json::array();
  json im = json::array();
  for (const auto& m : values) {
    re.push_back(m(r, c).real());
    im.push_back(m(r, c).imag());
  }
  return json{{"re", re}, {"im", im}};
}

json LoopToJson(const LoopReport& loop, const NominalModel& nominal) {
  json poles = json::array();
  for (const auto& p : loop.poles) poles.push_back({{"re", p.real()}, {"im", p.imag()}});
  json out{{"measured", loop.closed_loop ? "closed_loop" : "plant"},
           {"plant_inputs", nominal.inputs},
           {"closed_loop_poles", poles}};
  if (nominal.loop) out["references"] = nominal.loop->references;
  return out;
}

json Finite(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// Per experiment the fit before (nominal) and after (augmented) per output, and the traces
// for the plot (every sample up to 4000, else evenly decimated: a plot, not the data).
json TimeDomainCheckToJson(const TimeDomainCheck& check, const DiagnoseRequest& request) {
  constexpr Eigen::Index kMaxPlotted = 4000;
  json experiments = json::array();
  for (const auto& e : check.experiments) {
    const Eigen::Index n = e.measured.rows();
    const Eigen::Index step = std::max<Eigen::Index>(1, (n + kMaxPlotted - 1) / kMaxPlotted);
    json outputs = json::array();
    for (Eigen::Index c = 0; c < e.measured.cols(); ++c) {
      json t = json::array(), measured = json::array(), nominal = json::array(),
           augmented = json::array();
      for (Eigen::Index i = 0; i < n; i += step) {
        t.push_back(i * check.sample_time_s);
        measured.push_back(e.measured(i, c));
        nominal.push_back(e.nominal(i, c));
        if (e.augmented.size() > 0) augmented.push_back(e.augmented(i, c));
      }
      json o = {{"output", request.nominal.outputs[c]},
                {"nrmse_nominal_pct", Finite(e.nrmse_nominal_pct[c])},
                {"nrmse_augmented_pct",
                 e.nrmse_augmented_pct.size() > 0 ? Finite(e.nrmse_augmented_pct[c]) : json(nullptr)},
                {"plot", {{"t_s", t}, {"measured", measured}, {"nominal", nominal}}}};
      if (e.augmented.size() > 0) o["plot"]["augmented"] = augmented;
      outputs.push_back(std::move(o));
    }
    experiments.push_back({{"id", e.id},
                           {"amplitude", Finite(e.amplitude)},
                           {"simulation", e.periodic ? "periodic_steady_state" : "from_rest"},
                           {"period_samples", e.periodic ? json(e.period_samples) : json(nullptr)},
                           {"samples", n},
                           {"outputs", std::move(outputs)}});
  }
  return {{"sample_time_s", check.sample_time_s}, {"experiments", std::move(experiments)}};
}

json ParametersToJson(const std::vector<FittedParameter>& parameters) {
  json out = json::array();
  for (const auto& p : parameters) {
    out.push_back({{"name", p.name},
                   {"unit", p.unit},
                   {"value", Finite(p.value)},
                   {"std_error", Finite(p.std_error)}});
  }
  return out;
}

json EffectsToJson(const std::vector<VerdictEffect>& effects) {
  json out = json::array();
  for (const auto& e : effects) {
    json equivalents = json::array();
    for (const auto& at : e.equivalents) {
      equivalents.push_back({{"where", at.where}, {"parameters", ParametersToJson(at.parameters)}});
    }
    out.push_back({{"effect", e.effect},
                   {"variant", e.variant},
                   {"where", e.where},
                   {"parameters", ParametersToJson(e.parameters)},
                   {"shrink_pct", e.shrink_pct},
                   {"equivalents", std::move(equivalents)}});
  }
  return out;
}

json VerdictToJson(const Verdict& v) {
  json out;
  out["status"] = std::string(VerdictStatusName(v.status));
  out["effect"] = v.effect;
  out["where"] = v.where;
  out["effects"] = EffectsToJson(v.effects);
  json alternatives = json::array();
  for (const auto& a : v.alternatives) alternatives.push_back(EffectsToJson(a));
  out["alternatives"] = alternatives;
  out["shrink_pct"] = v.shrink_pct;
  out["block_split_shrink_pct"] = v.block_shrink_pct;
  out["evidence"] = {{"gap_peak_sigma", Finite(v.evidence.gap_peak_sigma)},
                     {"accept_ratio", Finite(v.evidence.accept_ratio)},
                     {"refused_ratio", Finite(v.evidence.refused_ratio)},
                     {"residual_peak_sigma", Finite(v.evidence.residual_peak_sigma)}};
  out["confidence"] = v.confidence;
  out["contenders"] = v.contenders;
  out["reason"] = v.reason;
  out["search_notes"] = v.search_notes;
  return out;
}

}  // namespace

StatusOr<FrequencyResponseData> ParseGainPhaseCsv(std::string_view text, const CsvLayout& layout,
                                                  const std::string& path) {
  std::vector<std::vector<double>> table;
  std::vector<int> line_numbers;
  std::istringstream in{std::string(text)};
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    const auto fields = SplitFields(line);
    if (fields.empty()) continue;
    std::vector<double> row;
    bool numeric = true;
    for (size_t k = 0; k < fields.size(); ++k) {
      char* end = nullptr;
      const double v = std::strtod(fields[k].c_str(), &end);
      if (end == fields[k].c_str() || *end != '\0') {
        numeric = false;
        break;
      }
      if (!std::isfinite(v)) {
        return InvalidArgument(path, "line " + std::to_string(line_number) + ", entry " +
                                         std::to_string(k + 1) + ": not a finite number (\"" +
                                         fields[k] + "\")");
      }
      row.push_back(v);
    }
    if (!numeric) {
      if (table.empty()) continue;  // a header line
      return InvalidArgument(path, "line " + std::to_string(line_number) + ": not numeric");
    }
    table.push_back(row);
    line_numbers.push_back(line_number);
  }
  if (table.empty()) return InvalidArgument(path, "no numeric data");
  CsvLayout::Orientation orientation = layout.orientation;
  if (orientation == CsvLayout::Orientation::kAuto) {
    orientation = (table.size() == 3 && table[0].size() > 3) ? CsvLayout::Orientation::kRows
                                                             : CsvLayout::Orientation::kColumns;
  }
  std::vector<double> f, g, p;
  if (orientation == CsvLayout::Orientation::kRows) {
    if (table.size() != 3) {
      return InvalidArgument(path,
                             "the row layout needs exactly 3 rows (frequency, gain, phase), got " +
                                 std::to_string(table.size()));
    }
    if (table[1].size() != table[0].size() || table[2].size() != table[0].size()) {
      return InvalidArgument(
          path, "rows have different lengths (" + std::to_string(table[0].size()) + ", " +
                    std::to_string(table[1].size()) + ", " + std::to_string(table[2].size()) + ")");
    }
    f = table[0];
    g = table[1];
    p = table[2];
  } else {
    for (size_t k = 0; k < table.size(); ++k) {
      if (table[k].size() != 3) {
        return InvalidArgument(path, "line " + std::to_string(line_numbers[k]) +
                                         ": expected 3 columns (frequency, gain, phase), got " +
                                         std::to_string(table[k].size()));
      }
      f.push_back(table[k][0]);
      g.push_back(table[k][1]);
      p.push_back(table[k][2]);
    }
  }
  for (size_t k = 0; k < f.size(); ++k) {
    if (!(f[k] > 0.0))
      return InvalidArgument(path, "frequency " + std::to_string(k + 1) + " must be > 0");
    if (!layout.gain_in_db && !(g[k] >= 0.0)) {
      return InvalidArgument(path, "gain " + std::to_string(k + 1) + " must be >= 0 (linear gain)");
    }
  }
  // Repeats: adjacent (f1 f1 f2 f2 ...) or whole sweeps one after another.
  const double tol = 1e-9;
  auto same = [tol](double a, double b) { return std::abs(a - b) <= tol * std::max(a, b); };
  std::vector<double> unique;
  std::vector<std::vector<size_t>> occurrences;
  bool adjacent = true;
  for (size_t k = 0; k < f.size(); ++k) {
    if (!unique.empty() && same(f[k], unique.back())) {
      occurrences.back().push_back(k);
    } else if (unique.empty() || f[k] > unique.back()) {
      unique.push_back(f[k]);
      occurrences.push_back({k});
    } else {
      adjacent = false;
      break;
    }
  }
  if (!adjacent) {
    // Sweeps: the first sweep runs until the frequency first drops.
    size_t sweep = 1;
    while (sweep < f.size() && f[sweep] > f[sweep - 1] && !same(f[sweep], f[sweep - 1])) ++sweep;
    if (f.size() % sweep != 0) {
      return InvalidArgument(path, "frequencies must increase (entry " + std::to_string(sweep + 1) +
                                       " is not above entry " + std::to_string(sweep) +
                                       " and the data are not whole repeated sweeps)");
    }
    unique.assign(f.begin(), f.begin() + sweep);
    occurrences.assign(sweep, {});
    for (size_t k = 0; k < f.size(); ++k) {
      if (!same(f[k], unique[k % sweep])) {
        return InvalidArgument(path, "frequencies must increase (entry " + std::to_string(k + 1) +
                                         ": " + io::FormatNumber(f[k]) +
                                         " breaks the repeated sweep)");
      }
      occurrences[k % sweep].push_back(k);
    }
  }
  const size_t repeats = occurrences.front().size();
  for (size_t i = 0; i < unique.size(); ++i) {
    if (occurrences[i].size() != repeats) {
      return InvalidArgument(path, "frequency " + io::FormatNumber(unique[i]) + " appears " +
                                       std::to_string(occurrences[i].size()) +
                                       " times, the first " + std::to_string(repeats) +
                                       " (every frequency needs the same repeats)");
    }
  }
  if (unique.size() < 2) return InvalidArgument(path, "needs at least 2 distinct frequencies");
  FrequencyResponseData data;
  data.inputs = {layout.input};
  data.outputs = {layout.output};
  const double f_scale = layout.frequency_in_hz ? 2.0 * 3.14159265358979323846 : 1.0;
  for (double w : unique) data.frequencies_rad_s.push_back(w * f_scale);
  for (size_t k = 0; k < repeats; ++k) {
    FrdExperiment e;
    e.id = "repeat" + std::to_string(k + 1);
    e.amplitude = layout.amplitude;
    for (size_t i = 0; i < unique.size(); ++i) {
      const size_t idx = occurrences[i][k];
      const double gain = layout.gain_in_db ? std::pow(10.0, g[idx] / 20.0) : g[idx];
      const double phase =
          layout.phase_in_degrees ? p[idx] * 3.14159265358979323846 / 180.0 : p[idx];
      Eigen::MatrixXcd m(1, 1);
      m(0, 0) = std::polar(gain, phase);
      e.response.push_back(m);
    }
    data.experiments.push_back(std::move(e));
  }
  return data;
}

StatusOr<DiagnoseRequest> ReadDiagnoseRequest(const nlohmann::json& request,
                                              const DataFileAccess& access) {
  const JsonCursor root = JsonCursor::Root(request);
  if (!request.is_object()) return InvalidArgument("$", "the request must be a JSON object");
  root.ExpectOnlyKeys(
      {"version", "nominal", "uncertainty", "loop", "measured", "validation", "options"});
  if (auto v = root.OptionalMember("version")) v->AsInteger(1, 1);
  RDESIGN_RETURN_IF_ERROR(root.status());
  std::optional<TransferMatrix> rational;
  auto nominal = ReadNominal(root, &rational);
  RDESIGN_RETURN_IF_ERROR(root.status());
  DiagnoseRequest out;
  if (auto loop = root.OptionalMember("loop")) {
    out.loop = ReadLoop(*loop, root.Member("nominal"), rational, &*nominal);
  }
  RDESIGN_RETURN_IF_ERROR(root.status());
  auto read = ReadMeasured(root.Member("measured"), access);
  RDESIGN_RETURN_IF_ERROR(root.status());
  DiagnosisOptions options = ReadOptions(root);
  RDESIGN_RETURN_IF_ERROR(root.status());
  const JsonCursor m = root.Member("measured");
  if (read->log) {
    identification::EstimationOptions estimation;
    const auto options_cursor = root.OptionalMember("options");
    if (auto o = options_cursor ? options_cursor->OptionalMember("estimation") : std::nullopt) {
      RDESIGN_ASSIGN_OR_RETURN(estimation, identification::ReadEstimationOptions(*o));
    }
    RDESIGN_ASSIGN_OR_RETURN(out.estimate, identification::EstimateFrequencyResponse(
                                               *read->log, estimation, RunControl{}));
    read->frd = out.estimate->data;
  }
  const FrequencyResponseData* measured = &read->frd;
  const std::string base = m.IsArray() ? m.ElementPath(0) : m.path();
  StatusOr<NominalModel> selected = *nominal;
  if (nominal->loop) {
    RDESIGN_RETURN_IF_ERROR(CheckLoopChannels(*nominal, *measured, base));
  } else {
    selected = SelectChannels(*nominal, measured->outputs, measured->inputs);
  }
  if (!selected.ok()) {
    return InvalidArgument(base + "." + selected.status().field_path(),
                           selected.status().message());
  }
  if (Status s = CheckMeasuredData(*selected, *measured); !s.ok()) {
    if (read->log) {
      return InvalidArgument(m.path(), "the frequency response estimated from the log (" +
                                           out.estimate->summary + "): " + s.field_path() + " " +
                                           s.message());
    }
    return InvalidArgument(m.path() + "." + s.field_path(), s.message());
  }
  if (auto v = root.OptionalMember("validation")) {
    RDESIGN_ASSIGN_OR_RETURN(out.validation, ReadValidation(*v, *measured, access));
  }
  out.nominal = std::move(*selected);
  out.measured = std::move(read->frd);
  out.options = options;
  out.measured_source = m.IsObject() && m.Has("file") ? m.Member("file").AsString() : "inline";
  return out;
}

Status ValidateDiagnoseRequest(const nlohmann::json& request, const DataFileAccess& access) {
  return ReadDiagnoseRequest(request, access).status();
}

StatusOr<nlohmann::json> EmbedDataFiles(const nlohmann::json& request,
                                        const DataFileAccess& access) {
  nlohmann::json out = request;
  if (!request.is_object()) return out;
  const JsonCursor root = JsonCursor::Root(request);
  auto embed = [&](const JsonCursor& source, nlohmann::json& target) {
    // Anything that is not a well-formed file reference is left to the validation.
    if (!source.IsObject() || !source.Has("file") || source.Has("content")) return;
    const JsonCursor file = source.Member("file");
    if (!file.IsString()) return;
    auto bytes = ReadDataFile(file, file.AsString(), access);
    if (!bytes) return;
    try {
      (void)nlohmann::json(*bytes).dump();  // JSON strings carry UTF-8 only
    } catch (const nlohmann::json::exception&) {
      file.Fail("\"" + file.AsString() +
                "\" is not UTF-8 text and cannot be embedded in a request");
      return;
    }
    target["content"] = std::move(*bytes);
  };
  for (const char* key : {"measured", "validation"}) {
    if (!request.contains(key)) continue;
    const JsonCursor sources = root.Member(key);
    if (sources.IsArray()) {
      for (size_t k = 0; k < sources.Size() && root.ok(); ++k) {
        embed(sources.Element(k), out[key][k]);
      }
    } else {
      embed(sources, out[key]);
    }
  }
  RDESIGN_RETURN_IF_ERROR(root.status());
  return out;
}

nlohmann::json DiagnosisResultToJson(const DiagnosisResult& result,
                                     const DiagnoseRequest& request) {
  const NominalModel& nominal = request.nominal;
  json out;
  out["schema"] = "rdesign/diagnosis-result/1";
  out["summary"] = result.summary;
  out["nominal_type"] = nominal.type;
  out["inputs"] = nominal.data_inputs();
  if (request.loop) out["loop"] = LoopToJson(*request.loop, nominal);
  out["outputs"] = nominal.outputs;
  out["measured_source"] = request.measured_source;
  if (request.estimate) {
    out["measured_estimate"] = identification::EstimateReportToJson(*request.estimate);
  }
  json gap;
  json channels = json::array();
  for (const auto& ch : result.gap.channels) {
    json c;
    c["output"] = nominal.outputs[ch.output];
    c["input"] = nominal.data_inputs()[ch.input];
    json bands = json::array();
    for (const auto& b : ch.bands) {
      bands.push_back({{"omega_lo_rad_s", b.omega_lo_rad_s},
                       {"omega_hi_rad_s", b.omega_hi_rad_s},
                       {"omega_peak_rad_s", b.omega_peak_rad_s},
                       {"peak_relative_excess", b.peak_relative_excess},
                       {"peak_excess_sigma", b.peak_excess_sigma},
                       {"points", b.points}});
    }
    c["bands"] = bands;
    json residual = json::array();
    for (const auto& b : ch.residual_bands) {
      residual.push_back({{"omega_lo_rad_s", b.omega_lo_rad_s},
                          {"omega_hi_rad_s", b.omega_hi_rad_s},
                          {"peak_relative_excess", b.peak_relative_excess},
                          {"peak_excess_sigma", b.peak_excess_sigma},
                          {"points", b.points}});
    }
    c["residual_bands_after_verdict"] = residual;
    double max_rel = 0.0;
    for (double v : ch.relative_error) max_rel = std::max(max_rel, v);
    c["max_relative_error"] = max_rel;
    // Bands where the measurement is at its noise floor (no gap can be claimed there unless the
    // model predicts more than was measured).
    json floor_bands = json::array();
    for (size_t i = 0; i < ch.at_noise_floor.size();) {
      if (!ch.at_noise_floor[i]) {
        ++i;
        continue;
      }
      size_t j = i;
      while (j + 1 < ch.at_noise_floor.size() && ch.at_noise_floor[j + 1]) ++j;
      floor_bands.push_back({{"omega_lo_rad_s", result.frequencies_rad_s[i]},
                             {"omega_hi_rad_s", result.frequencies_rad_s[j]},
                             {"points", j - i + 1}});
      i = j + 1;
    }
    c["noise_floor_bands"] = floor_bands;
    gap["channels"].push_back(c);
    channels.push_back(c);
  }
  gap["channels"] = channels;
  gap["noise_from_repeats"] = result.gap.noise_from_repeats;
  gap["amplitude_groups"] = result.gap.amplitude_groups;
  gap["amplitude_dependent"] = result.gap.amplitude_dependent;
  gap["amplitude_dependent_fraction"] = result.gap.amplitude_dependent_fraction;
  gap["overall_relative_error_before"] = result.gap.overall_relative_error;
  gap["frequencies_in_gap"] = result.gap.frequencies_in_gap;
  out["gap"] = gap;
  json ranking = json::array();
  for (const auto& f : result.ranking) {
    json item;
    item["effect"] = std::string(EffectName(f.effect));
    item["applicable"] = f.applicable;
    if (!f.applicable) {
      item["skipped_reason"] = f.skipped_reason;
      ranking.push_back(item);
      continue;
    }
    item["variant"] = f.variant;
    item["where"] = f.where;
    item["parameters"] = ParametersToJson(f.parameters);
    item["num_parameters"] = f.num_parameters;
    item["heldout_error_before"] = f.heldout_before;
    item["heldout_error_after"] = f.heldout_after;
    item["shrink_pct"] = f.shrink_pct;
    item["bic"] = f.bic;
    item["aic"] = f.aic;
    item["training_chi2"] = f.training_cost;
    item["validation_chi2"] = Finite(f.validation_cost);  // null: not shortlisted
    item["converged"] = f.converged;
    ranking.push_back(item);
  }
  out["ranking"] = ranking;
  out["verdict"] = VerdictToJson(result.verdict);
  json search = json::array();
  for (const auto& step : result.search) {
    json candidates = json::array();
    for (const auto& c : step.candidates) {
      candidates.push_back({{"effect", c.effect},
                            {"variant", c.variant},
                            {"where", c.where},
                            {"bic", Finite(c.bic)},
                            {"cv", Finite(c.cv)},
                            {"chosen", c.chosen}});
    }
    search.push_back({{"cv_before", step.cv_before},
                      {"required_drop", step.required_drop},
                      {"candidates", candidates}});
  }
  out["search"] = search;
  out["interpretation"] = result.interpretation;
  // Plot data (artefacts are drawn from the result alone).
  json plot;
  plot["frequencies_rad_s"] = result.frequencies_rad_s;
  json heldout = json::array();
  json folds = json::array();
  for (int f : result.fold) {
    heldout.push_back(f < 0);
    folds.push_back(f < 0 ? std::string("test") : "cv" + std::to_string(f + 1));
  }
  plot["heldout"] = heldout;
  plot["fold"] = folds;
  plot["step_labels"] = result.step_labels;
  json per_channel = json::array();
  for (const auto& ch : result.gap.channels) {
    json c;
    c["output"] = nominal.outputs[ch.output];
    c["input"] = nominal.data_inputs()[ch.input];
    c["nominal"] = ComplexArrays(result.nominal, ch.output, ch.input);
    c["excess_sigma"] = ch.excess_sigma;
    json groups = json::array();
    for (size_t g = 0; g < result.measured.size(); ++g) {
      json grp;
      grp["amplitude"] = Finite(result.group_amplitudes[g]);
      grp["measured"] = ComplexArrays(result.measured[g], ch.output, ch.input);
      if (!result.steps.empty()) {
        grp["augmented"] = ComplexArrays(result.steps.back()[g], ch.output, ch.input);
        json steps = json::array();
        for (const auto& step : result.steps) {
          steps.push_back(ComplexArrays(step[g], ch.output, ch.input));
        }
        grp["steps"] = steps;
      }
      groups.push_back(grp);
    }
    c["groups"] = groups;
    per_channel.push_back(c);
  }
  plot["channels"] = per_channel;
  plot["gap_threshold_sigma"] = request.options.gap_threshold_sigma;
  out["plot_data"] = plot;
  return out;
}

StatusOr<nlohmann::json> RunDiagnoseRequest(const nlohmann::json& request,
                                            const RunControl& control) {
  RDESIGN_ASSIGN_OR_RETURN(DiagnoseRequest parsed,
                           ReadDiagnoseRequest(request, control.data_files));
  const DiagnosisResult result = Diagnose(parsed.nominal, parsed.measured, parsed.options, control);
  if (!result.is_success()) {
    const Status& s = result.status;
    if (s.code() == StatusCode::kInvalidArgument && !s.field_path().empty() &&
        s.field_path()[0] != '$') {
      return Status(s.code(), s.message(), "$." + s.field_path());
    }
    return s;
  }
  json out = DiagnosisResultToJson(result, parsed);
  if (parsed.validation) {
    auto check = CheckInTimeDomain(result, *parsed.validation);
    if (!check.ok()) return check.status();
    out["time_domain_check"] = TimeDomainCheckToJson(*check, parsed);
  }
  return out;
}

namespace {

std::string SafeName(std::string name) {
  for (char& c : name) {
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  }
  return name;
}

// One figure per validation experiment: measured, nominal and augmented output against time,
// a panel per output, the fits in the panel titles.
StatusOr<std::vector<std::filesystem::path>> WriteTimeDomainFigures(
    const json& check, const std::filesystem::path& directory, const std::string& stem) {
  std::vector<std::filesystem::path> files;
  for (const auto& e : check.at("experiments")) {
    io::Figure figure;
    figure.title = "Time-domain check on " + e.at("id").get<std::string>() + " (" +
                   e.at("simulation").get<std::string>() + ")";
    std::replace(figure.title.begin(), figure.title.end(), '_', ' ');  // gnuplot would subscript
    figure.height_px_per_panel = 300;
    for (const auto& o : e.at("outputs")) {
      const json& plot = o.at("plot");
      const auto t = plot.at("t_s").get<std::vector<double>>();
      auto fit = [](const json& v) {
        if (v.is_null()) return std::string("-");
        std::ostringstream text;
        text << std::fixed << std::setprecision(2) << v.get<double>();
        return text.str();
      };
      io::Panel panel{o.at("output").get<std::string>() + ": NRMSE nominal " +
                          fit(o.at("nrmse_nominal_pct")) + " %, augmented " +
                          fit(o.at("nrmse_augmented_pct")) + " %",
                      "t [s]", o.at("output").get<std::string>(), false, false, {}, {}, {}, false};
      panel.series.push_back({"measured", t, plot.at("measured").get<std::vector<double>>(), "lines", "#000000", 1});
      panel.series.push_back({"nominal", t, plot.at("nominal").get<std::vector<double>>(), "lines", "#d62728", 1});
      if (plot.contains("augmented")) {
        panel.series.push_back({"augmented", t, plot.at("augmented").get<std::vector<double>>(), "lines", "#2ca02c", 1});
      }
      figure.panels.push_back(std::move(panel));
    }
    RDESIGN_ASSIGN_OR_RETURN(
        auto file, io::RenderFigure(figure, directory, stem + "-time-" + SafeName(e.at("id").get<std::string>())));
    files.push_back(file);
  }
  return files;
}

}  // namespace

StatusOr<std::vector<std::filesystem::path>> WriteDiagnosisArtifacts(
    const nlohmann::json& request, const nlohmann::json& result,
    const std::filesystem::path& directory, const std::string& stem) {
  std::vector<std::filesystem::path> files;
  if (!result.contains("plot_data")) return InvalidArgument("$", "the result has no plot_data");
  try {
    const json& plot = result.at("plot_data");
    const std::vector<double> w = plot.at("frequencies_rad_s").get<std::vector<double>>();
    const double threshold = plot.value("gap_threshold_sigma", 4.0);
    auto magnitude = [](const json& c) {
      std::vector<double> out;
      const auto re = c.at("re").get<std::vector<double>>();
      const auto im = c.at("im").get<std::vector<double>>();
      for (size_t i = 0; i < re.size(); ++i)
        out.push_back(std::max(std::hypot(re[i], im[i]), 1e-300));
      return out;
    };
    auto phase_deg = [](const json& c) {
      std::vector<double> out;
      const auto re = c.at("re").get<std::vector<double>>();
      const auto im = c.at("im").get<std::vector<double>>();
      double previous = 0.0;
      for (size_t i = 0; i < re.size(); ++i) {
        double p = std::atan2(im[i], re[i]) * 180.0 / 3.14159265358979323846;
        if (i > 0) {
          while (p - previous > 180.0) p -= 360.0;
          while (p - previous < -180.0) p += 360.0;
        }
        previous = p;
        out.push_back(p);
      }
      return out;
    };
    const std::vector<std::string> labels =
        plot.value("step_labels", std::vector<std::string>{});
    static const char* kStepColours[] = {"#9467bd", "#ff7f0e", "#17becf"};
    io::Figure gap_map;
    gap_map.title = "Gap map: excess over the model set in noise standard deviations";
    gap_map.height_px_per_panel = 220;
    for (const auto& ch : plot.at("channels")) {
      const std::string name =
          ch.at("output").get<std::string>() + "/" + ch.at("input").get<std::string>();
      io::Figure bode;
      bode.title = "Bode " + name + " (" + result.at("summary").get<std::string>() + ")";
      io::Panel mag{"magnitude", "omega [rad/s]", "|H|", true, true, {}, {}, {}, false};
      io::Panel pha{"phase", "omega [rad/s]", "phase [deg]", true, false, {}, {}, {}, false};
      int g_index = 0;
      for (const auto& g : ch.at("groups")) {
        std::string label = "measured";
        if (!g.at("amplitude").is_null())
          label += " a=" + io::FormatNumber(g.at("amplitude").get<double>());
        mag.series.push_back({label, w, magnitude(g.at("measured")), "points", "", 1});
        pha.series.push_back({label, w, phase_deg(g.at("measured")), "points", "", 1});
        // Each step of the search (the last is the verdict's combination), first group only
        // for the intermediate steps so that the plot stays readable.
        if (g.contains("steps")) {
          const auto& steps = g.at("steps");
          for (size_t k = 0; k < steps.size(); ++k) {
            const bool last = k + 1 == steps.size();
            if (!last && g_index > 0) continue;
            std::string step = k < labels.size() ? labels[k] : "augmented";
            if (g_index > 0) step += " (a=" + io::FormatNumber(g.at("amplitude").get<double>()) + ")";
            const char* colour = last ? "#2ca02c" : kStepColours[k % 3];
            mag.series.push_back({step, w, magnitude(steps[k]), "lines", colour, last ? 2 : 1});
            pha.series.push_back({step, w, phase_deg(steps[k]), "lines", colour, last ? 2 : 1});
          }
        }
        ++g_index;
      }
      mag.series.push_back({"nominal", w, magnitude(ch.at("nominal")), "lines", "#d62728", 2});
      pha.series.push_back({"nominal", w, phase_deg(ch.at("nominal")), "lines", "#d62728", 2});
      bode.panels = {mag, pha};
      RDESIGN_ASSIGN_OR_RETURN(auto file,
                               io::RenderFigure(bode, directory, stem + "-bode-" + SafeName(name)));
      files.push_back(file);
      io::Panel map_panel{name, "omega [rad/s]", "excess [sigma]", true, false, {}, {threshold}, {},
                          false};
      std::vector<double> excess = ch.at("excess_sigma").get<std::vector<double>>();
      for (double& e : excess) e = std::min(e, 100.0);
      map_panel.series.push_back({"excess", w, excess, "impulses", "#1f77b4", 3});
      gap_map.panels.push_back(map_panel);
    }
    RDESIGN_ASSIGN_OR_RETURN(auto file, io::RenderFigure(gap_map, directory, stem + "-gap-map"));
    files.push_back(file);
    if (result.contains("time_domain_check")) {
      RDESIGN_ASSIGN_OR_RETURN(auto time_files,
                               WriteTimeDomainFigures(result.at("time_domain_check"), directory, stem));
      files.insert(files.end(), time_files.begin(), time_files.end());
    }
  } catch (const json::exception& e) {
    return InvalidArgument("$", std::string("malformed diagnosis result: ") + e.what());
  }
  (void)request;
  return files;
}

io::DesignKind DiagnoseDesignKind() {
  io::DesignKind kind;
  kind.name = "diagnose";
  kind.summary =
      "sim-to-real gap diagnosis: where measured data leave the model, which effect explains it";
  kind.validate = [](const nlohmann::json& request) { return ValidateDiagnoseRequest(request); };
  kind.validate_with_access = ValidateDiagnoseRequest;
  kind.embed_data_files = EmbedDataFiles;
  kind.run = RunDiagnoseRequest;
  kind.result_schema = "rdesign/diagnosis-result/1";
  kind.key_figures = {"/verdict/status", "/verdict/effect", "/verdict/shrink_pct",
                      "/verdict/confidence"};
  kind.write_artifacts = WriteDiagnosisArtifacts;
  return kind;
}

}  // namespace rdesign::diagnosis
