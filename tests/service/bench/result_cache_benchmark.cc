// The cost of rdesignd's result journal (service/result_cache.h): Remember() per reply with
// JournalSync::kEveryRecord (fdatasync per record) and kNone (write only), against the cache
// in memory only; Find(); and the replay on start. Reply sizes: 0.2 kB (an error or a small
// result), 6.7 kB (placement) and 64 kB (weighting), the sizes of README "The DDS service".
// The journal goes to $RDESIGN_BENCH_DIR (default /var/tmp): put it on the disk you deploy on.
//   build/bench/result_cache_benchmark
#include <benchmark/benchmark.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>

#include "result_cache.h"

namespace rdesign::service {
namespace {

namespace fs = std::filesystem;

fs::path BenchDir(const std::string& name) {
  const char* base = std::getenv("RDESIGN_BENCH_DIR");
  fs::path dir = fs::path(base != nullptr ? base : "/var/tmp") /
                 ("rdesign-result-cache-bench-" + std::to_string(getpid()) + "-" + name);
  fs::remove_all(dir);
  return dir;
}

// A result of about `bytes` bytes in CBOR: doubles, as the engines' results are.
nlohmann::json ResultOfSize(std::int64_t bytes) {
  nlohmann::json values = nlohmann::json::array();
  for (std::int64_t i = 0; i < bytes / 9; ++i) values.push_back(1.0 / (3.0 + i));
  return {{"summary", "benchmark"}, {"values", values}};
}

ResultCacheOptions Options(const fs::path& dir, JournalSync sync) {
  ResultCacheOptions options;
  options.capacity = 1024;  // the journal stays below 4 x 1024 records (compaction included)
  options.state_dir = dir.string();
  options.sync = sync;
  return options;
}

void Remember(benchmark::State& state, const std::string& name, bool journal, JournalSync sync) {
  const fs::path dir = BenchDir(name);
  ResultCacheOptions options = Options(dir, sync);
  if (!journal) options.state_dir.clear();
  auto cache = ResultCache::Open(options);
  if (!cache.ok()) {
    state.SkipWithError(cache.status().ToString().c_str());
    return;
  }
  const nlohmann::json result = ResultOfSize(state.range(0));
  std::uint64_t i = 0;
  for (auto _ : state) {
    const Status status =
        (*cache)->Remember("client#" + std::to_string(i++), Status::Ok(), 0.1, 70.0, &result);
    if (!status.ok()) state.SkipWithError(status.ToString().c_str());
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations()) * state.range(0));
  state.counters["compactions"] = static_cast<double>((*cache)->compactions());
  cache->reset();
  fs::remove_all(dir);
}

void BM_RememberInMemoryOnly(benchmark::State& state) {
  Remember(state, "memory", false, JournalSync::kNone);
}
void BM_RememberJournalWriteOnly(benchmark::State& state) {
  Remember(state, "write", true, JournalSync::kNone);
}
void BM_RememberJournalFdatasyncPerRecord(benchmark::State& state) {
  Remember(state, "fdatasync", true, JournalSync::kEveryRecord);
}
BENCHMARK(BM_RememberInMemoryOnly)->Arg(200)->Arg(6700)->Arg(64000);
BENCHMARK(BM_RememberJournalWriteOnly)->Arg(200)->Arg(6700)->Arg(64000);
BENCHMARK(BM_RememberJournalFdatasyncPerRecord)->Arg(200)->Arg(6700)->Arg(64000);

void BM_Find(benchmark::State& state) {
  ResultCacheOptions options;
  options.capacity = 1024;
  auto cache = ResultCache::Open(options);
  const nlohmann::json result = ResultOfSize(state.range(0));
  for (int i = 0; i < 1024; ++i) {
    (void)(*cache)->Remember("client#" + std::to_string(i), Status::Ok(), 0, 0, &result);
  }
  std::uint64_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize((*cache)->Find("client#" + std::to_string(i++ % 1024)));
  }
}
BENCHMARK(BM_Find)->Arg(200)->Arg(6700)->Arg(64000);

// Opening a journal of 1024 records (a full cache) or of 4096 records of distinct keys (the
// most the journal holds before compaction: 4 x capacity) of which the last 1024 are kept: what
// a restart adds before serving. Replay decodes only the records it keeps.
void BM_ReplayOnOpen(benchmark::State& state) {
  const fs::path dir = BenchDir("replay");
  const int records = static_cast<int>(state.range(1));
  {
    ResultCacheOptions options = Options(dir, JournalSync::kNone);
    options.compact_ratio = 1e9;  // keep every record
    auto cache = ResultCache::Open(options);
    const nlohmann::json result = ResultOfSize(state.range(0));
    for (int i = 0; i < records; ++i) {
      (void)(*cache)->Remember("client#" + std::to_string(i), Status::Ok(), 0, 0, &result);
    }
  }
  ResultCacheOptions options = Options(dir, JournalSync::kNone);
  options.compact_ratio = 1e9;  // measure the replay, not a compaction after it
  for (auto _ : state) {
    auto cache = ResultCache::Open(options);
    if (!cache.ok() || (*cache)->size() != 1024) state.SkipWithError("replay lost entries");
  }
  state.counters["journal_MB"] = static_cast<double>(fs::file_size(dir / "results.journal")) / 1e6;
  fs::remove_all(dir);
}
BENCHMARK(BM_ReplayOnOpen)
    ->ArgsProduct({{200, 6700, 64000}, {1024, 4096}})
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace rdesign::service

int main(int argc, char** argv) {
  spdlog::set_level(spdlog::level::warn);  // no replay/compaction log line per iteration
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
