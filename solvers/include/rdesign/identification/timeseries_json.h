// The JSON and CSV forms of a logged run (`timeseries/1`, issue 12) and of the estimate's
// options. Above the numerics: errors carry the JSON path, or the line of the CSV text.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "rdesign/core/status.h"
#include "rdesign/identification/estimation.h"
#include "rdesign/identification/timeseries.h"
#include "rdesign/io/json_cursor.h"

namespace rdesign::identification {

// {"format": "timeseries/1", "sample_time_s": T, "inputs": [names], "outputs": [names],
//  "units"?: {channel: unit}, "start_s"?: s,
//  "experiments": [{"id", "amplitude"?, "start_s"?, "u": [N][inputs], "y": [N][outputs]}]}
// `start_s` (the experiment's, else the series', default 0) drops the samples logged before
// it, a transient: a whole number of sample times that leaves at least 2 samples. The keys of
// the issue are fixed; `units` and `start_s` are additions. Errors name the JSON path
// ("$.measured.experiments[0].u[17]" for a ragged row); the series' `source` is its path.
StatusOr<TimeSeries> ReadTimeSeries(const io::JsonCursor& cursor);

// One experiment logged as CSV text: a header line naming `t` and every channel of `inputs` and
// `outputs` (in any order; other columns are ignored), then one line of numbers per sample,
// separated by commas, semicolons, tabs or spaces; blank lines and lines starting with '#' are
// skipped. The time column must be uniform (UniformSampleTime). Errors name `path` and the line
// ("line 14: ...").
struct CsvTimeSeries {
  double sample_time_s = 0;
  double start_time_s = 0;  // t of the first sample
  Eigen::MatrixXd u;        // N x inputs, in the order of `inputs`
  Eigen::MatrixXd y;        // N x outputs
};
StatusOr<CsvTimeSeries> ParseTimeSeriesCsv(std::string_view text,
                                           const std::vector<std::string>& inputs,
                                           const std::vector<std::string>& outputs,
                                           const std::string& path);

// The estimate's options, every one optional with EstimationOptions' default:
// {"method": "auto"|"welch"|"periodic", "detrend": "none"|"mean"|"linear"|"drift",
//  "welch": {"segment_samples", "overlap"}, "periodic": {"period_samples", "period_tolerance",
//  "discard_periods"}, "excitation_floor", "min_coherence", "min_snr", "min_input_independence",
//  "band_rad_s": [min, max], "distortion_bands"}. Validate()'s errors are named under the
// cursor's path.
StatusOr<EstimationOptions> ReadEstimationOptions(const io::JsonCursor& cursor);

}  // namespace rdesign::identification
