#include "service/test_kinds.h"

#include <chrono>
#include <filesystem>
#include <stdexcept>
#include <thread>

#include "rdesign/io/json_cursor.h"

namespace rdesign::testing {
namespace {

struct SleepRequest {
  double value = 0;
  double sleep_ms = 0;
  std::vector<double> payload;
  std::string fail;
  std::string release_file;
};

StatusOr<SleepRequest> Parse(const nlohmann::json& request) {
  if (!request.is_object()) return InvalidArgument("$", "must be an object");
  for (const auto& [key, value] : request.items()) {
    if (key != "value" && key != "sleep_ms" && key != "payload" && key != "fail" &&
        key != "release_file") {
      return InvalidArgument("$." + key, "unknown key");
    }
  }
  const io::JsonCursor root = io::JsonCursor::Root(request);
  SleepRequest out;
  out.value = root.Member("value").AsNumber();
  if (auto sleep = root.OptionalMember("sleep_ms")) {
    out.sleep_ms = sleep->AsNumber(io::NumberRule::Between(0, 60000));
  }
  if (auto payload = root.OptionalMember("payload")) {
    out.payload = payload->AsNumberArray(io::NumberRule::Any());
  }
  if (auto fail = root.OptionalMember("fail")) {
    out.fail = fail->AsEnum({"INFEASIBLE", "THROW"});
  }
  if (auto release = root.OptionalMember("release_file")) out.release_file = release->AsString();
  RDESIGN_RETURN_IF_ERROR(root.status());
  return out;
}

}  // namespace

io::DesignKind TestSleepKind() {
  io::DesignKind kind;
  kind.name = "test_sleep";
  kind.summary = "test only: sleeps, polls the run control, echoes its payload";
  kind.validate = [](const nlohmann::json& request) { return Parse(request).status(); };
  kind.run = [](const nlohmann::json& request,
                const RunControl& control) -> StatusOr<nlohmann::json> {
    RDESIGN_ASSIGN_OR_RETURN(SleepRequest parsed, Parse(request));
    const auto start = std::chrono::steady_clock::now();
    const auto end = start + std::chrono::microseconds(static_cast<long>(parsed.sleep_ms * 1e3));
    while (std::chrono::steady_clock::now() < end) {
      RDESIGN_RETURN_IF_ERROR(control.Check("test_sleep"));
      if (!parsed.release_file.empty() && std::filesystem::exists(parsed.release_file)) break;
      const double done =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
              .count();
      control.Report(done / parsed.sleep_ms, "sleeping");
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    if (parsed.fail == "INFEASIBLE") return Infeasible("told to be infeasible");
    if (parsed.fail == "THROW") throw std::runtime_error("told to throw");
    double sum = 0;
    for (double x : parsed.payload) sum += x;
    nlohmann::json result;
    result["value"] = parsed.value;
    result["doubled"] = 2 * parsed.value;
    result["sum"] = sum;
    result["payload"] = parsed.payload;
    result["timing_ms"] =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    return result;
  };
  kind.write_artifacts = nullptr;
  return kind;
}

std::vector<io::DesignKind> KindsWithTestKinds() {
  std::vector<io::DesignKind> kinds = io::DesignKinds();
  kinds.push_back(TestSleepKind());
  return kinds;
}

}  // namespace rdesign::testing
