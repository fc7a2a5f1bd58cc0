// The `diagnose` request: the one place where it is validated (CLI and service both call
// ReadDiagnoseRequest), its result encoding, and its artefacts.
//
// Request (docs/diagnosis.md, docs/schemas/diagnose-request.schema.json):
//   {"version": 1?, "nominal": NOMINAL, "uncertainty": UNCERTAINTY?, "measured": MEASURED,
//    "loop": {"controller": {num, den} | {matrix}, "measured": "closed_loop" | "plant",
//             "references"?: [names]}?, "validation"?: MEASURED (logged runs), "options": {...}?}
// `{"file": PATH}` data in `measured` are read as the caller's DataFileAccess allows (the CLI:
// any path, relative ones against the working directory, as scripts/run-examples.sh relies on;
// rdesignd: none, or only inside its --data-dir). A source that also carries `"content"` (the
// file's bytes, embedded by the client) is read from the request and no file is touched.
// `measured` may also hold logged runs (`timeseries/1`, docs/diagnosis.md): they are estimated
// to a frequency response here (identification::EstimateFrequencyResponse with
// `options.estimation`), and the estimate's report travels in DiagnoseRequest::estimate.
#pragma once

#include <complex>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "rdesign/core/frequency.h"
#include "rdesign/core/run_control.h"
#include "rdesign/core/status.h"
#include "rdesign/diagnosis/diagnosis.h"
#include "rdesign/identification/estimation.h"
#include "rdesign/io/design_registry.h"

namespace rdesign::diagnosis {

// `loop` as read: what the data are and the poles of the nominal loop (stable: checked).
struct LoopReport {
  bool closed_loop = true;  // "closed_loop": reference -> output; false: "plant"
  std::vector<std::complex<double>> poles;
};

struct DiagnoseRequest {
  NominalModel nominal;  // restricted to the channels of the data
  FrequencyResponseData measured;
  DiagnosisOptions options;
  std::string measured_source;  // "inline", a file name
  // When `measured` holds logged runs (timeseries/1, inline, as a JSON file or CSV): the
  // estimate they gave (`measured` is its data) and what was done (docs/identification.md).
  std::optional<identification::EstimatedResponse> estimate;
  std::optional<LoopReport> loop;  // the request's `loop`, when it has one
  // `validation`: logged runs the estimate does not use, for the time-domain check.
  std::optional<identification::TimeSeries> validation;
};

// Everything is checked here; errors carry the JSON path ("$.measured.frequencies_rad_s[3]").
StatusOr<DiagnoseRequest> ReadDiagnoseRequest(const nlohmann::json& request,
                                              const DataFileAccess& access = {});

// The CSV layout of frequency, gain and phase (three rows, or rows of three columns; an
// optional header line). Repeated frequencies are repeated measurements: either adjacent
// (f1 f1 f1 f2 f2 f2 ...) or whole sweeps one after another. Errors name `path`.
struct CsvLayout {
  enum class Orientation { kAuto, kRows, kColumns } orientation = Orientation::kAuto;
  bool frequency_in_hz = false;   // default rad/s
  bool gain_in_db = false;        // default linear
  bool phase_in_degrees = false;  // default rad
  std::string input = "u";
  std::string output = "y";
  std::optional<double> amplitude;
};
StatusOr<FrequencyResponseData> ParseGainPhaseCsv(std::string_view text, const CsvLayout& layout,
                                                  const std::string& path);

nlohmann::json DiagnosisResultToJson(const DiagnosisResult& result, const DiagnoseRequest& request);

// Validate, diagnose, encode: the registry's `run`.
StatusOr<nlohmann::json> RunDiagnoseRequest(const nlohmann::json& request,
                                            const RunControl& control);
Status ValidateDiagnoseRequest(const nlohmann::json& request, const DataFileAccess& access = {});

// The request with `"content"` added to every measured source that names a `file`, read under
// `access` by the same reader as ReadDiagnoseRequest (errors at the same paths). A remote client
// sends this, so the service computes the same result without reading a file.
StatusOr<nlohmann::json> EmbedDataFiles(const nlohmann::json& request,
                                        const DataFileAccess& access = {});

// Bode plot (magnitude and phase: measured per amplitude, nominal, augmented) per channel and
// a channel-by-frequency gap map, from the result JSON.
StatusOr<std::vector<std::filesystem::path>> WriteDiagnosisArtifacts(
    const nlohmann::json& request, const nlohmann::json& result,
    const std::filesystem::path& directory, const std::string& stem);

// The registry entry of kind "diagnose".
io::DesignKind DiagnoseDesignKind();

}  // namespace rdesign::diagnosis
