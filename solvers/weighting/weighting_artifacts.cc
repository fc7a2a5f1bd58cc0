// Artefacts of a weighting result: plots (gnuplot via io::RenderFigure) and exports of the
// weights for MATLAB (.mat via libmatio, and an .m script) and python-control (.py).
// Everything is made from the result JSON, so a remote client can make them from a reply.
#include <matio.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>
#include <string>
#include <utility>

#include "rdesign/io/plot.h"
#include "rdesign/weighting/weighting_json.h"

namespace rdesign::weighting {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

// Reads a numeric array from the result; a result that lacks it is not ours.
StatusOr<std::vector<double>> Numbers(const json& result, const json::json_pointer& pointer) {
  if (!result.contains(pointer) || !result.at(pointer).is_array()) {
    return InvalidArgument("$" + pointer.to_string(), "result lacks this array");
  }
  std::vector<double> out;
  for (const auto& v : result.at(pointer)) {
    if (!v.is_number()) return InvalidArgument("$" + pointer.to_string(), "not a number array");
    out.push_back(v.get<double>());
  }
  return out;
}

std::string Vector(const std::vector<double>& v, const char* open, const char* close) {
  std::ostringstream out;
  out << std::setprecision(17) << open;
  for (size_t i = 0; i < v.size(); ++i) out << (i ? ", " : "") << v[i];
  out << close;
  return out.str();
}

Status WriteText(const fs::path& path, const std::string& text) {
  std::ofstream out(path);
  if (!out) return Unavailable("cannot write " + path.string());
  out << text;
  if (!out) return Unavailable("error writing " + path.string());
  return Status::Ok();
}

Status WriteMatVariable(mat_t* mat, const std::string& name, const std::vector<double>& values) {
  size_t dims[2] = {1, values.size()};
  std::vector<double> copy = values;
  matvar_t* var = Mat_VarCreate(name.c_str(), MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims,
                                copy.empty() ? nullptr : copy.data(), 0);
  if (var == nullptr) return InternalError("matio: cannot create " + name);
  const int rc = Mat_VarWrite(mat, var, MAT_COMPRESSION_NONE);
  Mat_VarFree(var);
  if (rc != 0) return Unavailable("matio: cannot write variable " + name);
  return Status::Ok();
}

struct Weights {
  double kp = 0, b_prime = 0, c1 = 0, c2 = 0;
  std::vector<double> wc_num, wc_den;
  std::vector<double> wtm_num[2][2], wtm_den[2][2];
  std::vector<double> w, e, d;
};

StatusOr<Weights> ReadWeights(const json& result) {
  Weights out;
  for (const char* key : {"kp", "b_prime", "c1", "c2"}) {
    if (!result.contains(key) || !result[key].is_number()) {
      return InvalidArgument(std::string("$.") + key, "result lacks this number");
    }
  }
  out.kp = result["kp"];
  out.b_prime = result["b_prime"];
  out.c1 = result["c1"];
  out.c2 = result["c2"];
  RDESIGN_ASSIGN_OR_RETURN(out.wc_num, Numbers(result, json::json_pointer("/Wc/num")));
  RDESIGN_ASSIGN_OR_RETURN(out.wc_den, Numbers(result, json::json_pointer("/Wc/den")));
  for (int r = 0; r < 2; ++r) {
    for (int c = 0; c < 2; ++c) {
      const std::string base = "/Wtm/entries/" + std::to_string(r) + "/" + std::to_string(c);
      RDESIGN_ASSIGN_OR_RETURN(out.wtm_num[r][c],
                               Numbers(result, json::json_pointer(base + "/num")));
      RDESIGN_ASSIGN_OR_RETURN(out.wtm_den[r][c],
                               Numbers(result, json::json_pointer(base + "/den")));
    }
  }
  RDESIGN_ASSIGN_OR_RETURN(out.w, Numbers(result, json::json_pointer("/frequencies_rad_s")));
  RDESIGN_ASSIGN_OR_RETURN(out.e, Numbers(result, json::json_pointer("/e")));
  RDESIGN_ASSIGN_OR_RETURN(out.d, Numbers(result, json::json_pointer("/d")));
  return out;
}

// The assignments both scripts start and end with, each statement closed by `end`.
void WriteScalars(std::ostream& out, const Weights& x, const char* end) {
  out << "kp = " << x.kp << end << "b_prime = " << x.b_prime << end << "c1 = " << x.c1 << end
      << "c2 = " << x.c2 << end;
}
void WriteGrid(std::ostream& out, const Weights& x, const char* end) {
  out << "w = " << Vector(x.w, "[", "]") << end << "e = " << Vector(x.e, "[", "]") << end
      << "d = " << Vector(x.d, "[", "]") << end;
}

std::string MatlabScript(const Weights& x) {
  std::ostringstream m;
  m << std::setprecision(17);
  m << "% Uncertainty weights from rdesign (weighting, rdesign/weighting-result/1).\n"
    << "% P = (KV0/s) G0 (I + Delta_tm W_tm)^-1, ||Delta_tm|| <= 1.\n";
  WriteScalars(m, x, ";\n");
  m << "Wc = tf(" << Vector(x.wc_num, "[", "]") << ", " << Vector(x.wc_den, "[", "]") << ");\n"
    << "Wtm = [";
  for (int r = 0; r < 2; ++r) {
    for (int c = 0; c < 2; ++c) {
      m << "tf(" << Vector(x.wtm_num[r][c], "[", "]") << ", " << Vector(x.wtm_den[r][c], "[", "]")
        << ")" << (c == 0 ? ", " : (r == 0 ? "; ..\n       " : ""));
    }
  }
  m << "];\n";
  WriteGrid(m, x, ";\n");
  std::string s = m.str();
  // MATLAB continuation is "...".
  const std::string bad = "; ..\n";
  if (auto pos = s.find(bad); pos != std::string::npos) s.replace(pos, bad.size(), "; ...\n");
  return s;
}

std::string PythonScript(const Weights& x) {
  std::ostringstream p;
  p << std::setprecision(17);
  p << "\"\"\"Uncertainty weights from rdesign (weighting, rdesign/weighting-result/1).\n\n"
    << "P = (KV0/s) G0 (I + Delta_tm W_tm)^-1, ||Delta_tm|| <= 1. Needs python-control.\n\"\"\"\n"
    << "import control as ct\n\n";
  WriteScalars(p, x, "\n");
  p << "\n"
    << "Wc = ct.tf(" << Vector(x.wc_num, "[", "]") << ", " << Vector(x.wc_den, "[", "]") << ")\n\n"
    << "Wtm = ct.tf(\n    [";
  for (int r = 0; r < 2; ++r) {
    p << "[" << Vector(x.wtm_num[r][0], "[", "]") << ", " << Vector(x.wtm_num[r][1], "[", "]")
      << "]" << (r == 0 ? ",\n     " : "");
  }
  p << "],\n    [";
  for (int r = 0; r < 2; ++r) {
    p << "[" << Vector(x.wtm_den[r][0], "[", "]") << ", " << Vector(x.wtm_den[r][1], "[", "]")
      << "]" << (r == 0 ? ",\n     " : "");
  }
  p << "])\n\n";
  WriteGrid(p, x, "\n");
  return p.str();
}

// A panel over frequency (log scale), as every weighting figure has.
io::Panel FrequencyPanel(std::string title, std::string y_label) {
  io::Panel panel;
  panel.title = std::move(title);
  panel.x_label = "frequency [rad/s]";
  panel.y_label = std::move(y_label);
  panel.log_x = true;
  return panel;
}

// The paper's Fig. 4: d_i and e_i, with the baseline's d_i for comparison, and the margins.
StatusOr<fs::path> RenderFig4(const json& result, const std::vector<double>& w,
                              const std::vector<double>& e, const std::vector<double>& d,
                              const fs::path& directory, const std::string& stem) {
  io::Figure fig;
  fig.title = "Covering the model error: d_i >= e_i";
  io::Panel top = FrequencyPanel("e_i (worst case over models) and the bounds d_i", "magnitude");
  top.series.push_back({"e_i", w, e, "linespoints", "#000000", 1});
  top.series.push_back({"d_i (Ceres, constrained)", w, d, "lines", "#1f77b4", 2});
  std::vector<double> margin(w.size());
  for (size_t i = 0; i < w.size(); ++i) margin[i] = d[i] - e[i];
  io::Panel bottom = FrequencyPanel("margin d_i - e_i (must be >= 0)", "d_i - e_i");
  bottom.horizontal_lines = {0.0};
  bottom.series.push_back({"Ceres", w, margin, "lines", "#1f77b4", 2});
  if (auto bd = Numbers(result, json::json_pointer("/baseline/d"));
      bd.ok() && bd->size() == w.size()) {
    top.series.push_back({"d_i (paper eq. 10 grid)", w, *bd, "lines", "#d62728", 2});
    std::vector<double> bm(w.size());
    for (size_t i = 0; i < w.size(); ++i) bm[i] = (*bd)[i] - e[i];
    bottom.series.push_back({"paper eq. 10 grid", w, bm, "lines", "#d62728", 2});
  }
  fig.panels = {top, bottom};
  return io::RenderFigure(fig, directory, stem + "_d_e");
}

// |W_c| against f on the fit grid (beyond the band, where the proof starts), and the over-bound
// in dB.
StatusOr<fs::path> RenderWcFigure(const json& result, const fs::path& directory,
                                  const std::string& stem) {
  RDESIGN_ASSIGN_OR_RETURN(std::vector<double> wc_w,
                           Numbers(result, json::json_pointer("/Wc_check/frequencies_rad_s")));
  RDESIGN_ASSIGN_OR_RETURN(std::vector<double> wc_f,
                           Numbers(result, json::json_pointer("/Wc_check/f")));
  RDESIGN_ASSIGN_OR_RETURN(std::vector<double> wc_mag,
                           Numbers(result, json::json_pointer("/Wc_check/Wc_magnitude")));
  io::Figure wc_fig;
  wc_fig.title = "Unified weight: |W_c(jw)| >= f(w)";
  io::Panel mag = FrequencyPanel("magnitude", "magnitude");
  {
    // Log scale only where the curves span a decade or more (a flat f reads better linear).
    double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
    for (size_t k = 0; k < wc_f.size(); ++k) {
      lo = std::min({lo, wc_f[k], wc_mag[k]});
      hi = std::max({hi, wc_f[k], wc_mag[k]});
    }
    mag.log_y = lo > 0.0 && hi / lo > 10.0;
  }
  mag.series.push_back({"f(w)", wc_w, wc_f, "lines", "#000000", 2});
  mag.series.push_back({"|W_c(jw)|", wc_w, wc_mag, "lines", "#1f77b4", 2});
  io::Panel over = FrequencyPanel("over-bound 20 log10(|W_c| / f) [dB] (must be >= 0)", "dB");
  over.horizontal_lines = {0.0};
  std::vector<double> db(wc_w.size());
  for (size_t k = 0; k < wc_w.size(); ++k) db[k] = 20.0 * std::log10(wc_mag[k] / wc_f[k]);
  over.series.push_back({"over-bound", wc_w, db, "lines", "#1f77b4", 2});
  wc_fig.panels = {mag, over};
  return io::RenderFigure(wc_fig, directory, stem + "_wc");
}

}  // namespace

StatusOr<std::vector<fs::path>> WriteWeightingArtifacts(const json& request, const json& result,
                                                        const fs::path& directory,
                                                        const std::string& stem) {
  (void)request;  // everything needed is in the result
  if (result.contains("Wc") && result["Wc"].is_null()) {
    // No unified weight (c1 = 0): nothing to export, but the covering plot still tells.
    RDESIGN_ASSIGN_OR_RETURN(std::vector<double> w,
                             Numbers(result, json::json_pointer("/frequencies_rad_s")));
    RDESIGN_ASSIGN_OR_RETURN(std::vector<double> e, Numbers(result, json::json_pointer("/e")));
    RDESIGN_ASSIGN_OR_RETURN(std::vector<double> d, Numbers(result, json::json_pointer("/d")));
    std::error_code ec;
    fs::create_directories(directory, ec);
    RDESIGN_ASSIGN_OR_RETURN(fs::path fig4, RenderFig4(result, w, e, d, directory, stem));
    return std::vector<fs::path>{fig4};
  }
  RDESIGN_ASSIGN_OR_RETURN(Weights x, ReadWeights(result));
  std::error_code ec;
  fs::create_directories(directory, ec);
  std::vector<fs::path> files;

  // Exports first: they need no external tool.
  const fs::path mat_path = directory / (stem + "_weights.mat");
  mat_t* mat = Mat_CreateVer(mat_path.string().c_str(), nullptr, MAT_FT_MAT5);
  if (mat == nullptr) return Unavailable("matio: cannot create " + mat_path.string());
  Status status;
  auto put = [&](const std::string& name, const std::vector<double>& v) {
    if (status.ok()) status = WriteMatVariable(mat, name, v);
  };
  put("kp", {x.kp});
  put("b_prime", {x.b_prime});
  put("c1", {x.c1});
  put("c2", {x.c2});
  put("Wc_num", x.wc_num);
  put("Wc_den", x.wc_den);
  for (int r = 0; r < 2; ++r) {
    for (int c = 0; c < 2; ++c) {
      const std::string ij = std::to_string(r + 1) + std::to_string(c + 1);
      put("Wtm_num_" + ij, x.wtm_num[r][c]);
      put("Wtm_den_" + ij, x.wtm_den[r][c]);
    }
  }
  put("w", x.w);
  put("e", x.e);
  put("d", x.d);
  Mat_Close(mat);
  RDESIGN_RETURN_IF_ERROR(status);
  files.push_back(mat_path);

  const fs::path m_path = directory / (stem + "_weights.m");
  RDESIGN_RETURN_IF_ERROR(WriteText(m_path, MatlabScript(x)));
  files.push_back(m_path);
  const fs::path py_path = directory / (stem + "_weights.py");
  RDESIGN_RETURN_IF_ERROR(WriteText(py_path, PythonScript(x)));
  files.push_back(py_path);

  RDESIGN_ASSIGN_OR_RETURN(fs::path fig4, RenderFig4(result, x.w, x.e, x.d, directory, stem));
  files.push_back(fig4);

  RDESIGN_ASSIGN_OR_RETURN(fs::path wc_png, RenderWcFigure(result, directory, stem));
  files.push_back(wc_png);
  return files;
}

}  // namespace rdesign::weighting
