// The JSON and CSV forms of a logged run (`timeseries/1`, issue 12) and of the estimate's
// options. Above the numerics: errors carry the JSON path, or the line of the CSV text.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "rdesign/core/status.h"
#include "rdesign/identification/estimation.h"
#include "rdesign/identification/excitation.h"
#include "rdesign/identification/timeseries.h"
#include "rdesign/io/json_cursor.h"

namespace rdesign::identification {

// {"format": "timeseries/1", "sample_time_s": T, "inputs": [names], "outputs": [names],
//  "units"?: {channel: unit}, "start_s"?: s,
//  "experiments": [{"id", "amplitude"?, "start_s"?, "u": [N][inputs], "y": [N][outputs]}]}
// `start_s` (the experiment's, else the series', default 0) drops the samples logged before
// it, a transient: a whole number of sample times that leaves at least 2 samples. The keys of
// the issue are fixed; `units` and `start_s` are additions. Errors name the JSON path
// ("$.measured.experiments[0].u[17]" for a ragged row), all recorded in the cursor's error
// sink as well as returned; the series' `source` is the cursor's path.
StatusOr<TimeSeries> ReadTimeSeries(const io::JsonCursor& cursor);

// One experiment logged as CSV text: a header line naming `t` and every channel of `inputs` and
// `outputs` (in any order; other columns are ignored), then one line of numbers per sample,
// separated by commas, semicolons, tabs or spaces (whitespace at a line's end ignored); blank
// lines and lines starting with '#' are skipped. The time column must be uniform
// (UniformSampleTime). Errors name `path` and the line ("line 14: ...").
//
// Without a header (a whitespace-separated `.dat` such as DaISy's): `columns.names` names the
// columns in order (every line has exactly that many; names that are no channel are ignored).
// When no column is `t`, sample k is at k * `columns.sample_time_s` (> 0, required then).
struct CsvColumns {
  std::vector<std::string> names;  // empty: the first data line is the header
  double sample_time_s = 0;
};
struct CsvTimeSeries {
  double sample_time_s = 0;
  double start_time_s = 0;  // t of the first sample
  Eigen::MatrixXd u;        // N x inputs, in the order of `inputs`
  Eigen::MatrixXd y;        // N x outputs
};
StatusOr<CsvTimeSeries> ParseTimeSeriesCsv(std::string_view text,
                                           const std::vector<std::string>& inputs,
                                           const std::vector<std::string>& outputs,
                                           const std::string& path,
                                           const CsvColumns& columns = {});

// The CSV form as a measured source, one experiment: {"format": "timeseries/1", "file" | "text",
// "columns"? (a file without header: its columns' names in order, CsvColumns), "inputs",
// "outputs", "id"?, "amplitude"?, "start_s"? (from the first sample), "sample_time_s"?
// (checked against the time column, 0.1 %; required, and the step, when "columns" names no
// "t"), "units"?}. `read_file(cursor,
// name)` returns the bytes of the file the source names, or nullopt after recording its error
// at the cursor. CSV errors are named at "<path>.file" (or ".text") with the line.
using ReadSourceFile =
    std::function<std::optional<std::string>(const io::JsonCursor& source, const std::string& file)>;
StatusOr<TimeSeries> ReadTimeSeriesCsvSource(const io::JsonCursor& cursor,
                                             const ReadSourceFile& read_file);

// The estimate's options, every one optional with EstimationOptions' default:
// {"method": "auto"|"welch"|"periodic", "detrend": "none"|"mean"|"linear"|"drift",
//  "welch": {"segment_samples", "overlap", "bin_stride"}, "periodic": {"period_samples", "period_tolerance",
//  "discard_periods" (a count, or "auto")}, "excitation_floor", "min_coherence", "min_snr", "min_input_independence",
//  "band_rad_s": [min, max], "distortion_bands"}. Validate()'s errors are named under the
// cursor's path.
StatusOr<EstimationOptions> ReadEstimationOptions(const io::JsonCursor& cursor);

// What an estimate did, for a result: {"summary", "outputs", "experiments": [{"id", "method",
// "samples_used", "samples_skipped", "period_samples", "periods", "antiperiodic", "half_periods",
// "transient_periods",
// "period_mismatch",
// "odd_multisine", "segment_samples", "segments", "effective_segments", "usable_frequencies",
// "usable_band_rad_s": [min, max], "distortion": [{"band_rad_s", "excited_lines",
// "odd_detection_lines", "even_lines", "excited_level", "odd_level", "even_level",
// "noise_level"}] (levels per output; null where a band has no such line)}]}. Periodic
// experiments carry the period fields and the distortion, Welch ones the segment fields.
nlohmann::json EstimateReportToJson(const EstimatedResponse& estimate);

// The `excite` request: {"version"?: 1, "signal": "odd_multisine" | "chirp", "band_rad_s":
// [min, max], "sample_time_s", "samples_per_period"?, "periods"?, "duration_s"?,
// "amplitude"?, "seed"?, "detection_group"?, "sweep"?: "logarithmic" | "linear",
// "crest_factor_iterations"?, "input"?: the CSV column's name (default "u")}; defaults and
// rules of ExcitationOptions. Errors name the JSON path ("$.band_rad_s[1]").
struct ExcitationRequest {
  ExcitationOptions options;
  std::string input = "u";
};
StatusOr<ExcitationRequest> ReadExcitationRequest(const nlohmann::json& request);

// The signal as CSV, "t,<input>" then one line per sample (17 significant digits): the form
// ParseTimeSeriesCsv reads back once an output column is logged beside it.
std::string ExcitationToCsv(const Excitation& excitation, const std::string& input);

// What the signal is: {"signal", "sample_time_s", "samples_per_period", "periods", "samples",
// "duration_s", "peak", "rms", "crest_factor", "line_spacing_rad_s", "excited_lines",
// "excited_frequencies_rad_s", "detection_lines" (multisine), "line_amplitude" (multisine)}.
nlohmann::json ExcitationReportToJson(const Excitation& excitation, const ExcitationOptions& options);

}  // namespace rdesign::identification
