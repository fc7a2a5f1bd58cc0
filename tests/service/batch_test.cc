// `rdesign batch` (clients/common/batch.h): bad job lines refused with their line before
// anything runs, outcomes that match the same requests run one by one, failures recorded without
// stopping the batch, --resume after a partial last line and after a SIGKILL mid-run (every id
// answered exactly once, none recomputed), over two real rdesignd instances. `rdesign sweep`
// (clients/common/sweep.h): refusals at their JSON path, the expansion's order and values, the
// table against the outcomes.
#include "common/batch.h"
#include "common/sweep.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include "rdesign/io/json_cursor.h"
#include "service/process.h"

namespace rdesign::testing {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

const std::string kBin = std::string(RDESIGN_BINARY_DIR) + "/bin/";
const std::string kExamples = std::string(RDESIGN_SOURCE_DIR) + "/examples/";
const std::string kProfiles = std::string(RDESIGN_SOURCE_DIR) + "/deploy/rdesign-dds-profiles.xml";

int TestDomain() { return 10 + static_cast<int>(getpid() % 200); }

// The complete outcome lines of a file (one being written may be cut short).
std::vector<json> Lines(const std::filesystem::path& path) {
  std::vector<json> lines;
  std::ifstream in(path);
  for (std::string text; std::getline(in, text);) {
    json line = json::parse(text, nullptr, false);
    if (!line.is_discarded()) lines.push_back(std::move(line));
  }
  return lines;
}

std::string FileText(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

json WithoutTimings(json value) {
  if (value.is_object()) {
    value.erase("timing_ms");
    for (auto& [key, member] : value.items()) member = WithoutTimings(member);
  } else if (value.is_array()) {
    for (auto& element : value) element = WithoutTimings(element);
  }
  return value;
}

class BatchTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = "/tmp/rdesign-batch-test-" + std::to_string(getpid()) + "-" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name();
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path Write(const std::string& name, const std::string& text) const {
    std::ofstream(dir_ / name) << text;
    return dir_ / name;
  }
  std::map<std::string, std::string> Env() const {
    return {{"RDESIGN_DOMAIN", std::to_string(TestDomain())},
            {"RDESIGN_DDS_PROFILE", "rdesign_udp"},
            {"RDESIGN_DDS_PROFILES_FILE", kProfiles}};
  }
  std::filesystem::path dir_;
};

// The status of ReadJobs on a file whose line 3 is `bad` (lines 1 and 2 are good).
Status ThirdLineRefusal(const std::filesystem::path& dir, const std::string& bad) {
  const std::filesystem::path path = dir / "jobs.jsonl";
  std::ofstream(path) << "{\"id\": \"a\", \"kind\": \"weighting\", \"request\": {}}\n\n"
                      << bad << "\n";
  return batch::ReadJobs(path).status();
}

TEST_F(BatchTest, EveryBadJobLineIsRefusedNamingItsLineAndMember) {
  const std::string at = (dir_ / "jobs.jsonl").string() + ":3: ";
  struct Case {
    std::string line, path, words;
  };
  const std::vector<Case> cases = {
      {"{\"id\": \"b\", \"kind\": ", "$", "not valid JSON"},
      {"[1, 2]", "$", "must be an object"},
      {"{\"kind\": \"weighting\", \"request\": {}}", "$.id", "required"},
      {"{\"id\": \"a b\", \"kind\": \"weighting\", \"request\": {}}", "$.id", "characters"},
      {"{\"id\": \"a\", \"kind\": \"weighting\", \"request\": {}}", "$.id", "first on line 1"},
      {"{\"id\": \"b\", \"kind\": \"wieghting\", \"request\": {}}", "$.kind", "unknown kind"},
      {"{\"id\": \"b\", \"kind\": \"weighting\"}", "$", "exactly one of request"},
      {"{\"id\": \"b\", \"kind\": \"weighting\", \"request\": {}, \"request_file\": \"x\"}", "$",
       "exactly one of request"},
      {"{\"id\": \"b\", \"kind\": \"weighting\", \"request\": 3}", "$.request", "object"},
      {"{\"id\": \"b\", \"kind\": \"weighting\", \"request_file\": \"missing.json\"}",
       "$.request_file", "missing.json"},
      {"{\"id\": \"b\", \"kind\": \"weighting\", \"request\": {}, \"priority\": 1}", "$.priority",
       "unknown member"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.line);
    const Status s = ThirdLineRefusal(dir_, c.line);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(s.field_path(), at + c.path);
    EXPECT_NE(s.message().find(c.words), std::string::npos) << s.message();
  }
}

TEST_F(BatchTest, RequestFilesResolveAgainstTheJobsFileAndBlankLinesAreSkipped) {
  Write("w.json", FileText(kExamples + "weighting_paper.request.json"));
  const auto path = Write("jobs.jsonl",
                          "\n{\"id\": \"w\", \"kind\": \"weighting\", \"request_file\": \"w.json\"}\n"
                          "   \n{\"id\": \"d\", \"kind\": \"diagnose\", \"request\": {\"x\": 1}}\n");
  auto jobs = batch::ReadJobs(path);
  ASSERT_TRUE(jobs.ok()) << jobs.status().ToString();
  ASSERT_EQ(jobs->size(), 2u);
  EXPECT_EQ((*jobs)[0].line, 2);
  EXPECT_EQ((*jobs)[0].request, *io::ReadJsonFile(kExamples + "weighting_paper.request.json"));
  EXPECT_EQ((*jobs)[1].line, 4);
  EXPECT_EQ((*jobs)[1].request, json({{"x", 1}}));
}

TEST_F(BatchTest, APartialLastOutcomeLineIsCutOffAndTheCompleteOnesCount) {
  const std::string complete =
      "{\"id\": \"a\", \"status\": \"OK\"}\n{\"id\": \"b\", \"status\": \"INFEASIBLE\"}\n";
  const auto path = Write("out.jsonl", complete + "{\"id\": \"c\", \"sta");
  auto answered = batch::ReadAnswered(path);
  ASSERT_TRUE(answered.ok());
  EXPECT_EQ(*answered, (std::map<std::string, std::string>{{"a", "OK"}, {"b", "INFEASIBLE"}}));
  EXPECT_EQ(FileText(path), complete);
}

// Three jobs in this process: two designs and a bad request. The outcome lines carry what the
// same requests give when run one by one with `rdesign KIND --local`.
TEST_F(BatchTest, LocalOutcomesMatchSingleRunsAndAFailedJobIsRecorded) {
  const auto jobs = Write(
      "jobs.jsonl",
      "{\"id\": \"w1\", \"kind\": \"weighting\", \"request_file\": \"" + kExamples +
          "weighting_paper.request.json\"}\n"
          "{\"id\": \"bad\", \"kind\": \"weighting\", \"request\": {\"plant\": 3}}\n"
          "{\"id\": \"p1\", \"kind\": \"placement\", \"request_file\": \"" +
          kExamples + "placement_modal_min_gain.request.json\"}\n");
  const auto out = dir_ / "out.jsonl";
  const RunResult run = testing::Run({kBin + "rdesign", "batch", jobs.string(), "--output", out.string(),
                             "--local", "--jobs", "2", "--results-dir", (dir_ / "res").string(),
                             "--no-progress"},
                            {}, 300s);
  EXPECT_EQ(run.exit_code, 1) << run.err;  // a job failed
  std::map<std::string, json> by_id;
  for (const json& line : Lines(out)) {
    EXPECT_TRUE(by_id.emplace(line["id"], line).second) << "twice: " << line["id"];
  }
  ASSERT_EQ(by_id.size(), 3u);
  EXPECT_EQ(by_id["bad"]["status"], "INVALID_ARGUMENT");
  EXPECT_EQ(by_id["bad"]["field_path"], "$.plant");
  EXPECT_EQ(by_id["bad"]["line"], 2);
  const std::map<std::string, std::pair<std::string, std::string>> singles = {
      {"w1", {"weighting", "weighting_paper"}}, {"p1", {"placement", "placement_modal_min_gain"}}};
  for (const auto& [id, kind_and_example] : singles) {
    SCOPED_TRACE(id);
    const auto single = dir_ / (id + ".single.json");
    const RunResult one = testing::Run({kBin + "rdesign", kind_and_example.first,
                               kExamples + kind_and_example.second + ".request.json", "--local",
                               "--no-artifacts", "--output", single.string()},
                              {}, 300s);
    ASSERT_EQ(one.exit_code, 0) << one.err;
    const json expected = *io::ReadJsonFile(single.string());
    const json& line = by_id[id];
    EXPECT_EQ(line["status"], "OK");
    ASSERT_FALSE(line["figures"].empty());
    for (const auto& [pointer, value] : line["figures"].items()) {
      EXPECT_EQ(value, expected.at(json::json_pointer(pointer))) << pointer;
    }
    const json summary = expected.contains("summary") ? expected["summary"]
                                                      : expected["design"]["summary"];
    EXPECT_EQ(line["summary"], summary);
    const json kept = *io::ReadJsonFile(line["result_file"].get<std::string>());
    EXPECT_EQ(WithoutTimings(kept), WithoutTimings(expected));
  }
}

TEST_F(BatchTest, ABadLineStopsTheBatchBeforeAnythingRuns) {
  const auto jobs = Write("jobs.jsonl",
                          "{\"id\": \"w1\", \"kind\": \"weighting\", \"request_file\": \"" +
                              kExamples + "weighting_paper.request.json\"}\n"
                              "{\"id\": \"w1\", \"kind\": \"weighting\", \"request\": {}}\n");
  const auto out = dir_ / "out.jsonl";
  const RunResult run = testing::Run(
      {kBin + "rdesign", "batch", jobs.string(), "--output", out.string(), "--local"}, {}, 60s);
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find(jobs.string() + ":2: $.id"), std::string::npos) << run.err;
  EXPECT_FALSE(std::filesystem::exists(out));
}

TEST_F(BatchTest, ResumeKeepsAnsweredIdsAndRunsOnlyTheRest) {
  const auto jobs = Write("jobs.jsonl",
                          "{\"id\": \"w1\", \"kind\": \"weighting\", \"request_file\": \"" +
                              kExamples + "weighting_paper.request.json\"}\n"
                              "{\"id\": \"w2\", \"kind\": \"weighting\", \"request_file\": \"" +
                              kExamples + "weighting_experiments.request.json\"}\n");
  // w1 answered by an earlier run (its line marked so a recomputation would show), then a line
  // cut short by a kill.
  const std::string earlier =
      "{\"id\": \"w1\", \"kind\": \"weighting\", \"status\": \"OK\", \"summary\": \"earlier\"}\n";
  const auto out = Write("out.jsonl", earlier + "{\"id\": \"w2\", \"kind\": \"weigh");
  const RunResult refused =
      testing::Run({kBin + "rdesign", "batch", jobs.string(), "--output", out.string(), "--local"}, {}, 60s);
  EXPECT_EQ(refused.exit_code, 2);
  EXPECT_NE(refused.err.find("--output"), std::string::npos) << refused.err;
  const RunResult run = testing::Run({kBin + "rdesign", "batch", jobs.string(), "--output", out.string(),
                             "--local", "--resume", "--no-progress"},
                            {}, 300s);
  EXPECT_EQ(run.exit_code, 0) << run.err;
  const std::vector<json> lines = Lines(out);
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[0], json::parse(earlier));
  EXPECT_EQ(lines[1]["id"], "w2");
  EXPECT_EQ(lines[1]["status"], "OK");
  EXPECT_NE(run.err.find("1 answered before"), std::string::npos) << run.err;
}

// Two rdesignd instances; the batch is SIGKILLed once some outcomes are written and resumed:
// every id is answered exactly once, the lines written before the kill stay as they were.
TEST_F(BatchTest, OverTwoInstancesAKilledBatchResumesWithoutLossOrRepeats) {
  const json base = *io::ReadJsonFile(kExamples + "placement_modal_min_gain.request.json");
  std::string text;
  const int n = 40;
  for (int k = 0; k < n; ++k) {
    json request = base;
    request["verification"]["seed"] = k + 1;
    text += json{{"id", "p" + std::to_string(k)}, {"kind", "placement"}, {"request", request}}
                .dump() +
            "\n";
  }
  const auto jobs = Write("jobs.jsonl", text);
  std::vector<Process> daemons;
  for (const std::string id : {"batch-a", "batch-b"}) {
    daemons.emplace_back(std::vector<std::string>{kBin + "rdesignd", "--instance-id", id,
                                                  "--workers", "1", "--status-period-ms", "200"},
                         Env(), (dir_ / (id + ".log")).string());
  }
  const auto out = dir_ / "out.jsonl";
  const std::vector<std::string> argv = {kBin + "rdesign", "batch",       jobs.string(),
                                         "--output",       out.string(),  "--concurrency",
                                         "4",              "--no-progress"};
  Process first(argv, Env(), (dir_ / "first.log").string());
  // The event that matters: some outcomes written, the batch not finished.
  for (int i = 0; i < 6000 && Lines(out).size() < 5; ++i) std::this_thread::sleep_for(10ms);
  first.Signal(SIGKILL);
  first.Wait(10s);
  std::string before = FileText(out);
  before = before.substr(0, before.rfind('\n') + 1);  // a line cut by the kill is not kept
  std::vector<std::string> resume = argv;
  resume.push_back("--resume");
  const RunResult second = testing::Run(resume, Env(), 300s);
  EXPECT_EQ(second.exit_code, 0) << second.err;
  const std::string after = FileText(out);
  EXPECT_EQ(after.substr(0, before.size()), before);
  std::set<std::string> ids;
  for (const json& line : Lines(out)) {
    EXPECT_TRUE(ids.insert(line["id"].get<std::string>()).second) << "twice: " << line["id"];
    EXPECT_EQ(line["status"], "OK") << line.dump();
    EXPECT_TRUE(line["instance"] == "batch-a" || line["instance"] == "batch-b") << line.dump();
    EXPECT_EQ(line["figures"]["/design/ipopt_status"], "Solve_Succeeded");
  }
  EXPECT_EQ(ids.size(), static_cast<size_t>(n));
  EXPECT_LT(std::count(before.begin(), before.end(), '\n'), n) << "the kill came too late";
}


Status SweepRefusal(const std::filesystem::path& dir, const json& parameters,
                    const std::string& combine = "grid") {
  const auto path = dir / "sweep.json";
  std::ofstream(path) << json{{"kind", "placement"},
                              {"base_file", kExamples + "placement_modal_min_gain.request.json"},
                              {"parameters", parameters},
                              {"combine", combine}}
                             .dump();
  return sweep::ReadSweep(path).status();
}

TEST_F(BatchTest, SweepFileErrorsNameTheirJsonPath) {
  struct Case {
    json parameters;
    std::string combine, path, words;
  };
  const json sigma = {{"pointer", "/design/required_sigma"}, {"values", {1, 2}}};
  const std::vector<Case> cases = {
      {json::array({{{"pointer", "/design/no_such"}, {"values", {1}}}}), "grid",
       "$.parameters[0].pointer", "does not exist"},
      {json::array({{{"pointer", "design"}, {"values", {1}}}}), "grid", "$.parameters[0].pointer",
       "not a JSON pointer"},
      {json::array({sigma, {{"pointer", "/verification/seed"}, {"values", {1, 2, 3}}}}), "zip",
       "$.parameters[1]", "as many values"},
      {json::array({{{"pointer", "/design/required_sigma"},
                     {"range", {{"from", 1}, {"to", 2}, {"count", 1}}}}}),
       "grid", "$.parameters[0].range.count", "[2, "},
      {json::array({{{"pointer", "/design/required_sigma"},
                     {"range", {{"from", -1}, {"to", 2}, {"count", 3}, {"scale", "log"}}}}}),
       "grid", "$.parameters[0].range.scale", "> 0"},
      {json::array({{{"pointer", "/verification/seed"},
                     {"random", {{"low", 5}, {"high", 5}, {"count", 3}, {"seed", 1}}}}}),
       "grid", "$.parameters[0].random.high", "> low"},
      {json::array({{{"pointer", "/design/required_sigma"}, {"values", json::array()}}}), "grid",
       "$.parameters[0].values", "non-empty"},
      {json::array({{{"pointer", "/design/required_sigma"}, {"values", {1}}, {"step", 1}}}),
       "grid", "$.parameters[0].step", "unknown member"},
      {json::array({sigma}), "cartesian", "$.combine", "grid"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.parameters.dump());
    const Status s = SweepRefusal(dir_, c.parameters, c.combine);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(s.field_path(), c.path);
    EXPECT_NE(s.message().find(c.words), std::string::npos) << s.message();
  }
}

TEST_F(BatchTest, ASweepExpandsEveryCombinationLastParameterFastest) {
  const json base = *io::ReadJsonFile(kExamples + "placement_modal_min_gain.request.json");
  const auto path = dir_ / "sweep.json";
  std::ofstream(path) << json{
      {"kind", "placement"},
      {"base", base},
      {"parameters",
       {{{"pointer", "/design/max_pole_modulus"},
         {"range", {{"from", 1}, {"to", 100}, {"count", 3}, {"scale", "log"}}}},
        {{"pointer", "/verification/seed"}, {"values", {7, 8}}}}}}.dump();
  auto sweep = sweep::ReadSweep(path);
  ASSERT_TRUE(sweep.ok()) << sweep.status().ToString();
  const std::vector<batch::Job> jobs = sweep::Expand(*sweep);
  ASSERT_EQ(jobs.size(), 6u);
  const double modulus[] = {1.0, 10.0, 100.0};
  for (int k = 0; k < 6; ++k) {
    SCOPED_TRACE(k);
    EXPECT_EQ(jobs[k].id, "sweep-0000" + std::to_string(k + 1));
    json expected = base;
    expected["verification"]["seed"] = 7 + k % 2;
    const double m = jobs[k].request["design"]["max_pole_modulus"].get<double>();
    EXPECT_NEAR(m, modulus[k / 2], 1e-12 * modulus[k / 2]);
    expected["design"]["max_pole_modulus"] = m;
    EXPECT_EQ(jobs[k].request, expected);
  }
}

TEST_F(BatchTest, SeededDrawsRepeatWithTheirSeedAndStayInTheirInterval) {
  auto draws = [&](int seed, bool integer) {
    const auto path = dir_ / "sweep.json";
    std::ofstream(path) << json{
        {"kind", "placement"},
        {"base_file", kExamples + "placement_modal_min_gain.request.json"},
        {"parameters",
         {{{"pointer", "/verification/seed"},
           {"random",
            {{"low", 10}, {"high", 20}, {"count", 50}, {"seed", seed}, {"integer", integer}}}}}}}
                               .dump();
    return sweep::ReadSweep(path)->parameters[0].values;
  };
  const auto a = draws(1, false);
  EXPECT_EQ(a, draws(1, false));
  EXPECT_NE(a, draws(2, false));
  std::set<double> distinct;
  for (const json& v : a) {
    EXPECT_GE(v.get<double>(), 10.0);
    EXPECT_LT(v.get<double>(), 20.0);
    distinct.insert(v.get<double>());
  }
  EXPECT_EQ(distinct.size(), a.size());
  for (const json& v : draws(3, true)) {
    EXPECT_TRUE(v.is_number_integer());
    EXPECT_GE(v.get<int>(), 10);
    EXPECT_LT(v.get<int>(), 20);
  }
}

TEST_F(BatchTest, ASweepsTableHoldsEachJobsPointAndFigures) {
  const auto path = dir_ / "sweep.json";
  std::ofstream(path) << json{
      {"kind", "placement"},
      {"base_file", kExamples + "placement_modal_min_gain.request.json"},
      {"parameters", {{{"pointer", "/design/required_sigma"}, {"values", {1.5, 2.5}}}}}}.dump();
  const auto out = dir_ / "sweep.jsonl";
  const RunResult run = testing::Run(
      {kBin + "rdesign", "sweep", path.string(), "--output", out.string(), "--local",
       "--no-progress", "--no-plots", "--table", "/design/sigma,/design/ipopt_status"},
      {}, 300s);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  std::map<std::string, json> by_id;
  for (const json& line : Lines(out)) by_id[line["id"]] = line;
  std::ifstream csv(dir_ / "sweep.csv");
  std::vector<std::string> rows;
  for (std::string row; std::getline(csv, row);) rows.push_back(row);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0], "id,status,/design/required_sigma,/design/sigma,/design/ipopt_status");
  const std::string required[] = {"1.5", "2.5"};
  for (int k = 0; k < 2; ++k) {
    const std::string id = "sweep-0000" + std::to_string(k + 1);
    const json& line = by_id.at(id);
    char sigma[40];
    std::snprintf(sigma, sizeof sigma, "%.10g", line["figures"]["/design/sigma"].get<double>());
    EXPECT_EQ(rows[k + 1], id + ",OK," + required[k] + "," + sigma + ",Solve_Succeeded");
    // The designed sigma meets what the swept request asked for.
    EXPECT_NEAR(line["figures"]["/design/sigma"].get<double>(), std::stod(required[k]), 1e-4);
  }
}

}  // namespace
}  // namespace rdesign::testing
