// Figures as files a person can look at: PNG (or SVG) rendered by gnuplot.
//
// A Figure is stacked panels of line series. Render() writes <stem>.dat (the numbers),
// <stem>.gp (the gnuplot script, kept so users can restyle) and <stem>.png|svg.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "rdesign/core/status.h"

namespace rdesign::io {

struct Series {
  std::string label;
  std::vector<double> x;
  std::vector<double> y;
  // gnuplot style: "lines", "points", "linespoints", "impulses".
  std::string style = "lines";
  // Optional gnuplot line colour, e.g. "#d62728"; empty picks the default cycle.
  std::string color;
  int line_width = 2;
};

struct Panel {
  std::string title;
  std::string x_label;
  std::string y_label;
  bool log_x = false;
  bool log_y = false;
  std::vector<Series> series;
  // Horizontal / vertical reference lines (e.g. the sigma line of a pole map).
  std::vector<double> horizontal_lines;
  std::vector<double> vertical_lines;
  // Equal axis scaling (pole maps).
  bool equal_axes = false;
};

struct Figure {
  std::string title;
  std::vector<Panel> panels;  // stacked vertically
  int width_px = 900;
  int height_px_per_panel = 380;
};

enum class ImageFormat { kPng, kSvg };

// Renders `figure` to `<directory>/<stem>.png` (or .svg) and returns that path.
// UNAVAILABLE when gnuplot is not installed or fails; INVALID_ARGUMENT for empty series.
StatusOr<std::filesystem::path> RenderFigure(const Figure& figure,
                                             const std::filesystem::path& directory,
                                             const std::string& stem,
                                             ImageFormat format = ImageFormat::kPng);

// Renders a script RenderFigure kept (`<stem>.gp`, its data beside it) again in `format`, to
// `<stem>.png|svg` beside it, and returns that path: a figure made once as PNG for the files
// and once as SVG to inline in a report.
StatusOr<std::filesystem::path> RenderScriptAs(const std::filesystem::path& script,
                                               ImageFormat format);

}  // namespace rdesign::io
