// ResultCache (service/result_cache.h): the replies rdesignd remembers for retries, in memory
// and in the journal that carries them across a restart. Every test works on its own directory
// and reopens the journal with a second ResultCache, as a restarted rdesignd would.
#include "result_cache.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>

namespace rdesign::service {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace std::chrono_literals;

class ResultCacheTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("rdesign-result-cache-" + std::to_string(getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
  }
  void TearDown() override {
    std::error_code ignored;
    fs::permissions(dir_, fs::perms::owner_all, ignored);
    fs::remove_all(dir_, ignored);
  }
  ResultCacheOptions Options(int capacity = 16) const {
    ResultCacheOptions options;
    options.capacity = capacity;
    options.state_dir = dir_.string();
    options.sync = JournalSync::kNone;  // the tests do not need the device flush
    return options;
  }
  std::unique_ptr<ResultCache> Open(const ResultCacheOptions& options,
                                    ResultCache::WallClock clock = nullptr) {
    auto opened = ResultCache::Open(options, std::move(clock));
    EXPECT_TRUE(opened.ok()) << opened.status().ToString();
    return opened.ok() ? std::move(*opened) : nullptr;
  }
  fs::path journal() const { return dir_ / "results.journal"; }
  std::uintmax_t JournalBytes() const { return fs::file_size(journal()); }
  void Remember(ResultCache& cache, const std::string& key, const json& result) {
    ASSERT_TRUE(cache.Remember(key, Status::Ok(), 0.25, 12.5, &result).ok());
  }

  fs::path dir_;
};

// A result whose every double must come back bit for bit (JSON text would lose NaN and inf).
json Awkward(double seed) {
  return {{"gain", seed + 0.1},
          {"tiny", 4.9406564584124654e-324 * seed},
          {"negative_zero", -0.0},
          {"nan", std::numeric_limits<double>::quiet_NaN()},
          {"inf", -std::numeric_limits<double>::infinity()},
          {"count", static_cast<std::uint64_t>(1) << 62},
          {"poles", {-1.0 / 3.0, 2.0 / 7.0 * seed}},
          {"summary", "design " + std::to_string(seed)}};
}

TEST(Crc32c, MatchesTheStandardCheckValue) {
  EXPECT_EQ(internal::Crc32c("123456789", 9), 0xE3069283u);  // RFC 3720 / iSCSI check value
  EXPECT_EQ(internal::Crc32c("", 0), 0u);
}

TEST(IsRememberedStatus, ShuttingDownAndResourceExhaustedAreComputedAgainOnRetry) {
  EXPECT_FALSE(IsRememberedStatus(StatusCode::kShuttingDown));
  EXPECT_FALSE(IsRememberedStatus(StatusCode::kResourceExhausted));
  for (StatusCode code :
       {StatusCode::kOk, StatusCode::kInvalidArgument, StatusCode::kInfeasible,
        StatusCode::kDeadlineExceeded, StatusCode::kCancelled, StatusCode::kInternal}) {
    EXPECT_TRUE(IsRememberedStatus(code)) << StatusCodeName(code);
  }
}

TEST_F(ResultCacheTest, RepliesRememberedByOneInstanceAreFoundBitForBitByTheNext) {
  const json first = Awkward(1), second = Awkward(2);
  {
    auto cache = Open(Options());
    Remember(*cache, "c#1", first);
    Remember(*cache, "c#2", second);
    ASSERT_TRUE(
        cache->Remember("c#3", InvalidArgument("$.plant.legs[1].R", "must be > 0"), 0, 0, nullptr)
            .ok());
  }
  auto cache = Open(Options());
  EXPECT_EQ(cache->replay().records, 3u);
  EXPECT_EQ(cache->replay().kept, 3u);
  EXPECT_EQ(cache->replay().dropped_bytes, 0u);
  for (const auto& [key, expected] : {std::pair{"c#1", first}, std::pair{"c#2", second}}) {
    const auto found = cache->Find(key);
    ASSERT_TRUE(found) << key;
    EXPECT_TRUE(found->status.ok());
    EXPECT_EQ(found->queue_ms, 0.25);
    EXPECT_EQ(found->run_ms, 12.5);
    ASSERT_TRUE(found->result);
    // Bit-exact doubles: the CBOR encodings and the text agree, NaN and -0 included.
    EXPECT_EQ(json::to_cbor(*found->result), json::to_cbor(expected)) << key;
    EXPECT_EQ(found->result->dump(), expected.dump());
    EXPECT_TRUE(std::isnan((*found->result)["nan"].get<double>()));
    EXPECT_TRUE(std::signbit((*found->result)["negative_zero"].get<double>()));
    const double tiny = (*found->result)["tiny"].get<double>();
    const double expected_tiny = expected["tiny"].get<double>();
    EXPECT_EQ(std::memcmp(&tiny, &expected_tiny, sizeof tiny), 0);
  }
  const auto error = cache->Find("c#3");
  ASSERT_TRUE(error);
  EXPECT_EQ(error->status.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(error->status.field_path(), "$.plant.legs[1].R");
  EXPECT_EQ(error->status.message(), "must be > 0");
  EXPECT_FALSE(error->result);
  EXPECT_FALSE(cache->Find("c#4"));
}

TEST(RequestFingerprint, DiffersWithTheDocumentOrTheKindAndIsNeverZero) {
  const json a = {{"value", 1.0}, {"sleep_ms", 5}};
  const json same = json::parse(R"({"sleep_ms": 5, "value": 1.0})");  // key order irrelevant
  EXPECT_EQ(RequestFingerprint("test_sleep", a), RequestFingerprint("test_sleep", same));
  EXPECT_NE(RequestFingerprint("test_sleep", a),
            RequestFingerprint("test_sleep", {{"value", 1.0 + 1e-15}, {"sleep_ms", 5}}));
  EXPECT_NE(RequestFingerprint("test_sleep", a), RequestFingerprint("placement", a));
  EXPECT_NE(RequestFingerprint("test_sleep", a), 0u);
  // FNV-1a 64 of the empty kind, the separator and "null" (computed independently): the same
  // in every process, so a journal's fingerprints hold after a restart.
  EXPECT_EQ(RequestFingerprint("", json()), 0xb4d24b59678288f2ull);
}

TEST_F(ResultCacheTest, TheRequestFingerprintIsReplayedWithTheReply) {
  const std::uint64_t fingerprint = RequestFingerprint("test_sleep", Awkward(7));
  {
    auto cache = Open(Options());
    const json result = Awkward(8);
    ASSERT_TRUE(cache->Remember("k#1", Status::Ok(), 0, 0, &result, fingerprint).ok());
    ASSERT_TRUE(cache->Remember("k#2", Status::Ok(), 0, 0, &result).ok());
  }
  auto cache = Open(Options());
  EXPECT_EQ(cache->Find("k#1")->request_fingerprint, fingerprint);
  EXPECT_EQ(cache->Find("k#2")->request_fingerprint, 0u);
}

TEST_F(ResultCacheTest, ALaterReplyOfAKeySupersedesTheEarlierOneOnReplay) {
  {
    auto cache = Open(Options());
    ASSERT_TRUE(cache->Remember("k#1", InternalError("first"), 0, 0, nullptr).ok());
    Remember(*cache, "k#1", Awkward(5));
  }
  auto cache = Open(Options());
  EXPECT_EQ(cache->replay().records, 2u);
  EXPECT_EQ(cache->size(), 1u);
  const auto found = cache->Find("k#1");
  ASSERT_TRUE(found);
  EXPECT_TRUE(found->status.ok());
  EXPECT_EQ(found->result->dump(), Awkward(5).dump());
}

TEST_F(ResultCacheTest, ShuttingDownAndResourceExhaustedAreNeitherKeptNorJournaled) {
  {
    auto cache = Open(Options());
    ASSERT_TRUE(
        cache->Remember("k#1", Status(StatusCode::kShuttingDown, "stopping"), 0, 0, nullptr).ok());
    ASSERT_TRUE(
        cache->Remember("k#2", Status(StatusCode::kResourceExhausted, "full"), 0, 0, nullptr).ok());
    EXPECT_FALSE(cache->Find("k#1"));
    EXPECT_FALSE(cache->Find("k#2"));
    EXPECT_EQ(cache->journal_records(), 0u);
  }
  EXPECT_EQ(JournalBytes(), 0u);
  auto cache = Open(Options());
  EXPECT_EQ(cache->replay().records, 0u);
}

TEST_F(ResultCacheTest, JournalTruncatedMidRecordReplaysTheCompleteRecordsAndDropsTheTornOne) {
  std::uintmax_t after_two = 0;
  {
    auto cache = Open(Options());
    Remember(*cache, "c#1", Awkward(1));
    Remember(*cache, "c#2", Awkward(2));
    after_two = JournalBytes();
    Remember(*cache, "c#3", Awkward(3));
  }
  const std::uintmax_t full = JournalBytes();
  // A crash in the middle of the third record's write.
  fs::resize_file(journal(), after_two + (full - after_two) / 2);
  {
    auto cache = Open(Options());
    EXPECT_EQ(cache->replay().records, 2u);
    EXPECT_EQ(cache->replay().bad_offset, after_two);
    EXPECT_EQ(cache->replay().dropped_bytes, (full - after_two) / 2);
    EXPECT_NE(cache->replay().bad_reason.find("torn"), std::string::npos)
        << cache->replay().bad_reason;
    EXPECT_TRUE(cache->Find("c#1"));
    EXPECT_TRUE(cache->Find("c#2"));
    EXPECT_FALSE(cache->Find("c#3"));
    // The torn tail is cut off, so what is appended now is reachable by the next replay.
    EXPECT_EQ(JournalBytes(), after_two);
    Remember(*cache, "c#4", Awkward(4));
  }
  auto cache = Open(Options());
  EXPECT_EQ(cache->replay().records, 3u);
  EXPECT_EQ(cache->replay().dropped_bytes, 0u);
  ASSERT_TRUE(cache->Find("c#4"));
  EXPECT_EQ(cache->Find("c#4")->result->dump(), Awkward(4).dump());
}

TEST_F(ResultCacheTest, JournalTruncatedInsideARecordHeaderKeepsTheRecordsBefore) {
  std::uintmax_t after_one = 0;
  {
    auto cache = Open(Options());
    Remember(*cache, "c#1", Awkward(1));
    after_one = JournalBytes();
    Remember(*cache, "c#2", Awkward(2));
  }
  fs::resize_file(journal(), after_one + 5);  // 5 of the 12 header bytes
  auto cache = Open(Options());
  EXPECT_EQ(cache->replay().records, 1u);
  EXPECT_EQ(cache->replay().bad_reason, "torn record header");
  EXPECT_TRUE(cache->Find("c#1"));
  EXPECT_FALSE(cache->Find("c#2"));
}

TEST_F(ResultCacheTest, AFlippedByteInARecordIsCaughtByTheChecksumAndReplayStopsThere) {
  std::uintmax_t after_one = 0, after_two = 0;
  {
    auto cache = Open(Options());
    Remember(*cache, "c#1", Awkward(1));
    after_one = JournalBytes();
    Remember(*cache, "c#2", Awkward(2));
    after_two = JournalBytes();
    Remember(*cache, "c#3", Awkward(3));
  }
  {
    // One bit of the second record's payload, past its 12-byte header.
    std::fstream file(journal(), std::ios::in | std::ios::out | std::ios::binary);
    const std::streamoff at =
        static_cast<std::streamoff>(after_one + 12 + (after_two - after_one - 12) / 2);
    file.seekg(at);
    char byte = 0;
    file.read(&byte, 1);
    byte = static_cast<char>(byte ^ 0x10);
    file.seekp(at);
    file.write(&byte, 1);
  }
  auto cache = Open(Options());
  EXPECT_EQ(cache->replay().bad_reason, "checksum mismatch");
  EXPECT_EQ(cache->replay().bad_offset, after_one);
  EXPECT_EQ(cache->replay().records, 1u);
  EXPECT_TRUE(cache->Find("c#1"));
  EXPECT_FALSE(cache->Find("c#2"));
  EXPECT_FALSE(cache->Find("c#3"));  // after the corrupt record: not trusted
  EXPECT_EQ(JournalBytes(), after_one);
}

TEST_F(ResultCacheTest, GarbageInsteadOfARecordHeaderIsCaughtByTheMagic) {
  {
    auto cache = Open(Options());
    Remember(*cache, "c#1", Awkward(1));
  }
  const std::uintmax_t after_one = JournalBytes();
  std::ofstream(journal(), std::ios::app | std::ios::binary) << "this is no record at all";
  auto cache = Open(Options());
  EXPECT_EQ(cache->replay().bad_reason, "bad record magic");
  EXPECT_EQ(cache->replay().bad_offset, after_one);
  EXPECT_TRUE(cache->Find("c#1"));
}

TEST_F(ResultCacheTest, LruEvictsTheLeastRecentlyUsedAndReplayKeepsAtMostTheCapacity) {
  {
    auto cache = Open(Options(2));
    Remember(*cache, "a", Awkward(1));
    Remember(*cache, "b", Awkward(2));
    ASSERT_TRUE(cache->Find("a"));  // b is now the least recently used
    Remember(*cache, "c", Awkward(3));
    EXPECT_EQ(cache->size(), 2u);
    EXPECT_TRUE(cache->Find("a"));
    EXPECT_FALSE(cache->Find("b"));
    EXPECT_TRUE(cache->Find("c"));
    Remember(*cache, "d", Awkward(4));
    Remember(*cache, "e", Awkward(5));
  }
  // Replay reads all five records but keeps only the two written last.
  auto cache = Open(Options(2));
  EXPECT_EQ(cache->replay().records, 5u);
  EXPECT_EQ(cache->replay().kept, 2u);
  EXPECT_EQ(cache->size(), 2u);
  EXPECT_TRUE(cache->Find("d"));
  EXPECT_TRUE(cache->Find("e"));
}

TEST_F(ResultCacheTest, EntriesOlderThanTheTtlAreNotServedNorReplayed) {
  auto now = std::make_shared<std::chrono::system_clock::time_point>(
      std::chrono::system_clock::time_point(std::chrono::hours(24 * 365 * 50)));
  auto clock = [now] { return *now; };
  ResultCacheOptions options = Options();
  options.ttl_s = 10;
  {
    auto cache = Open(options, clock);
    Remember(*cache, "old", Awkward(1));
    *now += 8s;
    Remember(*cache, "young", Awkward(2));
    *now += 3s;  // old is 11 s old, young 3 s
    EXPECT_FALSE(cache->Find("old"));
    EXPECT_TRUE(cache->Find("young"));
  }
  auto cache = Open(options, clock);
  EXPECT_EQ(cache->replay().records, 2u);
  EXPECT_EQ(cache->replay().expired, 1u);
  EXPECT_EQ(cache->replay().kept, 1u);
  EXPECT_FALSE(cache->Find("old"));
  EXPECT_TRUE(cache->Find("young"));
  *now += 8s;
  EXPECT_FALSE(cache->Find("young"));
}

TEST_F(ResultCacheTest, ZeroTtlNeverExpires) {
  auto now = std::make_shared<std::chrono::system_clock::time_point>();
  ResultCacheOptions options = Options();
  options.ttl_s = 0;
  auto cache = Open(options, [now] { return *now; });
  Remember(*cache, "k", Awkward(1));
  *now += std::chrono::hours(24 * 3650);
  EXPECT_TRUE(cache->Find("k"));
}

TEST_F(ResultCacheTest, CompactionRewritesTheJournalWithExactlyTheLiveEntries) {
  ResultCacheOptions options = Options(4);
  options.compact_ratio = 2;
  options.compact_min_records = 8;
  {
    auto cache = Open(options);
    // Compaction when records > 2 x 4 live: at the 9th append (-> 4 records), then after five
    // more (4 + 5 = 9 > 8) at the 14th.
    for (int i = 0; i < 13; ++i) {
      Remember(*cache, "k" + std::to_string(i), Awkward(i));
      EXPECT_EQ(cache->compactions(), i >= 8 ? 1u : 0u) << i;
    }
    EXPECT_EQ(cache->journal_records(), 8u);
    Remember(*cache, "k13", Awkward(13));
    EXPECT_EQ(cache->compactions(), 2u);
    EXPECT_EQ(cache->journal_records(), 4u);
    EXPECT_EQ(cache->size(), 4u);
  }
  EXPECT_FALSE(fs::exists(dir_ / "results.journal.compact"));
  auto cache = Open(options);
  EXPECT_EQ(cache->replay().records, 4u);  // exactly the live entries, nothing else
  EXPECT_EQ(cache->replay().dropped_bytes, 0u);
  for (int i = 10; i < 14; ++i) {
    const auto found = cache->Find("k" + std::to_string(i));
    ASSERT_TRUE(found) << i;
    EXPECT_EQ(found->result->dump(), Awkward(i).dump());
  }
  EXPECT_FALSE(cache->Find("k9"));
}

TEST_F(ResultCacheTest, CompactionLeavesExpiredEntriesOut) {
  auto now = std::make_shared<std::chrono::system_clock::time_point>(
      std::chrono::system_clock::time_point(std::chrono::hours(24 * 365 * 50)));
  auto clock = [now] { return *now; };
  ResultCacheOptions options = Options(100);
  options.ttl_s = 60;
  options.compact_ratio = 2;
  options.compact_min_records = 4;
  {
    auto cache = Open(options, clock);
    for (int i = 0; i < 3; ++i) Remember(*cache, "old" + std::to_string(i), Awkward(i));
    *now += 120s;  // the three are expired; the next append drops them, then compacts
    Remember(*cache, "new", Awkward(9));
    EXPECT_EQ(cache->compactions(), 1u);
    EXPECT_EQ(cache->journal_records(), 1u);
  }
  auto cache = Open(options, clock);
  EXPECT_EQ(cache->replay().records, 1u);
  EXPECT_TRUE(cache->Find("new"));
}

TEST_F(ResultCacheTest, ASecondInstanceOnTheSameStateDirIsRefusedNamingTheFlag) {
  auto first = Open(Options());
  auto second = ResultCache::Open(Options());
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(second.status().field_path(), "--state-dir");
  EXPECT_NE(second.status().message().find("in use by another rdesignd (pid " +
                                           std::to_string(getpid()) + ")"),
            std::string::npos)
      << second.status().message();
  first.reset();
  EXPECT_TRUE(ResultCache::Open(Options()).ok());  // the lock goes with its holder
}

TEST_F(ResultCacheTest, AStateDirThatCannotBeCreatedIsRefusedNamingTheFlag) {
  fs::create_directories(dir_);
  std::ofstream(dir_ / "a-file") << "x";
  ResultCacheOptions options = Options();
  options.state_dir = (dir_ / "a-file" / "state").string();
  auto opened = ResultCache::Open(options);
  ASSERT_FALSE(opened.ok());
  EXPECT_EQ(opened.status().field_path(), "--state-dir");
  EXPECT_NE(opened.status().message().find(options.state_dir), std::string::npos);
}

TEST_F(ResultCacheTest, AReadOnlyStateDirIsRefusedNamingTheFlag) {
  if (geteuid() == 0) GTEST_SKIP() << "root writes into a read-only directory";
  fs::create_directories(dir_);
  fs::permissions(dir_, fs::perms::owner_read | fs::perms::owner_exec);
  auto opened = ResultCache::Open(Options());
  ASSERT_FALSE(opened.ok());
  EXPECT_EQ(opened.status().field_path(), "--state-dir");
  EXPECT_NE(opened.status().message().find("not writable"), std::string::npos)
      << opened.status().message();
}

TEST_F(ResultCacheTest, WithoutAStateDirNothingIsWritten) {
  ResultCacheOptions options = Options();
  options.state_dir.clear();
  auto cache = Open(options);
  Remember(*cache, "k", Awkward(1));
  EXPECT_TRUE(cache->Find("k"));
  EXPECT_EQ(cache->journal_records(), 0u);
  EXPECT_FALSE(fs::exists(dir_));
}

TEST(ResultCacheOptions, BadValuesNameTheirFlag) {
  ResultCacheOptions options;
  options.capacity = -1;
  EXPECT_EQ(options.Validate().field_path(), "--cache");
  options = ResultCacheOptions();
  options.ttl_s = -5;
  EXPECT_EQ(options.Validate().field_path(), "--cache-ttl-s");
  options = ResultCacheOptions();
  options.compact_ratio = 1;
  EXPECT_EQ(options.Validate().field_path(), "--journal-compact-ratio");
  EXPECT_TRUE(ResultCacheOptions().Validate().ok());
}

}  // namespace
}  // namespace rdesign::service
