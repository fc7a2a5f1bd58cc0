#include "rdesign/io/plot.h"

#include <cmath>
#include <cstdio>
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
std::string TerminalLine(ImageFormat format, int width, int height) {
  const std::string size = " size " + std::to_string(width) + "," + std::to_string(height);
  return format == ImageFormat::kPng
             ? "set terminal pngcairo" + size + " enhanced font 'Sans,10'"
             : "set terminal svg" + size + " enhanced font 'Sans,10' background '#ffffff'";
}

Status RunGnuplot(const std::filesystem::path& script, const std::filesystem::path& image) {
  std::filesystem::path log = script;
  log.replace_extension(".gnuplot.log");
  const std::string command =
      "gnuplot " + ShellQuote(script.string()) + " 2>" + ShellQuote(log.string());
  const int rc = std::system(command.c_str());
  if (rc != 0) {
    return Unavailable("gnuplot failed (exit " + std::to_string(rc) + ") rendering " +
                       image.string() + "; is gnuplot installed? see " + log.string());
  }
  std::error_code ec;
  std::filesystem::remove(log, ec);
  return Status();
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
  script << TerminalLine(format, figure.width_px, height) << "\n";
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
  RDESIGN_RETURN_IF_ERROR(RunGnuplot(script_path, image_path));
  return image_path;
}

StatusOr<std::filesystem::path> RenderScriptAs(const std::filesystem::path& script,
                                               ImageFormat format) {
  std::ifstream in(script);
  if (!in) return Unavailable("cannot read " + script.string());
  // RenderFigure's scripts start with the terminal (its size after "size ") and the output.
  std::string terminal, output, rest, line;
  std::getline(in, terminal);
  std::getline(in, output);
  while (std::getline(in, line)) rest += line + "\n";
  int width = 0, height = 0;
  const std::size_t size_at = terminal.find(" size ");
  if (terminal.rfind("set terminal ", 0) != 0 || output.rfind("set output ", 0) != 0 ||
      size_at == std::string::npos ||
      std::sscanf(terminal.c_str() + size_at + 6, "%d,%d", &width, &height) != 2) {
    return InvalidArgument("", script.string() + " was not written by RenderFigure");
  }
  std::filesystem::path image = script;
  image.replace_extension(format == ImageFormat::kPng ? ".png" : ".svg");
  std::filesystem::path rerendered = script;
  rerendered.replace_extension(format == ImageFormat::kPng ? ".png.gp" : ".svg.gp");
  {
    std::ofstream out(rerendered);
    out << TerminalLine(format, width, height) << "\nset output " << Quote(image.string())
        << "\n" << rest;
  }
  RDESIGN_RETURN_IF_ERROR(RunGnuplot(rerendered, image));
  std::error_code ec;
  std::filesystem::remove(rerendered, ec);
  return image;
}

}  // namespace rdesign::io
