#include "result_cache.h"

#include <fcntl.h>
#include <spdlog/spdlog.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <filesystem>

#include "rdesign/io/json_cursor.h"

namespace rdesign::service {
namespace {

namespace fs = std::filesystem;
using SystemClock = std::chrono::system_clock;

constexpr char kJournalName[] = "results.journal";
constexpr char kCompactName[] = "results.journal.compact";
constexpr char kLockName[] = "lock";
constexpr std::uint32_t kRecordMagic = 0x314A4452;  // "RDJ1" little-endian
constexpr std::size_t kHeaderBytes = 12;

std::string Errno() { return std::strerror(errno); }

Status StateDirError(const std::string& dir, const std::string& what) {
  return InvalidArgument("--state-dir", dir + ": " + what);
}

void PutU32(std::uint32_t value, char* out) {
  for (int i = 0; i < 4; ++i) out[i] = static_cast<char>((value >> (8 * i)) & 0xFF);
}

std::uint32_t GetU32(const unsigned char* in) {
  return static_cast<std::uint32_t>(in[0]) | static_cast<std::uint32_t>(in[1]) << 8 |
         static_cast<std::uint32_t>(in[2]) << 16 | static_cast<std::uint32_t>(in[3]) << 24;
}

// Writes all of `data` at `offset` (retrying short writes and EINTR).
bool WriteAll(int fd, const char* data, std::size_t size, off_t offset) {
  while (size > 0) {
    const ssize_t n = pwrite(fd, data, size, offset);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    data += n;
    size -= static_cast<std::size_t>(n);
    offset += n;
  }
  return true;
}

// Reads up to `size` bytes at `offset`; the count read (short only at the end of the file).
std::size_t ReadAll(int fd, char* data, std::size_t size, off_t offset) {
  std::size_t done = 0;
  while (done < size) {
    const ssize_t n = pread(fd, data + done, size - done, offset + static_cast<off_t>(done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    done += static_cast<std::size_t>(n);
  }
  return done;
}

bool SyncDirectory(const std::string& dir) {
  const int fd = open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return false;
  const bool ok = fsync(fd) == 0;
  close(fd);
  return ok;
}

std::int64_t ToUnixMs(SystemClock::time_point t) {
  return std::chrono::duration_cast<std::chrono::milliseconds>(t.time_since_epoch()).count();
}

// The key and time at the front of a record's payload (read without decoding the CBOR body,
// so that replay decodes only the records it keeps); nullopt if malformed.
struct RecordKey {
  std::string key;
  std::int64_t unix_ms = 0;
  std::size_t body_offset = 0;  // of the CBOR body in the payload
};
std::optional<RecordKey> DecodeKey(const std::string& payload) {
  const auto* bytes = reinterpret_cast<const unsigned char*>(payload.data());
  if (payload.size() < 12) return std::nullopt;
  const std::uint32_t key_length = GetU32(bytes);
  if (key_length > payload.size() - 12) return std::nullopt;
  RecordKey out;
  out.key.assign(payload, 4, key_length);
  const std::uint64_t t = static_cast<std::uint64_t>(GetU32(bytes + 4 + key_length)) |
                          static_cast<std::uint64_t>(GetU32(bytes + 8 + key_length)) << 32;
  out.unix_ms = static_cast<std::int64_t>(t);
  out.body_offset = 12 + key_length;
  return out;
}

// The CBOR body of a record back to its reply; nullopt if it is not one of ours.
std::optional<RememberedReply> DecodeBody(const std::string& payload, const RecordKey& key) {
  nlohmann::json doc;
  try {
    doc = nlohmann::json::from_cbor(payload.begin() + static_cast<std::ptrdiff_t>(key.body_offset),
                                    payload.end());
  } catch (const std::exception&) {
    return std::nullopt;
  }
  if (!doc.is_object()) return std::nullopt;
  auto field = [&](const char* name) -> const nlohmann::json* {
    auto it = doc.find(name);
    return it == doc.end() ? nullptr : &*it;
  };
  const nlohmann::json *s = field("s"), *m = field("m"), *f = field("f"), *q = field("q"),
                       *x = field("x"), *r = field("r");
  if (s == nullptr || !s->is_number_integer() || m == nullptr || !m->is_string() || f == nullptr ||
      !f->is_string() || q == nullptr || !q->is_number() || x == nullptr || !x->is_number()) {
    return std::nullopt;
  }
  const std::int64_t code = s->get<std::int64_t>();
  if (code < 0 || code > static_cast<std::int64_t>(StatusCode::kShuttingDown)) return std::nullopt;
  RememberedReply reply;
  reply.status =
      Status(static_cast<StatusCode>(code), m->get<std::string>(), f->get<std::string>());
  reply.queue_ms = q->get<double>();
  reply.run_ms = x->get<double>();
  reply.remembered_at = SystemClock::time_point(std::chrono::milliseconds(key.unix_ms));
  if (reply.status.ok() != (r != nullptr)) return std::nullopt;
  if (r != nullptr) reply.result = *r;
  if (const nlohmann::json* h = field("h"); h != nullptr) {
    if (!h->is_number_unsigned()) return std::nullopt;
    reply.request_fingerprint = h->get<std::uint64_t>();
  }
  return reply;
}

}  // namespace

namespace internal {

std::uint32_t Crc32c(const void* data, std::size_t size) {
  static const std::array<std::uint32_t, 256> table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int bit = 0; bit < 8; ++bit) c = (c & 1) ? 0x82F63B78u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  std::uint32_t crc = 0xFFFFFFFFu;
  const auto* bytes = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < size; ++i) crc = table[(crc ^ bytes[i]) & 0xFF] ^ (crc >> 8);
  return crc ^ 0xFFFFFFFFu;
}

std::string EncodeRecord(const std::string& key, const RememberedReply& reply) {
  nlohmann::json doc = {{"s", static_cast<int>(reply.status.code())},
                        {"m", reply.status.message()},
                        {"f", reply.status.field_path()},
                        {"q", reply.queue_ms},
                        {"x", reply.run_ms}};
  if (reply.result) doc["r"] = *reply.result;
  if (reply.request_fingerprint != 0) doc["h"] = reply.request_fingerprint;
  const std::vector<std::uint8_t> body = nlohmann::json::to_cbor(doc);
  const std::size_t payload_size = 12 + key.size() + body.size();
  std::string record(kHeaderBytes + payload_size, '\0');
  char* payload = &record[kHeaderBytes];
  PutU32(static_cast<std::uint32_t>(key.size()), payload);
  std::memcpy(payload + 4, key.data(), key.size());
  const auto t = static_cast<std::uint64_t>(ToUnixMs(reply.remembered_at));
  PutU32(static_cast<std::uint32_t>(t & 0xFFFFFFFFu), payload + 4 + key.size());
  PutU32(static_cast<std::uint32_t>(t >> 32), payload + 8 + key.size());
  std::memcpy(payload + 12 + key.size(), body.data(), body.size());
  PutU32(kRecordMagic, &record[0]);
  PutU32(static_cast<std::uint32_t>(payload_size), &record[4]);
  PutU32(Crc32c(payload, payload_size), &record[8]);
  return record;
}

}  // namespace internal

std::uint64_t RequestFingerprint(const std::string& kind, const nlohmann::json& document) {
  std::uint64_t hash = 0xcbf29ce484222325ull;
  auto add = [&hash](const std::string& text) {
    for (const unsigned char c : text) hash = (hash ^ c) * 0x100000001b3ull;
  };
  add(kind);
  add(std::string(1, '\0'));
  add(document.dump());
  return hash == 0 ? 1 : hash;
}

bool IsRememberedStatus(StatusCode code) {
  return code != StatusCode::kShuttingDown && code != StatusCode::kResourceExhausted;
}

Status ResultCacheOptions::Validate() const {
  if (capacity < 0) return InvalidArgument("--cache", "must be >= 0");
  RDESIGN_RETURN_IF_ERROR(io::CheckNumber("--cache-ttl-s", ttl_s, io::NumberRule::NonNegative()));
  io::NumberRule at_least_one_and_a_half;
  at_least_one_and_a_half.at_least = 1.5;
  RDESIGN_RETURN_IF_ERROR(
      io::CheckNumber("--journal-compact-ratio", compact_ratio, at_least_one_and_a_half));
  if (compact_min_records < 1) return InvalidArgument("--journal-compact-min", "must be >= 1");
  if (max_record_bytes < 64) return InvalidArgument("max_record_bytes", "must be >= 64");
  return Status::Ok();
}

ResultCache::ResultCache(ResultCacheOptions options, WallClock clock)
    : options_(std::move(options)),
      clock_(clock ? std::move(clock) : WallClock([] { return SystemClock::now(); })) {}

ResultCache::~ResultCache() {
  if (journal_fd_ >= 0) close(journal_fd_);
  if (lock_fd_ >= 0) close(lock_fd_);  // releases the flock
}

StatusOr<std::unique_ptr<ResultCache>> ResultCache::Open(ResultCacheOptions options,
                                                         WallClock clock) {
  RDESIGN_RETURN_IF_ERROR(options.Validate());
  std::unique_ptr<ResultCache> cache(new ResultCache(std::move(options), std::move(clock)));
  if (!cache->options_.state_dir.empty() && cache->options_.capacity > 0) {
    RDESIGN_RETURN_IF_ERROR(cache->OpenJournal());
  }
  return cache;
}

std::string ResultCache::journal_path() const {
  return options_.state_dir.empty() ? std::string()
                                    : (fs::path(options_.state_dir) / kJournalName).string();
}

Status ResultCache::OpenJournal() {
  const std::string& dir = options_.state_dir;
  std::error_code error;
  fs::create_directories(dir, error);
  if (error) return StateDirError(dir, "cannot create it: " + error.message());
  if (!fs::is_directory(dir, error)) return StateDirError(dir, "not a directory");
  const std::string lock_path = (fs::path(dir) / kLockName).string();
  lock_fd_ = open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock_fd_ < 0) return StateDirError(dir, "not writable (" + lock_path + ": " + Errno() + ")");
  if (flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    char owner[32] = {0};
    ReadAll(lock_fd_, owner, sizeof owner - 1, 0);
    return StateDirError(dir, std::string("in use by another rdesignd (pid ") +
                                  std::string(owner, strcspn(owner, "\n")) +
                                  "); every instance needs its own state directory");
  }
  const std::string pid = std::to_string(getpid()) + "\n";
  if (ftruncate(lock_fd_, 0) != 0 || !WriteAll(lock_fd_, pid.data(), pid.size(), 0)) {
    return StateDirError(dir, "not writable (" + lock_path + ": " + Errno() + ")");
  }
  const std::string path = journal_path();
  journal_fd_ = open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0640);
  if (journal_fd_ < 0) return StateDirError(dir, "cannot open " + path + ": " + Errno());
  // A journal just created must not vanish with its directory entry in a power loss.
  if (!SyncDirectory(dir)) return StateDirError(dir, "cannot fsync the directory: " + Errno());
  // A compaction that died before its rename leaves its temporary file: the journal is intact.
  fs::remove(fs::path(dir) / kCompactName, error);
  RDESIGN_RETURN_IF_ERROR(Replay());
  return CompactIfNeeded();
}

Status ResultCache::Replay() {
  const auto start = std::chrono::steady_clock::now();
  const SystemClock::time_point now = clock_();
  const off_t end = lseek(journal_fd_, 0, SEEK_END);
  if (end < 0) return StateDirError(options_.state_dir, "cannot read the journal: " + Errno());
  // Pass 1: check every record (length, checksum, key) up to the first bad one, and find the
  // last record of each key. Nothing is decoded yet.
  struct Located {
    off_t offset;
    std::uint32_t length;
    std::uint64_t sequence;
  };
  std::unordered_map<std::string, Located> latest;
  off_t offset = 0;
  std::string payload;
  while (offset < end) {
    unsigned char header[kHeaderBytes];
    const std::size_t got =
        ReadAll(journal_fd_, reinterpret_cast<char*>(header), kHeaderBytes, offset);
    const std::uint32_t length = got < kHeaderBytes ? 0 : GetU32(header + 4);
    std::string reason;
    std::optional<RecordKey> key;
    if (got < kHeaderBytes) {
      reason = "torn record header";
    } else if (GetU32(header) != kRecordMagic) {
      reason = "bad record magic";
    } else if (length > options_.max_record_bytes) {
      reason = "record length " + std::to_string(length) + " above the limit";
    } else if (payload.resize(length);
               ReadAll(journal_fd_, payload.data(), length, offset + kHeaderBytes) < length) {
      reason = "torn record (" + std::to_string(length) + " bytes announced)";
    } else if (internal::Crc32c(payload.data(), length) != GetU32(header + 8)) {
      reason = "checksum mismatch";
    } else if (key = DecodeKey(payload); !key) {
      reason = "undecodable record key";
    }
    if (!reason.empty()) {
      replay_.bad_offset = static_cast<std::uint64_t>(offset);
      replay_.bad_reason = reason;
      replay_.dropped_bytes = static_cast<std::uint64_t>(end - offset);
      break;
    }
    latest[key->key] = Located{offset, length, replay_.records++};
    offset += static_cast<off_t>(kHeaderBytes + length);
  }
  if (!replay_.bad_reason.empty()) {
    // Cut the bad tail off: new records must not follow bytes that replay cannot pass.
    spdlog::warn(
        "event=journal_torn path={} offset={} reason=\"{}\" dropped_bytes={} kept_records={}",
        journal_path(), replay_.bad_offset, replay_.bad_reason, replay_.dropped_bytes,
        replay_.records);
    if (ftruncate(journal_fd_, offset) != 0 || fsync(journal_fd_) != 0) {
      return StateDirError(options_.state_dir, "cannot truncate the torn journal: " + Errno());
    }
  }
  journal_size_ = static_cast<std::uint64_t>(offset);
  journal_records_ = replay_.records;
  // Pass 2: decode only what is kept, the `capacity` keys written last (the LRU would evict
  // the others as it inserted them in journal order), oldest first; expired ones are skipped.
  std::vector<const Located*> order;
  order.reserve(latest.size());
  for (const auto& [key, located] : latest) order.push_back(&located);
  std::sort(order.begin(), order.end(),
            [](const Located* a, const Located* b) { return a->sequence < b->sequence; });
  std::vector<std::pair<std::string, RememberedReply>> kept;
  for (auto it = order.rbegin();
       it != order.rend() && static_cast<int>(kept.size()) < options_.capacity; ++it) {
    const Located& located = **it;
    payload.resize(located.length);
    ReadAll(journal_fd_, payload.data(), located.length, located.offset + kHeaderBytes);
    const std::optional<RecordKey> key = DecodeKey(payload);
    std::optional<RememberedReply> reply = key ? DecodeBody(payload, *key) : std::nullopt;
    if (!reply) {
      // The checksum held, so this is not a torn write but a record this code cannot read.
      spdlog::warn("event=journal_record_skipped path={} offset={} reason=\"undecodable body\"",
                   journal_path(), located.offset);
      continue;
    }
    if (Expired(*reply, now)) {
      ++replay_.expired;
      continue;
    }
    kept.emplace_back(key->key, std::move(*reply));
  }
  for (auto it = kept.rbegin(); it != kept.rend(); ++it) Insert(it->first, std::move(it->second));
  replay_.kept = entries_.size();
  spdlog::info(
      "event=journal_replayed path={} records={} kept={} expired={} dropped_bytes={} ms={:.1f}",
      journal_path(), replay_.records, replay_.kept, replay_.expired, replay_.dropped_bytes,
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
  return Status::Ok();
}

bool ResultCache::Expired(const RememberedReply& reply, SystemClock::time_point now) const {
  if (options_.ttl_s <= 0) return false;
  return now - reply.remembered_at > std::chrono::duration_cast<SystemClock::duration>(
                                         std::chrono::duration<double>(options_.ttl_s));
}

void ResultCache::Insert(const std::string& key, RememberedReply reply) {
  if (auto it = entries_.find(key); it != entries_.end()) Erase(it);
  lru_.push_front(key);
  by_age_.push_back(key);
  entries_.emplace(key, Entry{std::move(reply), lru_.begin(), std::prev(by_age_.end())});
  while (static_cast<int>(entries_.size()) > options_.capacity) {
    Erase(entries_.find(lru_.back()));
  }
}

void ResultCache::Erase(std::unordered_map<std::string, Entry>::iterator it) {
  lru_.erase(it->second.lru);
  by_age_.erase(it->second.age);
  entries_.erase(it);
}

void ResultCache::DropExpired(SystemClock::time_point now) {
  while (!by_age_.empty()) {
    auto it = entries_.find(by_age_.front());
    if (!Expired(it->second.reply, now)) return;
    Erase(it);
  }
}

std::optional<RememberedReply> ResultCache::Find(const std::string& key) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = entries_.find(key);
  if (it == entries_.end()) return std::nullopt;
  if (Expired(it->second.reply, clock_())) {
    Erase(it);
    return std::nullopt;
  }
  lru_.splice(lru_.begin(), lru_, it->second.lru);
  return it->second.reply;
}

Status ResultCache::Remember(const std::string& key, const Status& status, double queue_ms,
                             double run_ms, const nlohmann::json* result,
                             std::uint64_t request_fingerprint) {
  if (options_.capacity == 0 || !IsRememberedStatus(status.code())) return Status::Ok();
  RememberedReply reply;
  reply.status = status;
  reply.queue_ms = queue_ms;
  reply.run_ms = run_ms;
  reply.request_fingerprint = request_fingerprint;
  if (status.ok() && result != nullptr) reply.result = *result;
  if (status.ok() && result == nullptr) reply.result = nlohmann::json();  // OK always has one
  std::lock_guard<std::mutex> lock(mutex_);
  reply.remembered_at = clock_();
  DropExpired(reply.remembered_at);
  Status written;
  if (journal_fd_ >= 0) written = Append(key, reply);
  Insert(key, std::move(reply));
  if (written.ok()) written = CompactIfNeeded();
  return written;
}

Status ResultCache::Append(const std::string& key, const RememberedReply& reply) {
  const std::string record = internal::EncodeRecord(key, reply);
  if (record.size() - kHeaderBytes > options_.max_record_bytes) {
    return Status(StatusCode::kResourceExhausted, "reply of " + key + " too large to journal (" +
                                                      std::to_string(record.size()) + " bytes)");
  }
  if (!WriteAll(journal_fd_, record.data(), record.size(), static_cast<off_t>(journal_size_))) {
    const std::string error = Errno();
    // Leave no partial record behind: every later append would be unreachable on replay.
    if (ftruncate(journal_fd_, static_cast<off_t>(journal_size_)) != 0) {
      spdlog::error("event=journal_truncate_failed path={} error=\"{}\"", journal_path(), Errno());
    }
    return Status(StatusCode::kUnavailable, "journal write failed: " + error);
  }
  if (options_.sync == JournalSync::kEveryRecord && fdatasync(journal_fd_) != 0) {
    return Status(StatusCode::kUnavailable, "journal fdatasync failed: " + Errno());
  }
  journal_size_ += record.size();
  ++journal_records_;
  return Status::Ok();
}

Status ResultCache::CompactIfNeeded() {
  if (journal_fd_ < 0) return Status::Ok();
  if (journal_records_ < static_cast<std::uint64_t>(options_.compact_min_records)) {
    return Status::Ok();
  }
  if (static_cast<double>(journal_records_) <=
      options_.compact_ratio * static_cast<double>(entries_.size())) {
    return Status::Ok();
  }
  return Compact();
}

Status ResultCache::Compact() {
  const auto start = std::chrono::steady_clock::now();
  DropExpired(clock_());
  const std::string path = journal_path();
  const std::string temporary = (fs::path(options_.state_dir) / kCompactName).string();
  const int fd = open(temporary.c_str(), O_RDWR | O_CREAT | O_TRUNC | O_CLOEXEC, 0640);
  if (fd < 0)
    return Status(StatusCode::kUnavailable, "cannot create " + temporary + ": " + Errno());
  std::uint64_t size = 0;
  bool ok = true;
  // Oldest first, as they were appended: replay rebuilds the same ages.
  for (const std::string& key : by_age_) {
    const std::string record = internal::EncodeRecord(key, entries_.at(key).reply);
    if (!WriteAll(fd, record.data(), record.size(), static_cast<off_t>(size))) {
      ok = false;
      break;
    }
    size += record.size();
  }
  if (!ok || fdatasync(fd) != 0 || rename(temporary.c_str(), path.c_str()) != 0) {
    const std::string error = Errno();
    close(fd);
    unlink(temporary.c_str());
    return Status(StatusCode::kUnavailable, "journal compaction failed: " + error);
  }
  if (!SyncDirectory(options_.state_dir)) {
    // The rename is done; only its durability in a power loss is in doubt.
    spdlog::warn("event=journal_dir_fsync_failed path={} error=\"{}\"", path, Errno());
  }
  const std::uint64_t before = journal_records_;
  close(journal_fd_);
  journal_fd_ = fd;
  journal_size_ = size;
  journal_records_ = entries_.size();
  ++compactions_;
  spdlog::info(
      "event=journal_compacted path={} records_before={} records_after={} bytes={} "
      "ms={:.1f}",
      path, before, journal_records_, size,
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
  return Status::Ok();
}

std::size_t ResultCache::size() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return entries_.size();
}

std::uint64_t ResultCache::journal_records() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return journal_records_;
}

std::uint64_t ResultCache::compactions() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return compactions_;
}

}  // namespace rdesign::service
