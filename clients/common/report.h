// `rdesign report`: one self-contained HTML file per result (no external resources: inline
// CSS, the kind's plots as inline SVG, a content security policy that forbids every fetch): the
// summary, the key figures, the interpretation notes, the plots, the request and the result.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "rdesign/core/status.h"
#include "rdesign/io/design_registry.h"

namespace rdesign::report {

// The page for `result` of `kind` (`request` may be null: then it is not shown, and kinds whose
// plots need it show none). The plots are the kind's artefacts, rendered as SVG in `scratch`.
StatusOr<std::string> ResultPage(const io::DesignKind& kind, const nlohmann::json& request,
                                 const nlohmann::json& result,
                                 const std::filesystem::path& scratch);

// The page of a sweep: its table (first row the header) and its plots (SVG files).
std::string SweepPage(const std::string& title, const std::vector<std::vector<std::string>>& table,
                      const std::vector<std::filesystem::path>& svg_plots,
                      const nlohmann::json& sweep_file);

// Writes `html` to `path` atomically.
Status WritePage(const std::filesystem::path& path, const std::string& html);

}  // namespace rdesign::report
