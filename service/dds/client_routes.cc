#include "dds/client_routes.h"

#include <spdlog/spdlog.h>

#include <algorithm>

namespace rdesign::dds {

namespace fdds = eprosima::fastdds::dds;
using Clock = std::chrono::steady_clock;

namespace {

bool Acknowledged(fdds::DataWriter* writer, const eprosima::fastrtps::Duration_t& wait) {
  return writer == nullptr || writer->wait_for_acknowledgments(wait) == ReturnCode_t::RETCODE_OK;
}

eprosima::fastrtps::Duration_t Until(Clock::time_point deadline) {
  const auto left = std::max(Clock::duration::zero(), deadline - Clock::now());
  return eprosima::fastrtps::Duration_t(std::chrono::duration<double>(left).count());
}

}  // namespace

ClientRoute::ClientRoute(Participant& participant, std::string client_id,
                         fdds::Publisher* publisher, fdds::Topic* progress_topic,
                         std::function<void()> on_reader_matched,
                         std::shared_ptr<HeldBudget> budget)
    : participant_(participant),
      client_id_(std::move(client_id)),
      publisher_(publisher),
      on_reader_matched_(std::move(on_reader_matched)),
      budget_(std::move(budget)) {
  if (progress_topic != nullptr) {
    progress_writer_ =
        participant_.CreateWriter(progress_topic, "rdesign_progress_writer", nullptr, publisher_);
  }
}

ClientRoute::~ClientRoute() {
  budget_->held -= held_.size();
  writers_.clear();
  participant_.DeleteWriter(progress_writer_);
  participant_.DeletePublisher(publisher_);
}

ReplyWriter* ClientRoute::Reply(std::size_t kind, ServerEndpoint& endpoint) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (writers_.size() <= kind) writers_.resize(kind + 1);
  if (writers_[kind] == nullptr) {
    auto writer = endpoint.CreateReplyWriter(publisher_, on_reader_matched_);
    if (!writer.ok()) {
      spdlog::error("event=reply_writer_refused client={} {}", client_id_,
                    writer.status().ToString());
      return nullptr;
    }
    writers_[kind] = std::move(*writer);
  }
  return writers_[kind].get();
}

ClientRoute::Delivery ClientRoute::WriteOrHold(
    std::size_t kind, ServerEndpoint& endpoint,
    const eprosima::fastrtps::rtps::GuidPrefix_t& requester, const idl::ReplyHeader& header,
    const nlohmann::json* result, const eprosima::fastrtps::rtps::SampleIdentity& related) {
  ReplyWriter* writer = Reply(kind, endpoint);
  if (writer == nullptr) return Delivery::kNoWriter;
  // Written outside the lock: replies to one client from several workers do not queue here.
  if (writer->matches().HasPrefix(requester)) {
    return writer->WriteReply(header, result, related) ? Delivery::kWritten : Delivery::kRefused;
  }
  return Hold(kind, requester, header, result, related) ? Delivery::kHeld : Delivery::kDropped;
}

bool ClientRoute::WriteProgress(idl::Progress& progress) {
  return progress_writer_ != nullptr && progress_writer_->write(&progress);
}

bool ClientRoute::Hold(std::size_t kind, const eprosima::fastrtps::rtps::GuidPrefix_t& requester,
                       const idl::ReplyHeader& header, const nlohmann::json* result,
                       const eprosima::fastrtps::rtps::SampleIdentity& related) {
  if (budget_->held.fetch_add(1) >= budget_->max_held) {
    budget_->held -= 1;
    spdlog::warn(
        "event=held_reply_dropped client={} request={} reason=\"{} replies are held already "
        "(requesters not matched); a retry is answered from the cache\"",
        client_id_, header.request_id(), budget_->max_held);
    return false;
  }
  bool matched_meanwhile = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    held_.push_back(HeldReply{kind, requester, header,
                              result ? std::optional<nlohmann::json>(*result) : std::nullopt,
                              related, Clock::now()});
    ReplyWriter* writer = kind < writers_.size() ? writers_[kind].get() : nullptr;
    matched_meanwhile = writer != nullptr && writer->matches().HasPrefix(requester);
  }
  // The match came after the caller looked and its flush may have run before the push: the
  // listener updates matches() before it signals, so looking again after the push closes it.
  if (matched_meanwhile && on_reader_matched_) on_reader_matched_();
  return true;
}

int ClientRoute::FlushHeld(Clock::duration ttl, std::string_view trigger) {
  std::lock_guard<std::mutex> lock(mutex_);
  int written = 0;
  for (auto it = held_.begin(); it != held_.end();) {
    ReplyWriter* writer = it->kind < writers_.size() ? writers_[it->kind].get() : nullptr;
    if (writer != nullptr && writer->matches().HasPrefix(it->requester)) {
      const bool ok =
          writer->WriteReply(it->header, it->result ? &*it->result : nullptr, it->related);
      spdlog::info(
          "event=held_reply_written client={} request={} trigger={} held_ms={:.1f} written={}",
          client_id_, it->header.request_id(), trigger,
          std::chrono::duration<double, std::milli>(Clock::now() - it->since).count(), ok);
      written += ok ? 1 : 0;
      it = held_.erase(it);
      budget_->held -= 1;
    } else if (Clock::now() - it->since > ttl) {
      spdlog::warn(
          "event=held_reply_dropped client={} request={} reason=\"the requester's reply "
          "reader never matched; a retry is answered from the cache\"",
          client_id_, it->header.request_id());
      it = held_.erase(it);
      budget_->held -= 1;
    } else {
      ++it;
    }
  }
  return written;
}

std::size_t ClientRoute::held() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return held_.size();
}

bool ClientRoute::AllAcknowledged() {
  const eprosima::fastrtps::Duration_t now(0, 0);
  std::lock_guard<std::mutex> lock(mutex_);
  if (!held_.empty()) return false;
  for (const auto& writer : writers_) {
    if (writer != nullptr && !Acknowledged(writer->writer(), now)) return false;
  }
  return true;  // progress is best effort: nothing to acknowledge
}

void ClientRoute::WaitForAcknowledgments(Clock::time_point deadline) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& writer : writers_) {
    if (writer != nullptr) Acknowledged(writer->writer(), Until(deadline));
  }
}

ClientRoutes::ClientRoutes(Participant& participant, std::size_t capacity,
                           Clock::duration idle_timeout, Clock::duration hold_ttl,
                           std::size_t max_held, fdds::Topic* progress_topic)
    : participant_(participant),
      capacity_(std::max<std::size_t>(1, capacity)),
      idle_timeout_(idle_timeout),
      hold_ttl_(hold_ttl),
      progress_topic_(progress_topic),
      budget_(std::make_shared<ClientRoute::HeldBudget>(max_held)) {
  flusher_ = std::thread([this] { FlusherLoop(); });
}

ClientRoutes::~ClientRoutes() {
  {
    std::lock_guard<std::mutex> lock(match_signal_->mutex);
    match_signal_->stopping = true;
  }
  match_signal_->raised.notify_all();
  flusher_.join();
  std::lock_guard<std::mutex> lock(mutex_);
  routes_.clear();  // the routes' writers and publishers, before the participant goes
  order_.clear();
}

StatusOr<std::shared_ptr<ClientRoute>> ClientRoutes::Get(const std::string& client_id) {
  std::vector<std::shared_ptr<ClientRoute>> evicted;  // deleted after the lock
  std::shared_ptr<ClientRoute> route;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (auto it = routes_.find(client_id); it != routes_.end()) {
      it->second.last_used = Clock::now();
      order_.splice(order_.begin(), order_, it->second.order);
      return it->second.route;
    }
    RDESIGN_RETURN_IF_ERROR(ValidateClientId(client_id));
    fdds::Publisher* publisher = participant_.CreatePublisher(ClientPartition(client_id));
    if (publisher == nullptr) {
      return Unavailable("cannot create the reply publisher of client " + client_id);
    }
    route.reset(new ClientRoute(
        participant_, client_id, publisher, progress_topic_,
        [signal = match_signal_] { signal->Raise(); }, budget_));
    order_.push_front(client_id);
    routes_.emplace(client_id, Entry{route, Clock::now(), order_.begin()});
    ++created_;
    if (routes_.size() > capacity_) CollectEvictable(&evicted);
  }
  return route;
}

void ClientRoutes::CollectEvictable(std::vector<std::shared_ptr<ClientRoute>>* out) {
  const Clock::time_point now = Clock::now();
  // Least recently used first; stop once under capacity unless the rest is idle too.
  for (auto it = order_.end(); it != order_.begin();) {
    --it;
    auto entry = routes_.find(*it);
    const bool over = routes_.size() > capacity_;
    const bool idle = now - entry->second.last_used > idle_timeout_;
    if (!over && !idle) break;  // the rest is more recent
    // use_count() == 1: only this table holds it (new holders only come through Get, under
    // this mutex), so no reply of it can be on the way.
    if (entry->second.route.use_count() != 1 || !entry->second.route->AllAcknowledged()) {
      continue;
    }
    spdlog::debug("event=client_route_evicted client={} reason={}", *it, over ? "lru" : "idle");
    out->push_back(std::move(entry->second.route));
    routes_.erase(entry);
    it = order_.erase(it);
    ++evicted_;
  }
  if (routes_.size() > capacity_) {
    spdlog::warn(
        "event=client_routes_over_capacity routes={} capacity={} (the others still hold "
        "unacknowledged replies or requests in flight)",
        routes_.size(), capacity_);
  }
}

void ClientRoutes::Sweep() {
  std::vector<std::shared_ptr<ClientRoute>> evicted;
  std::lock_guard<std::mutex> lock(mutex_);
  CollectEvictable(&evicted);
  // `evicted` is released after the lock: declared before it.
}

void ClientRoutes::FlusherLoop() {
  MatchSignal& signal = *match_signal_;
  while (true) {
    {
      std::unique_lock<std::mutex> lock(signal.mutex);
      signal.raised.wait(lock, [&] { return signal.pending || signal.stopping; });
      if (signal.stopping) return;
      signal.pending = false;  // a match during the flush below raises it again
    }
    FlushHeld("match");
  }
}

int ClientRoutes::FlushHeld(std::string_view trigger) {
  std::vector<std::shared_ptr<ClientRoute>> routes;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto& [id, entry] : routes_) {
      if (entry.route->held() > 0) routes.push_back(entry.route);
    }
  }
  int written = 0;
  for (auto& route : routes) written += route->FlushHeld(hold_ttl_, trigger);
  return written;
}

void ClientRoutes::WaitForAcknowledgments(Clock::time_point deadline) {
  std::vector<std::shared_ptr<ClientRoute>> routes;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto& [id, entry] : routes_) routes.push_back(entry.route);
  }
  for (auto& route : routes) route->WaitForAcknowledgments(deadline);
}

std::size_t ClientRoutes::size() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return routes_.size();
}
std::uint64_t ClientRoutes::created() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return created_;
}
std::uint64_t ClientRoutes::evicted() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return evicted_;
}

}  // namespace rdesign::dds
