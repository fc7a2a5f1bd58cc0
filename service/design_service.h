// rdesignd's core: takes requests off the DDS request topics of every registered kind,
// validates them with the registry (the one validation), queues them (bounded), runs them on a
// worker pool with a deadline and a cancel flag, and writes one reply per request id.
//
//   listener thread --notify--> intake thread: decode, cache/dedup, validate, admit or reject
//                                    |  bounded queue (full -> RESOURCE_EXHAUSTED)
//                               worker threads: kind.run(request, RunControl) -> reply, cache
//   status thread: ServiceStatus every period (asserts the MANUAL_BY_TOPIC liveliness)
//   routes' flusher thread: replies held for requesters not matched yet, on each match
//
// Stop() rejects what is queued and what arrives with SHUTTING_DOWN, lets running requests
// finish for `drain_timeout_s`, then cancels them (their reply: SHUTTING_DOWN). Never silence.
#pragma once

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

#include "dds/client_routes.h"
#include "dds/dds_options.h"
#include "dds/endpoints.h"
#include "dds/participant.h"
#include "rdesign/io/design_registry.h"
#include "result_cache.h"

namespace rdesign::service {

struct ServiceOptions {
  dds::DdsOptions dds;
  // Announced on the status topic and matched by requests' header.target_instance.
  // Default (empty): "<hostname>-<pid>".
  std::string instance_id;
  // Worker threads; default 2. Kinds named by --helper-kinds (default placement, whose Ipopt
  // allows one solve per process) run in that many helper processes (solve_helpers.h).
  int workers = 2;
  // Admitted but not started requests; one more is answered RESOURCE_EXHAUSTED. Default 64.
  int queue_capacity = 64;
  // Requests of one client id that may be queued or running at once; one more is answered
  // RESOURCE_EXHAUSTED without taking a queue slot, so that one flooding client cannot starve
  // the others. Default 0 = automatic: max(1, queue_capacity / 4).
  int max_queued_per_client = 0;
  // Replies remembered by (client id, request id) for retries: capacity (--cache), TTL,
  // and the optional journal that keeps them across a restart (--state-dir; default none:
  // in memory only). service/result_cache.h.
  ResultCacheOptions cache;
  // Deadline applied when a request sets none (0: none; must be finite and >= 0). Default 0.
  double default_deadline_ms = 0;
  // Period of ServiceStatus samples (each asserts liveliness; lease 2 s in the profiles).
  double status_period_ms = 500;
  // How long Stop() lets running requests finish before cancelling them.
  double drain_timeout_s = 10;
  // How long a reply is held whose writer has not matched the requester's reply reader yet
  // (it is written the moment the match comes, dds/client_routes.h; no thread waits for it);
  // a retry after it is answered from the cache. Default 120 s (twice the client's default
  // resend interval). (The worker's bounded wait for the match, --reply-match-timeout-s, is
  // gone: a client that never listened held a worker for it.)
  double held_reply_ttl_s = 120;
  // Such held replies kept at most, over every client (--max-held-replies); beyond it a reply
  // whose requester has not matched is dropped (logged) and its retry answered from the cache.
  // Bounds what clients that never listen can pin for the TTL. Default 256.
  int max_held_replies = 256;
  // Client reply routes kept (a Publisher in the client's reply partition with its reply and
  // progress writers, dds/client_routes.h); beyond it the least recently used route whose
  // replies are all acknowledged is deleted. Default 256.
  int max_client_routes = 256;
  // A route unused for this long is deleted once its replies are acknowledged. Default 300 s.
  double client_route_idle_s = 300;
  // Transport floor: answer each request with the first result computed for its kind,
  // without computing (same topics, same message sizes). For benchmarks only.
  bool echo = false;

  Status Validate() const;
  // max_queued_per_client with the automatic default resolved.
  int EffectiveMaxQueuedPerClient() const {
    return max_queued_per_client > 0 ? max_queued_per_client : std::max(1, queue_capacity / 4);
  }
};

// The admission rule, separate from the DDS plumbing so that it can be tested on its own: a
// request is refused when its client already has `max_per_client` requests queued or running
// (checked first: a refused flooder takes no queue slot), else when `queue_capacity` requests
// wait already. Retries of a request id already queued or running never reach it (the
// service answers them with nothing), so they are not counted twice. Not thread-safe: the
// service calls it under its queue mutex.
class ClientAdmission {
 public:
  enum class Decision { kAdmitted, kClientLimit, kQueueFull };
  ClientAdmission(int queue_capacity, int max_per_client)
      : queue_capacity_(queue_capacity), max_per_client_(max_per_client) {}

  // `queued`: requests admitted and not started (of every client). Counts the request when
  // admitted; the caller must Release() it once it has been answered.
  Decision TryAdmit(const std::string& client_id, std::size_t queued) {
    auto it = in_flight_.find(client_id);
    const int held = it == in_flight_.end() ? 0 : it->second;
    if (held >= max_per_client_) return Decision::kClientLimit;
    if (static_cast<long long>(queued) >= queue_capacity_) return Decision::kQueueFull;
    ++in_flight_[client_id];
    return Decision::kAdmitted;
  }
  void Release(const std::string& client_id) {
    auto it = in_flight_.find(client_id);
    if (it == in_flight_.end()) return;
    if (--it->second <= 0) in_flight_.erase(it);  // no entry per idle client: bounded memory
  }
  // Requests of `client_id` queued or running.
  int InFlight(const std::string& client_id) const {
    auto it = in_flight_.find(client_id);
    return it == in_flight_.end() ? 0 : it->second;
  }
  int max_per_client() const { return max_per_client_; }
  std::size_t clients() const { return in_flight_.size(); }

 private:
  int queue_capacity_;
  int max_per_client_;
  std::unordered_map<std::string, int> in_flight_;  // client id -> queued or running
};

class DesignService {
 public:
  DesignService(ServiceOptions options, std::vector<io::DesignKind> kinds);
  ~DesignService();
  DesignService(const DesignService&) = delete;
  DesignService& operator=(const DesignService&) = delete;

  // Creates the participant and endpoints and starts the threads.
  Status Start();
  // Idempotent; see the file comment.
  void Stop();

  const std::string& instance_id() const { return options_.instance_id; }

 private:
  struct Job {
    std::size_t kind = 0;
    idl::RequestHeader header;
    nlohmann::json document;
    eprosima::fastrtps::rtps::SampleIdentity identity;
    std::chrono::steady_clock::time_point received;
    std::chrono::steady_clock::time_point deadline = std::chrono::steady_clock::time_point::max();
    std::atomic<bool> cancel{false};
    std::atomic<bool> shutdown{false};        // cancelled by Stop(), not by the client
    bool counted = false;                     // in admission_ (with mutex_)
    std::uint64_t fingerprint = 0;            // RequestFingerprint, remembered with the reply
    std::shared_ptr<dds::ClientRoute> route;  // held until answered: never evicted before
  };

  void IntakeLoop();
  void WorkerLoop();
  void StatusLoop();
  void Admit(std::size_t kind, dds::ReceivedRequest request);
  void TakeCancels();
  // Makes the routes (and reply writers) of clients whose reply readers were discovered.
  void PrepareRoutes();
  void RunJob(const std::shared_ptr<Job>& job);
  // Writes the reply now if the requester's reply reader is matched, else has its route hold
  // it until the match (dds/client_routes.h). Never waits.
  void Reply(std::size_t kind, const idl::RequestHeader& request,
             const eprosima::fastrtps::rtps::SampleIdentity& identity, const Status& status,
             const nlohmann::json* result, double queue_ms, double run_ms,
             std::chrono::steady_clock::time_point received, bool from_cache);
  // Gives the job's slot of its client back (with mutex_), before its reply is written: the
  // client may send its next request as soon as it has the reply.
  void ReleaseAdmission(Job& job);
  // Forgets a queued or running job once answered (in_flight_ and its client's count).
  void Finished(Job& job);
  // Remembers a reply for retries (cache_ decides which statuses; see IsRememberedStatus);
  // a journal error is logged, the reply is still sent.
  void Remember(const std::string& key, const Status& status, double queue_ms, double run_ms,
                const nlohmann::json* result, std::uint64_t request_fingerprint);
  void PublishStatus();
  static std::string Key(const idl::RequestHeader& header);

  ServiceOptions options_;
  std::vector<io::DesignKind> kinds_;
  std::unique_ptr<dds::Participant> participant_;
  std::vector<std::unique_ptr<dds::ServerEndpoint>> endpoints_;  // index = kind
  eprosima::fastdds::dds::DataWriter* status_writer_ = nullptr;
  std::unique_ptr<dds::ClientRoutes> routes_;  // per client: its reply/progress writers
  eprosima::fastdds::dds::DataReader* cancel_reader_ = nullptr;
  eprosima::fastdds::dds::ContentFilteredTopic* cancel_filter_ = nullptr;
  dds::ReaderMatchListener cancel_listener_;

  std::mutex intake_mutex_;
  std::condition_variable intake_wakeup_;
  bool intake_pending_ = false;
  // (kind, client id) of discovered reply readers whose route is to be made (intake thread).
  std::vector<std::pair<std::size_t, std::string>> routes_to_prepare_;  // with intake_mutex_
  std::condition_variable status_wakeup_;                               // with intake_mutex_

  std::unique_ptr<ResultCache> cache_;  // own mutex; Admit looks up with mutex_ held
  std::mutex mutex_;                    // queue_, in_flight_, echo_results_
  std::condition_variable queue_changed_;
  std::deque<std::shared_ptr<Job>> queue_;
  std::unordered_map<std::string, std::shared_ptr<Job>> in_flight_;  // queued or running
  ClientAdmission admission_{0, 1};  // with mutex_; set up by Start()
  std::map<std::size_t, nlohmann::json> echo_results_;

  std::atomic<bool> accepting_{false};
  std::atomic<bool> stopping_workers_{false};
  std::atomic<bool> stopping_threads_{false};
  std::atomic<int> running_{0};
  std::atomic<std::uint64_t> received_{0}, served_ok_{0}, served_error_{0}, rejected_full_{0},
      rejected_client_{0}, cache_hits_{0};
  std::chrono::steady_clock::time_point started_;
  std::thread intake_thread_;
  std::thread status_thread_;
  std::vector<std::thread> workers_;
  std::once_flag stop_once_;
  bool started_ok_ = false;
};

}  // namespace rdesign::service
