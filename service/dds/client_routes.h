// The service's way back to each client: per client id, a Publisher in the client's reply
// partition (dds::ClientPartition) holding that client's reply writers (one per kind, made on
// first use) and its progress writer. A reply is then sent only to the readers of its
// requester's partition, not to every client (issue 4).
//
// Bounded: at most `capacity` routes are kept. Over capacity, and after `idle_timeout` without
// use, a route is evicted (its writers and publisher deleted) only when no request of its
// client holds it and every sample its writers wrote has been acknowledged by every matched
// reader (wait_for_acknowledgments with zero timeout) and no reply is held (below), so
// eviction never loses a reply. A
// route that cannot be evicted yet stays, over capacity, until a later Sweep() can: the
// excess is bounded by the requests in flight and by the participant lease of clients that
// vanished without acknowledging.
//
// The lost-reply race: a reply written before the writer has matched the requester's reply
// reader is lost on a VOLATILE writer, and a writer per client is often brand new. So a reply
// is written at once only if its writer has matched a reader of the requesting participant
// (ClientRoute::WriteOrHold); otherwise it is held here at once (no thread waits for
// discovery) and written the moment the writer matches such a reader: each reply writer's
// on_publication_matched wakes this table's flusher thread, which writes the held replies
// whose requester is matched now. Fast DDS calls that listener on its discovery threads, and
// also from inside create_datawriter when a reader of this process matches at once (with the
// route's lock held by the creator), so the listener only raises a flag; writing happens on
// the flusher. FlushHeld() from the status loop is a backstop (and drops replies held longer
// than `hold_ttl`; the client's retry is then answered from the result cache). A held reply
// is written once: every flush takes it out under the route's lock.
//
// Held replies are bounded in all (`max_held`, over every route): since nothing waits for
// them, a client that never listens (or sends under fresh client ids) could otherwise pin
// replies, and the routes holding them, for the whole TTL at the rate the service answers.
// Beyond the bound a reply that is not matched is dropped (logged), not held; the requester's
// retry is answered from the result cache.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <functional>
#include <list>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <unordered_map>
#include <vector>

#include "dds/endpoints.h"
#include "dds/participant.h"
#include "rdesign.h"

namespace rdesign::dds {

class ClientRoute {
 public:
  ~ClientRoute();
  ClientRoute(const ClientRoute&) = delete;
  ClientRoute& operator=(const ClientRoute&) = delete;

  // This client's reply writer of kind `kind` (an index into the service's endpoints), made
  // with `endpoint` on first use; nullptr (logged) if Fast DDS refuses it.
  ReplyWriter* Reply(std::size_t kind, ServerEndpoint& endpoint);
  enum class Delivery {
    kWritten,   // the writer had matched the requester: written now
    kRefused,   // the writer had matched, but refused the sample
    kHeld,      // not matched yet: held, written on the match (file comment)
    kDropped,   // not matched yet and `max_held` replies are held already: dropped (logged)
    kNoWriter,  // Fast DDS refused to make the writer (logged): the reply is lost
  };
  // Writes the reply now if the writer of `kind` has matched a reader of the participant
  // `requester`, else holds it. Never waits for discovery.
  Delivery WriteOrHold(std::size_t kind, ServerEndpoint& endpoint,
                       const eprosima::fastrtps::rtps::GuidPrefix_t& requester,
                       const idl::ReplyHeader& header, const nlohmann::json* result,
                       const eprosima::fastrtps::rtps::SampleIdentity& related);
  // Writes a progress sample (best effort; false if refused or there is no progress writer).
  bool WriteProgress(idl::Progress& progress);
  // Keeps a reply that cannot be written yet because the writer of `kind` has not matched
  // any reader of the participant `requester` (see the file comment). Should the match have
  // come just before, the flusher is woken again, so no match event is missed. False (and
  // logged) when the table holds `max_held` replies already: not held.
  bool Hold(std::size_t kind, const eprosima::fastrtps::rtps::GuidPrefix_t& requester,
            const idl::ReplyHeader& header, const nlohmann::json* result,
            const eprosima::fastrtps::rtps::SampleIdentity& related);
  // Writes the held replies whose requester is matched now, drops those held longer than
  // `ttl` (logged); returns how many it wrote. `trigger` ("match", "backstop", "stop") is
  // logged with each reply written.
  int FlushHeld(std::chrono::steady_clock::duration ttl, std::string_view trigger);
  std::size_t held() const;
  // True when every sample of every writer of this route is acknowledged by every matched
  // reader (no wait).
  bool AllAcknowledged();
  // Waits for the acknowledgments, at most until `deadline`.
  void WaitForAcknowledgments(std::chrono::steady_clock::time_point deadline);
  const std::string& client_id() const { return client_id_; }
  eprosima::fastdds::dds::Publisher* publisher() const { return publisher_; }

 private:
  friend class ClientRoutes;
  // Replies held by all the routes of one table, against its bound.
  struct HeldBudget {
    explicit HeldBudget(std::size_t max) : max_held(max) {}
    const std::size_t max_held;
    std::atomic<std::size_t> held{0};
  };
  // `on_reader_matched`: given to every reply writer it makes (ServerEndpoint::CreateReplyWriter).
  ClientRoute(Participant& participant, std::string client_id,
              eprosima::fastdds::dds::Publisher* publisher,
              eprosima::fastdds::dds::Topic* progress_topic,
              std::function<void()> on_reader_matched, std::shared_ptr<HeldBudget> budget);

  Participant& participant_;
  const std::string client_id_;
  eprosima::fastdds::dds::Publisher* publisher_;
  const std::function<void()> on_reader_matched_;
  const std::shared_ptr<HeldBudget> budget_;
  struct HeldReply {
    std::size_t kind;
    eprosima::fastrtps::rtps::GuidPrefix_t requester;
    idl::ReplyHeader header;
    std::optional<nlohmann::json> result;
    eprosima::fastrtps::rtps::SampleIdentity related;
    std::chrono::steady_clock::time_point since;
  };

  mutable std::mutex mutex_;                           // writers_, held_
  std::vector<std::unique_ptr<ReplyWriter>> writers_;  // index = kind; null until first use
  std::vector<HeldReply> held_;
  eprosima::fastdds::dds::DataWriter* progress_writer_ = nullptr;
};

class ClientRoutes {
 public:
  // `capacity` >= 1 routes kept, evicted after `idle_timeout` unused, held replies kept for
  // `hold_ttl`, at most `max_held` of them in all (see the file comment); `progress_topic` may
  // be null.
  ClientRoutes(Participant& participant, std::size_t capacity,
               std::chrono::steady_clock::duration idle_timeout,
               std::chrono::steady_clock::duration hold_ttl, std::size_t max_held,
               eprosima::fastdds::dds::Topic* progress_topic);
  ~ClientRoutes();

  // The route of `client_id` (a valid id, dds::ValidateClientId), made on first use. The
  // caller holds it while it may still reply; held routes are never evicted.
  StatusOr<std::shared_ptr<ClientRoute>> Get(const std::string& client_id);
  // Evicts what may be evicted: over capacity the least recently used first, and every route
  // idle for longer than the idle timeout.
  void Sweep();
  // FlushHeld on every route with held replies; returns how many replies it wrote. The
  // flusher thread calls it on every match; the status loop calls it as a backstop (and for
  // the hold TTL).
  int FlushHeld(std::string_view trigger = "backstop");
  // Waits (at most until `deadline` in all) until every route's samples are acknowledged.
  void WaitForAcknowledgments(std::chrono::steady_clock::time_point deadline);

  std::size_t size() const;
  // Replies held now, over every route.
  std::size_t held() const { return budget_->held.load(); }
  std::uint64_t created() const;
  std::uint64_t evicted() const;

 private:
  struct Entry {
    std::shared_ptr<ClientRoute> route;
    std::chrono::steady_clock::time_point last_used;
    std::list<std::string>::iterator order;
  };
  // Removes evictable routes (with mutex_) into `out`; deleted by the caller without the lock.
  void CollectEvictable(std::vector<std::shared_ptr<ClientRoute>>* out);
  void FlusherLoop();

  // Raised by the reply writers' match listeners (any thread, even inside Fast DDS calls of
  // this table's own threads), waited for by the flusher. Shared with the listeners so that
  // a late callback never touches a destroyed table.
  struct MatchSignal {
    std::mutex mutex;
    std::condition_variable raised;
    bool pending = false;   // with mutex
    bool stopping = false;  // with mutex
    void Raise() {
      {
        std::lock_guard<std::mutex> lock(mutex);
        pending = true;
      }
      raised.notify_one();
    }
  };

  Participant& participant_;
  const std::size_t capacity_;
  const std::chrono::steady_clock::duration idle_timeout_;
  const std::chrono::steady_clock::duration hold_ttl_;
  eprosima::fastdds::dds::Topic* progress_topic_;
  mutable std::mutex mutex_;
  std::list<std::string> order_;  // most recently used first
  std::unordered_map<std::string, Entry> routes_;
  std::uint64_t created_ = 0, evicted_ = 0;
  const std::shared_ptr<MatchSignal> match_signal_ = std::make_shared<MatchSignal>();
  const std::shared_ptr<ClientRoute::HeldBudget> budget_;
  std::thread flusher_;  // last: starts after every member above exists
};

}  // namespace rdesign::dds
