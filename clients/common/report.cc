#include "common/report.h"

#include <fstream>
#include <regex>
#include <sstream>

#include "common/batch.h"
#include "rdesign/io/plot.h"

namespace rdesign::report {
namespace {

using nlohmann::json;

std::string Escape(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string Text(const json& value) {
  if (value.is_string()) return value.get<std::string>();
  if (value.is_number_float()) {
    char text[40];
    std::snprintf(text, sizeof text, "%.6g", value.get<double>());
    return text;
  }
  return value.dump();
}

std::string ReadText(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// An SVG file as an element of the page: without its XML prolog, its ids (and the references
// to them) prefixed, so several gnuplot figures on one page keep their own definitions.
std::string InlineSvg(const std::string& svg, const std::string& prefix) {
  const std::size_t start = svg.find("<svg");
  if (start == std::string::npos) return "";
  std::string body = svg.substr(start);
  body = std::regex_replace(body, std::regex(R"((\bid=)(['"]))"), "$1$2" + prefix);
  body = std::regex_replace(body, std::regex(R"((href=)(['"])#)"), "$1$2#" + prefix);
  body = std::regex_replace(body, std::regex(R"(url\(#)"), "url(#" + prefix);
  return body;
}

const char* kStyle = R"(
body { font-family: sans-serif; margin: 2em auto; max-width: 1000px; color: #222; }
h1 { font-size: 1.4em; } h2 { font-size: 1.15em; margin-top: 1.6em; }
table { border-collapse: collapse; } td, th { border: 1px solid #bbb; padding: 3px 8px; }
th { background: #eee; text-align: left; } td.number { text-align: right; }
pre { background: #f6f6f6; padding: 8px; overflow-x: auto; font-size: 0.85em; }
figure { margin: 1em 0; } figure svg { max-width: 100%; height: auto; }
p.summary { font-size: 1.05em; background: #eef4fb; padding: 8px; }
)";

std::string Head(const std::string& title) {
  // Nothing may be fetched: the policy forbids every source but the page's own style.
  return "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
         "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; "
         "style-src 'unsafe-inline'\">\n<title>" +
         Escape(title) + "</title>\n<style>" + kStyle + "</style>\n</head>\n<body>\n<h1>" +
         Escape(title) + "</h1>\n";
}

std::string FiguresTable(const io::DesignKind& kind, const json& result) {
  std::string rows;
  for (const auto& pointer : kind.key_figures) {
    const json::json_pointer p(pointer);
    if (!result.contains(p)) continue;
    const json& value = result.at(p);
    rows += "<tr><th>" + Escape(pointer) + "</th><td class=\"" +
            (value.is_number() ? "number" : "text") + "\" data-pointer=\"" + Escape(pointer) +
            "\">" + Escape(Text(value)) + "</td></tr>\n";
  }
  return rows.empty() ? "" : "<h2>Key figures</h2>\n<table>\n" + rows + "</table>\n";
}

// Notes a person should read: the result's interpretation, warnings and notes, and a
// diagnosis verdict's reason and location.
std::string Notes(const json& result) {
  std::string items;
  auto add = [&](const std::string& label, const json& value) {
    if (value.is_string()) {
      items += "<li>" + (label.empty() ? "" : "<b>" + Escape(label) + "</b>: ") +
               Escape(value.get<std::string>()) + "</li>\n";
    }
  };
  for (const char* key : {"interpretation", "notes", "warnings"}) {
    if (!result.contains(key)) continue;
    const json& notes = result[key];
    if (notes.is_object()) {
      for (const auto& [label, text] : notes.items()) add(label, text);
    } else if (notes.is_array()) {
      for (const auto& text : notes) add("", text);
    }
  }
  if (result.contains("verdict") && result["verdict"].is_object()) {
    const json& v = result["verdict"];
    if (v.contains("reason")) add("verdict", v["reason"]);
    if (v.contains("where")) add("where", v["where"]);
  }
  return items.empty() ? "" : "<h2>Interpretation</h2>\n<ul>\n" + items + "</ul>\n";
}

// The kind's plots, made as its artefacts in `scratch` and rendered again as SVG.
StatusOr<std::string> Plots(const io::DesignKind& kind, const json& request, const json& result,
                            const std::filesystem::path& scratch) {
  if (!kind.write_artifacts) return std::string();
  RDESIGN_ASSIGN_OR_RETURN(const auto files,
                           kind.write_artifacts(request, result, scratch, "figure"));
  std::string html;
  int k = 0;
  for (const auto& file : files) {
    if (file.extension() != ".png") continue;
    std::filesystem::path script = file;
    script.replace_extension(".gp");
    RDESIGN_ASSIGN_OR_RETURN(const auto svg, io::RenderScriptAs(script, io::ImageFormat::kSvg));
    html += "<figure data-file=\"" + Escape(file.filename().string()) + "\">" +
            InlineSvg(ReadText(svg), "f" + std::to_string(++k) + "-") + "</figure>\n";
  }
  return html.empty() ? html : "<h2>Plots</h2>\n" + html;
}

std::string JsonBlock(const std::string& title, const json& value) {
  return "<h2>" + Escape(title) + "</h2>\n<details><summary>show</summary><pre>" +
         Escape(value.dump(2)) + "</pre></details>\n";
}

}  // namespace

StatusOr<std::string> ResultPage(const io::DesignKind& kind, const json& request,
                                 const json& result, const std::filesystem::path& scratch) {
  std::string html = Head("rdesign " + kind.name + " result");
  if (const json summary = batch::ResultSummary(result); summary.is_string()) {
    html += "<p class=\"summary\">" + Escape(summary.get<std::string>()) + "</p>\n";
  }
  html += FiguresTable(kind, result) + Notes(result);
  if (!request.is_null()) {
    RDESIGN_ASSIGN_OR_RETURN(const std::string plots, Plots(kind, request, result, scratch));
    html += plots + JsonBlock("Request", request);
  }
  html += JsonBlock("Result", result) + "</body>\n</html>\n";
  return html;
}

std::string SweepPage(const std::string& title, const std::vector<std::vector<std::string>>& table,
                      const std::vector<std::filesystem::path>& svg_plots,
                      const json& sweep_file) {
  std::string html = Head(title) + "<h2>Table</h2>\n<table>\n";
  for (std::size_t r = 0; r < table.size(); ++r) {
    const char* tag = r == 0 ? "th" : "td";
    html += "<tr>";
    for (const auto& cell : table[r]) {
      html += std::string("<") + tag + ">" + Escape(cell) + "</" + tag + ">";
    }
    html += "</tr>\n";
  }
  html += "</table>\n";
  if (!svg_plots.empty()) html += "<h2>Plots</h2>\n";
  int k = 0;
  for (const auto& svg : svg_plots) {
    html += "<figure data-file=\"" + Escape(svg.filename().string()) + "\">" +
            InlineSvg(ReadText(svg), "f" + std::to_string(++k) + "-") + "</figure>\n";
  }
  return html + JsonBlock("Sweep", sweep_file) + "</body>\n</html>\n";
}

Status WritePage(const std::filesystem::path& path, const std::string& html) {
  std::filesystem::path temporary = path;
  temporary += ".tmp";
  {
    std::ofstream out(temporary, std::ios::binary);
    out << html;
    if (!out) return Status(StatusCode::kUnavailable, "cannot write " + temporary.string(), "--output");
  }
  std::error_code error;
  std::filesystem::rename(temporary, path, error);
  if (error) return Status(StatusCode::kUnavailable, error.message(), "--output");
  return Status();
}

}  // namespace rdesign::report
