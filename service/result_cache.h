// The replies rdesignd remembers by (client id, request id), so that a retried request is
// answered once with the same result: an LRU in memory, and optionally an append-only journal
// on disk so that the idempotency survives a crash (SIGKILL) and a restart.
//
// Journal (DIR/results.journal): a sequence of records, each
//
//   u32 magic "RDJ1" | u32 payload length | u32 CRC-32C of the payload | payload
//
// (little-endian), the payload
//
//   u32 key length | key | i64 unix ms remembered | CBOR map {s: status code, m: message,
//   f: field path, q: queue ms, x: run ms, r: result JSON (absent unless OK), h: request
//   fingerprint (absent if unknown)}
//
// CBOR, not JSON text: it keeps every double bit for bit (NaN and infinities too), so the reply
// a restarted service sends is byte-identical in its result to the first one. The key before
// the body lets replay find the live records without decoding the others. A later record of a
// key supersedes an earlier one. Replay on open checks every record and stops at the first one
// that is torn (a crash mid-write) or corrupt (bad magic, length, checksum or key), logs it,
// and truncates the file there so that new records do not follow garbage; then it decodes only
// the `capacity` keys written last (the LRU bound holds for replay work too), skipping expired
// ones. When the journal holds more than
// `compact_ratio` times the live entries, it is rewritten with exactly the live entries (to a
// temporary file, fdatasync, rename, fsync of the directory: a crash leaves the old or the new
// journal, never a mix). One process per directory: an flock on DIR/lock (released by the
// kernel when the process dies, SIGKILL included).
//
// Thread-safe: every public member takes the cache's own mutex. Remember() appends (and, with
// JournalSync::kEveryRecord, fdatasyncs) under it, so concurrent Remember() calls are serialised
// on the disk; the service calls Remember() before it writes the reply (write-ahead: a reply
// a client may have seen is never computed again).
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <list>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <unordered_map>

#include "rdesign/core/status.h"

namespace rdesign::service {

enum class JournalSync {
  // fdatasync after every record, before the reply is written: survives a power loss or a
  // kernel crash, not only the death of the process. Costs one device flush per remembered
  // reply (README "Persistent idempotency" has the measured cost).
  kEveryRecord,
  // write() only; the kernel writes the page cache back when it likes. Survives the death of
  // the process (SIGKILL, OOM kill, a crash), which is what a retrying client meets most; a
  // power loss may lose the last seconds of records (replay then drops the torn tail).
  kNone,
};

struct ResultCacheOptions {
  // Replies kept in memory (LRU); also bounds what replay keeps. 0 disables remembering
  // (and the journal). Default 4096.
  int capacity = 4096;
  // Directory of the journal. Default empty: in memory only, as before the journal existed:
  // a state directory is a deployment decision (it must be writable, local, and owned by one
  // instance), so nothing is written to disk unless it is asked for.
  std::string state_dir;
  // Entries older than this (since they were remembered) are neither served nor replayed nor
  // kept by compaction, so that a journal does not grow forever and a client id reused much
  // later does not get an old reply. 0 = never expire. Default 86400 s (one day: far longer
  // than any client's retry window).
  double ttl_s = 86400;
  // See JournalSync. Default kEveryRecord.
  JournalSync sync = JournalSync::kEveryRecord;
  // Compact when the journal holds more than this many times the live entries (and at least
  // `compact_min_records` records). Default 4: the journal stays within about 4 x capacity
  // records, compaction work is amortised over 3 x live appends.
  double compact_ratio = 4;
  // No compaction below this many records (a small journal is cheap to replay). Default 256.
  int compact_min_records = 256;
  // A record longer than this is taken for corruption on replay (and refused by Remember()).
  // Default 256 MiB.
  std::uint32_t max_record_bytes = 256u << 20;

  Status Validate() const;
};

// What the service needs to answer a retry again: the reply's status, its timings, its result.
struct RememberedReply {
  Status status;
  double queue_ms = 0;
  double run_ms = 0;
  std::optional<nlohmann::json> result;  // set iff status is OK
  std::chrono::system_clock::time_point remembered_at;
  // RequestFingerprint() of the request answered (0: unknown, e.g. an undecodable request): a
  // retry must carry the same request, or it is a reused request id, not a retry.
  std::uint64_t request_fingerprint = 0;
};

// A fingerprint of a request (its kind and decoded document; FNV-1a 64 of the kind and the
// JSON text, stable across processes and restarts); never 0.
std::uint64_t RequestFingerprint(const std::string& kind, const nlohmann::json& document);

// Replies the service must never remember: a retry of them must be computed again.
// SHUTTING_DOWN (this instance stopped; the next one should compute) and RESOURCE_EXHAUSTED
// (a full queue or the client's limit; later there may be room).
bool IsRememberedStatus(StatusCode code);

// What Open() found in the journal.
struct ReplayReport {
  std::uint64_t records = 0;        // complete, valid records read
  std::uint64_t kept = 0;           // entries live after replay (TTL and capacity applied)
  std::uint64_t expired = 0;        // records skipped for their age
  std::uint64_t dropped_bytes = 0;  // torn or corrupt tail cut off (0: the journal was clean)
  std::uint64_t bad_offset = 0;     // where the torn or corrupt record started
  std::string bad_reason;           // empty if clean
};

class ResultCache {
 public:
  using WallClock = std::function<std::chrono::system_clock::time_point()>;

  // Validates the options; with a state dir, creates it if missing, takes its lock, replays
  // and opens the journal for appending. Errors name the flag (--state-dir, --cache, ...).
  // `clock` is for tests (TTL); default the system clock.
  static StatusOr<std::unique_ptr<ResultCache>> Open(ResultCacheOptions options,
                                                     WallClock clock = nullptr);
  ~ResultCache();
  ResultCache(const ResultCache&) = delete;
  ResultCache& operator=(const ResultCache&) = delete;

  // The remembered reply of `key` (and marks it recently used), or nullopt (never remembered,
  // evicted, or expired).
  std::optional<RememberedReply> Find(const std::string& key);
  // Remembers the reply of `key` (replacing an earlier one) if IsRememberedStatus(status):
  // journals it first (when there is a state dir), then keeps it in memory. A journal write
  // error is returned (and logged by the caller); the entry is still kept in memory.
  Status Remember(const std::string& key, const Status& status, double queue_ms, double run_ms,
                  const nlohmann::json* result, std::uint64_t request_fingerprint = 0);

  // Introspection (tests, the start log line).
  std::size_t size() const;
  std::uint64_t journal_records() const;  // records in the journal file now
  std::uint64_t compactions() const;
  const ReplayReport& replay() const { return replay_; }
  const ResultCacheOptions& options() const { return options_; }
  std::string journal_path() const;

 private:
  struct Entry {
    RememberedReply reply;
    std::list<std::string>::iterator lru;  // in lru_, most recently used first
    std::list<std::string>::iterator age;  // in by_age_, oldest first
  };
  ResultCache(ResultCacheOptions options, WallClock clock);
  Status OpenJournal();
  Status Replay();
  void Insert(const std::string& key, RememberedReply reply);  // with mutex_ (or in Open)
  void Erase(std::unordered_map<std::string, Entry>::iterator it);
  void DropExpired(std::chrono::system_clock::time_point now);
  bool Expired(const RememberedReply& reply, std::chrono::system_clock::time_point now) const;
  Status Append(const std::string& key, const RememberedReply& reply);
  Status CompactIfNeeded();
  Status Compact();

  const ResultCacheOptions options_;
  const WallClock clock_;
  mutable std::mutex mutex_;
  std::list<std::string> lru_;
  std::list<std::string> by_age_;
  std::unordered_map<std::string, Entry> entries_;
  int journal_fd_ = -1;
  int lock_fd_ = -1;
  std::uint64_t journal_size_ = 0;  // bytes of valid records; the next append goes here
  std::uint64_t journal_records_ = 0;
  std::uint64_t compactions_ = 0;
  ReplayReport replay_;
};

namespace internal {
// CRC-32C (Castagnoli), the checksum of journal records. Crc32c("123456789") == 0xE3069283.
std::uint32_t Crc32c(const void* data, std::size_t size);
// One journal record (header and payload) of `key` and `reply`.
std::string EncodeRecord(const std::string& key, const RememberedReply& reply);
}  // namespace internal

}  // namespace rdesign::service
