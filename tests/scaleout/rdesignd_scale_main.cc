// rdesignd-scale: the real rdesignd (service/service_main.h) with the product kinds plus one
// test-only kind for the scale-out tests, `test_spin`: pure CPU work of a known cost on the
// worker thread, so that the throughput of one and of two instances can be compared.
//
//   {"spin_ms": 50, "seed": 7}  ->  {"spin_ms": 50, "seed": 7, "checksum": x}
//
// The cost is measured on the thread's own CPU clock, so waiting for a core does not count as
// work. The result is deterministic (the checksum is that of the seed's first 4096 LCG steps;
// the rest of the loop feeds a sink that is not reported), so load tests can --verify it. It
// polls the RunControl every 4096 iterations (deadline, cancellation).
#include <time.h>

#include <cstdint>
#include <vector>

#include "rdesign/io/design_registry.h"
#include "rdesign/io/json_cursor.h"
#include "service_main.h"

namespace {

using rdesign::StatusOr;

double ThreadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec / 1e6;
}

struct SpinRequest {
  double spin_ms = 0;
  int64_t seed = 0;
};

StatusOr<SpinRequest> ParseSpin(const nlohmann::json& request) {
  const rdesign::io::JsonCursor root = rdesign::io::JsonCursor::Root(request);
  SpinRequest out;
  if (!root.IsObject()) return rdesign::InvalidArgument("$", "must be an object");
  out.spin_ms = root.Member("spin_ms").AsNumber(rdesign::io::NumberRule::Between(0, 60000));
  if (auto seed = root.OptionalMember("seed")) out.seed = seed->AsInteger(0, 1LL << 40);
  root.ExpectOnlyKeys({"spin_ms", "seed"});
  RDESIGN_RETURN_IF_ERROR(root.status());
  return out;
}

rdesign::io::DesignKind SpinKind() {
  rdesign::io::DesignKind kind;
  kind.name = "test_spin";
  kind.summary = "test only: spin_ms of CPU work on the worker thread";
  kind.validate = [](const nlohmann::json& request) { return ParseSpin(request).status(); };
  kind.run = [](const nlohmann::json& request,
                const rdesign::RunControl& control) -> StatusOr<nlohmann::json> {
    RDESIGN_ASSIGN_OR_RETURN(SpinRequest parsed, ParseSpin(request));
    const double start = ThreadCpuMs();
    const auto block = [](uint64_t state) {
      for (int i = 0; i < 4096; ++i) {
        state = state * 6364136223846793005ULL + 1442695040888963407ULL;  // LCG step
      }
      return state;
    };
    const uint64_t checksum = block(static_cast<uint64_t>(parsed.seed) * 2654435761u + 1);
    volatile uint64_t sink = checksum;
    while (ThreadCpuMs() - start < parsed.spin_ms) {
      sink = block(sink);
      RDESIGN_RETURN_IF_ERROR(control.Check("test_spin"));
    }
    nlohmann::json result;
    result["spin_ms"] = parsed.spin_ms;
    result["seed"] = parsed.seed;
    result["checksum"] = checksum >> 11;
    return result;
  };
  kind.write_artifacts = nullptr;
  return kind;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<rdesign::io::DesignKind> kinds = rdesign::io::DesignKinds();
  kinds.push_back(SpinKind());
  return rdesign::service::ServiceMain(argc, argv, std::move(kinds));
}
