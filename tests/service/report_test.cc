// `rdesign report` (clients/common/report.h): a page per example result that fetches nothing
// (no external reference, a policy forbidding every fetch), loaded by headless Chromium: its
// DOM holds the result's key figures and one SVG per plot the kind writes as an artefact, and
// a screenshot of it is taken. Chromium is a Debian package (scripts/install-deps.sh); without
// it the browser part skips, unless RDESIGN_BROWSER_REQUIRED=1 (the test command sets it).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "rdesign/io/design_registry.h"
#include "rdesign/io/json_cursor.h"
#include "service/process.h"

namespace rdesign::testing {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

const std::string kBin = std::string(RDESIGN_BINARY_DIR) + "/bin/";
const std::string kExamples = std::string(RDESIGN_SOURCE_DIR) + "/examples/";

std::string FileText(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

int Count(const std::string& text, const std::string& what) {
  int n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

std::string Chromium() {
  for (const char* candidate : {"/usr/bin/chromium", "/usr/bin/chromium-browser"}) {
    if (access(candidate, X_OK) == 0) return candidate;
  }
  return "";
}

// How the page shows a number (its own formatting, %.6g), to find it in the DOM.
std::string Shown(const json& value) {
  if (value.is_string()) return value.get<std::string>();
  if (value.is_number_float()) {
    char text[40];
    std::snprintf(text, sizeof text, "%.6g", value.get<double>());
    return text;
  }
  return value.dump();
}

class ReportTest : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    dir_ = "/tmp/rdesign-report-test-" + std::to_string(getpid()) + "-" + GetParam();
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_ / "artefacts");
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
};

TEST_P(ReportTest, APageFetchesNothingAndTheBrowserShowsItsFiguresAndPlots) {
  const std::string example = GetParam();
  const std::string kind = example.substr(0, example.find('_'));
  const std::string request = kExamples + example + ".request.json";
  const auto result = dir_ / "result.json";
  const RunResult run = testing::Run({kBin + "rdesign", kind, request, "--local", "--output",
                             result.string(), "--artifacts-dir", (dir_ / "artefacts").string()},
                            {}, 300s);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  int pngs = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir_ / "artefacts")) {
    pngs += entry.path().extension() == ".png";
  }
  ASSERT_GT(pngs, 0);
  const auto page = dir_ / "page.html";
  const RunResult report = testing::Run(
      {kBin + "rdesign", "report", result.string(), "--request", request, "--output", page.string()},
      {}, 120s);
  ASSERT_EQ(report.exit_code, 0) << report.err;
  const std::string html = FileText(page);
  EXPECT_NE(html.find("Content-Security-Policy\" content=\"default-src 'none'"), std::string::npos);
  for (const char* external : {"src=", "<link", "<script", "@import", "url(http", "href=\"http",
                               "href='http"}) {
    EXPECT_EQ(html.find(external), std::string::npos) << external;
  }
  const std::regex href("href=['\"]([^'\"]*)['\"]");
  for (auto m = std::sregex_iterator(html.begin(), html.end(), href); m != std::sregex_iterator();
       ++m) {
    EXPECT_EQ((*m)[1].str().front(), '#') << (*m)[0];  // references inside the page only
  }
  EXPECT_EQ(Count(html, "<svg"), pngs);

  const std::string chromium = Chromium();
  if (chromium.empty()) {
    const char* required = std::getenv("RDESIGN_BROWSER_REQUIRED");
    if (required != nullptr && std::string(required) == "1") FAIL() << "chromium is not installed";
    GTEST_SKIP() << "chromium is not installed (scripts/install-deps.sh installs it)";
  }
  const std::vector<std::string> browser = {
      chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
      "--user-data-dir=" + (dir_ / "profile").string(), "--host-resolver-rules=MAP * ~NOTFOUND"};
  std::vector<std::string> dump = browser;
  dump.insert(dump.end(), {"--dump-dom", "file://" + page.string()});
  const RunResult dom = testing::Run(dump, {}, 120s);
  ASSERT_EQ(dom.exit_code, 0) << dom.err;
  EXPECT_EQ(Count(dom.out, "<svg"), pngs);
  const json expected = *io::ReadJsonFile(result.string());
  const io::DesignKind* design = io::FindDesignKind(kind);
  int figures = 0;
  for (const auto& pointer : design->key_figures) {
    if (!expected.contains(json::json_pointer(pointer))) continue;
    ++figures;
    const std::string cell = "data-pointer=\"" + pointer + "\">" +
                             Shown(expected.at(json::json_pointer(pointer))) + "</td>";
    EXPECT_NE(dom.out.find(cell), std::string::npos) << cell;
  }
  EXPECT_GT(figures, 0);
  const auto shot = dir_ / "page.png";
  std::vector<std::string> screenshot = browser;
  screenshot.insert(screenshot.end(), {"--screenshot=" + shot.string(), "--window-size=1100,1600",
                                       "file://" + page.string()});
  const RunResult taken = testing::Run(screenshot, {}, 120s);
  ASSERT_EQ(taken.exit_code, 0) << taken.err;
  const std::string png = FileText(shot);
  ASSERT_GT(png.size(), 24u);
  EXPECT_EQ(png.substr(1, 3), "PNG");
  // IHDR: width and height, big-endian, at bytes 16-23.
  auto be32 = [&](int at) {
    return (static_cast<unsigned char>(png[at]) << 24) | (static_cast<unsigned char>(png[at + 1]) << 16) |
           (static_cast<unsigned char>(png[at + 2]) << 8) | static_cast<unsigned char>(png[at + 3]);
  };
  EXPECT_EQ(be32(16), 1100u);
  EXPECT_EQ(be32(20), 1600u);
}

INSTANTIATE_TEST_SUITE_P(Examples, ReportTest,
                         ::testing::Values("weighting_paper", "placement_modal_min_gain",
                                           "diagnose_motor_rig_case018"));

}  // namespace
}  // namespace rdesign::testing
