#include "rdesign/io/plot.h"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <sstream>

namespace rdesign::io {
namespace {
std::string Quote(const std::string& text) {
  std::string out = "\"";
  for (char c : text) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

// Shell single-quoting for the gnuplot command line.
std::string ShellQuote(const std::string& text) {
  std::string out = "'";
  for (char c : text) {
    if (c == '\'') {
      out += "'\\''";
    } else {
      out += c;
    }
  }
  return out + "'";
}
}  // namespace

StatusOr<std::filesystem::path> RenderFigure(const Figure& figure,
                                             const std::filesystem::path& directory,
                                             const std::string& stem, ImageFormat format) {
  if (figure.panels.empty()) return InvalidArgument("", "figure has no panels");
  std::error_code ec;
  std::filesystem::create_directories(directory, ec);
  if (ec) return Unavailable("cannot create " + directory.string() + ": " + ec.message());

  const auto data_path = directory / (stem + ".dat");
  const auto script_path = directory / (stem + ".gp");
  const auto image_path = directory / (stem + (format == ImageFormat::kPng ? ".png" : ".svg"));

  // One gnuplot data block per series, separated by two blank lines (addressed by `index`).
  std::ofstream data(data_path);
  data << std::setprecision(10);
  int block = 0;
  std::ostringstream script;
  const int height = figure.height_px_per_panel * static_cast<int>(figure.panels.size());
  if (format == ImageFormat::kPng) {
    script << "set terminal pngcairo size " << figure.width_px << "," << height
           << " enhanced font 'Sans,10'\n";
  } else {
    script << "set terminal svg size " << figure.width_px << "," << height
           << " enhanced font 'Sans,10' background '#ffffff'\n";
  }
  script << "set output " << Quote(image_path.string()) << "\n";
  script << "set grid\nset key outside right top\nset datafile missing 'nan'\n";
  script << "set multiplot layout " << figure.panels.size() << ",1 title "
         << Quote(figure.title) << "\n";
  for (const auto& panel : figure.panels) {
    if (panel.series.empty()) return InvalidArgument("", "panel \"" + panel.title + "\" is empty");
    script << "unset logscale\nunset arrow\nset size noratio\nset autoscale\n";
    script << "set title " << Quote(panel.title) << "\n";
    script << "set xlabel " << Quote(panel.x_label) << "\nset ylabel " << Quote(panel.y_label)
           << "\n";
    if (panel.log_x) script << "set logscale x\nset format x '10^{%L}'\n";
    else script << "set format x '% g'\n";
    if (panel.log_y) script << "set logscale y\nset format y '10^{%L}'\n";
    else script << "set format y '% g'\n";
    if (panel.equal_axes) script << "set size ratio -1\n";
    for (double y : panel.horizontal_lines) {
      script << "set arrow from graph 0, first " << y << " to graph 1, first " << y
             << " nohead dt 2 lc rgb '#555555'\n";
    }
    for (double x : panel.vertical_lines) {
      script << "set arrow from first " << x << ", graph 0 to first " << x
             << ", graph 1 nohead dt 2 lc rgb '#555555'\n";
    }
    script << "plot ";
    for (size_t s = 0; s < panel.series.size(); ++s) {
      const auto& series = panel.series[s];
      if (series.x.size() != series.y.size() || series.x.empty()) {
        return InvalidArgument("", "series \"" + series.label + "\" has mismatched or no data");
      }
      for (size_t i = 0; i < series.x.size(); ++i) {
        const bool drop = (panel.log_x && !(series.x[i] > 0)) ||
                          (panel.log_y && !(series.y[i] > 0)) || !std::isfinite(series.y[i]);
        data << series.x[i] << ' ';
        if (drop) data << "nan\n";
        else data << series.y[i] << '\n';
      }
      data << "\n\n";
      script << (s ? ", " : "") << Quote(data_path.string()) << " index " << block
             << " using 1:2 with " << series.style << " lw " << series.line_width;
      if (series.style == "points" || series.style == "linespoints") script << " pt 7 ps 0.6";
      if (!series.color.empty()) script << " lc rgb " << Quote(series.color);
      script << " title " << Quote(series.label);
      ++block;
    }
    script << "\n";
  }
  script << "unset multiplot\n";
  data.close();
  {
    std::ofstream out(script_path);
    out << script.str();
  }
  const std::string command = "gnuplot " + ShellQuote(script_path.string()) + " 2>" +
                              ShellQuote((directory / (stem + ".gnuplot.log")).string());
  const int rc = std::system(command.c_str());
  if (rc != 0) {
    return Unavailable("gnuplot failed (exit " + std::to_string(rc) + ") rendering " +
                       image_path.string() + "; is gnuplot installed? see " + stem +
                       ".gnuplot.log");
  }
  std::filesystem::remove(directory / (stem + ".gnuplot.log"), ec);
  return image_path;
}

}  // namespace rdesign::io
