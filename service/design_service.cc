#include "design_service.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include "codec/codec.h"
#include "dds/take_next_valid.h"
#include "rdesign/io/json_cursor.h"
#include "rdesignPubSubTypes.h"

namespace rdesign::service {
namespace {

namespace fdds = eprosima::fastdds::dds;
using Clock = std::chrono::steady_clock;

double MsBetween(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

std::string HostName() {
  char name[256] = {0};
  if (gethostname(name, sizeof name - 1) != 0) return "host";
  return name;
}

}  // namespace

Status ServiceOptions::Validate() const {
  if (workers < 1 || workers > 256) return InvalidArgument("--workers", "must be in [1, 256]");
  if (queue_capacity < 0) return InvalidArgument("--queue", "must be >= 0");
  if (max_queued_per_client < 0) {
    return InvalidArgument("--max-queued-per-client", "must be >= 0 (0: max(1, queue / 4))");
  }
  RDESIGN_RETURN_IF_ERROR(dds.Validate());
  RDESIGN_RETURN_IF_ERROR(cache.Validate());
  RDESIGN_RETURN_IF_ERROR(
      io::CheckNumber("--default-deadline-ms", default_deadline_ms, io::NumberRule::NonNegative()));
  if (!(status_period_ms >= 10 && status_period_ms <= 1500)) {
    return InvalidArgument("--status-period-ms",
                           "must be in [10, 1500] (the status liveliness lease is 2 s)");
  }
  RDESIGN_RETURN_IF_ERROR(
      io::CheckNumber("--drain-timeout", drain_timeout_s, io::NumberRule::NonNegative()));
  if (max_client_routes < 1) return InvalidArgument("--max-client-routes", "must be >= 1");
  RDESIGN_RETURN_IF_ERROR(
      io::CheckNumber("--client-route-idle-s", client_route_idle_s, io::NumberRule::NonNegative()));
  RDESIGN_RETURN_IF_ERROR(
      io::CheckNumber("held_reply_ttl_s", held_reply_ttl_s, io::NumberRule::NonNegative()));
  if (max_held_replies < 1) return InvalidArgument("--max-held-replies", "must be >= 1");
  if (instance_id.find('\'') != std::string::npos) {
    return InvalidArgument("--instance-id", "must not contain a quote");
  }
  return Status::Ok();
}

DesignService::DesignService(ServiceOptions options, std::vector<io::DesignKind> kinds)
    : options_(std::move(options)), kinds_(std::move(kinds)) {
  if (options_.instance_id.empty()) {
    options_.instance_id = HostName() + "-" + std::to_string(getpid());
  }
}

DesignService::~DesignService() { Stop(); }

std::string DesignService::Key(const idl::RequestHeader& header) {
  return header.client_id() + "#" + std::to_string(header.request_id());
}

Status DesignService::Start() {
  RDESIGN_RETURN_IF_ERROR(options_.Validate());
  // Before the participant: a state dir that cannot be used stops the start at once.
  RDESIGN_ASSIGN_OR_RETURN(cache_, ResultCache::Open(options_.cache));
  RDESIGN_ASSIGN_OR_RETURN(
      participant_, dds::Participant::Create(options_.dds, "rdesignd " + options_.instance_id));
  auto wake = [this] {
    {
      std::lock_guard<std::mutex> lock(intake_mutex_);
      intake_pending_ = true;
    }
    intake_wakeup_.notify_one();
  };
  for (const auto& kind : kinds_) {
    RDESIGN_ASSIGN_OR_RETURN(auto endpoint, dds::MakeServerEndpoint(*participant_, kind.name,
                                                                    options_.instance_id, wake));
    endpoints_.push_back(std::move(endpoint));
  }
  fdds::Topic* status_topic = participant_->GetTopic(
      dds::kStatusTopic, dds::GuardedTypeSupport<idl::ServiceStatusPubSubType>());
  fdds::Topic* progress_topic =
      participant_->GetTopic(dds::kProgressTopic, dds::GuardedTypeSupport<idl::ProgressPubSubType>());
  fdds::Topic* cancel_topic =
      participant_->GetTopic(dds::kCancelTopic, dds::GuardedTypeSupport<idl::CancelPubSubType>());
  status_writer_ = participant_->CreateWriter(status_topic, "rdesign_status_writer", nullptr);
  // Replies and progress go out per client, in its reply partition (dds/client_routes.h).
  routes_ = std::make_unique<dds::ClientRoutes>(
      *participant_, static_cast<std::size_t>(options_.max_client_routes),
      std::chrono::milliseconds(static_cast<long long>(options_.client_route_idle_s * 1e3)),
      std::chrono::milliseconds(static_cast<long long>(options_.held_reply_ttl_s * 1e3)),
      static_cast<std::size_t>(options_.max_held_replies), progress_topic);
  cancel_filter_ = participant_->CreateFilter(
      std::string(dds::kCancelTopic) + "/for/" + options_.instance_id, cancel_topic,
      "target_instance", {dds::SqlString(options_.instance_id), dds::SqlString("")});
  cancel_listener_.on_data = [wake](auto*) { wake(); };
  cancel_reader_ =
      participant_->CreateReader(cancel_filter_, "rdesign_cancel_reader", &cancel_listener_);
  if (status_writer_ == nullptr || progress_topic == nullptr || cancel_reader_ == nullptr) {
    return Unavailable("cannot create the status/progress/cancel endpoints");
  }
  // A client's reply reader is discovered before its first request (it is made when the client
  // starts): making its route then lets the writer match both ways in advance, so the first
  // reply does not wait for the client to discover a brand-new writer.
  std::map<std::string, std::size_t> reply_topics;
  for (std::size_t k = 0; k < kinds_.size(); ++k)
    reply_topics[dds::ReplyTopicName(kinds_[k].name)] = k;
  participant_->SetReaderDiscovered(
      [this, reply_topics](const std::string& topic, const std::vector<std::string>& partitions) {
        auto kind = reply_topics.find(topic);
        if (kind == reply_topics.end()) return;
        const std::string prefix = dds::kClientPartitionPrefix;
        bool added = false;
        {
          std::lock_guard<std::mutex> lock(intake_mutex_);
          for (const auto& partition : partitions) {
            if (partition.rfind(prefix, 0) != 0 || routes_to_prepare_.size() >= 1024) continue;
            routes_to_prepare_.emplace_back(kind->second, partition.substr(prefix.size()));
            added = true;
          }
          intake_pending_ = intake_pending_ || added;
        }
        if (added) intake_wakeup_.notify_one();
      });
  admission_ = ClientAdmission(options_.queue_capacity, options_.EffectiveMaxQueuedPerClient());
  started_ = Clock::now();
  accepting_ = true;
  for (int i = 0; i < options_.workers; ++i) workers_.emplace_back([this] { WorkerLoop(); });
  intake_thread_ = std::thread([this] { IntakeLoop(); });
  status_thread_ = std::thread([this] { StatusLoop(); });
  started_ok_ = true;
  std::vector<std::string> names;
  for (const auto& kind : kinds_) names.push_back(kind.name);
  spdlog::info(
      "event=started instance={} domain={} profile={} workers={} queue={} "
      "max_queued_per_client={} kinds={} echo={} guid_prefix={} cache={} cache_ttl_s={} "
      "state_dir={} journal_sync={} replayed={}",
      options_.instance_id, options_.dds.domain, options_.dds.profile, options_.workers,
      options_.queue_capacity, admission_.max_per_client(), fmt::join(names, ","), options_.echo,
      participant_->GuidPrefixString(), options_.cache.capacity, options_.cache.ttl_s,
      options_.cache.state_dir.empty() ? "none" : options_.cache.state_dir,
      options_.cache.sync == JournalSync::kEveryRecord ? "record" : "none", cache_->replay().kept);
  return Status::Ok();
}

void DesignService::IntakeLoop() {
  while (!stopping_threads_) {
    {
      std::unique_lock<std::mutex> lock(intake_mutex_);
      intake_wakeup_.wait_for(lock, std::chrono::milliseconds(100),
                              [this] { return intake_pending_ || stopping_threads_.load(); });
      intake_pending_ = false;
    }
    TakeCancels();
    PrepareRoutes();
    for (std::size_t k = 0; k < endpoints_.size(); ++k) {
      dds::ReceivedRequest request;
      while (endpoints_[k]->TakeRequest(&request)) {
        Admit(k, std::move(request));
        request = dds::ReceivedRequest();
      }
    }
  }
}

void DesignService::PrepareRoutes() {
  std::vector<std::pair<std::size_t, std::string>> prepare;
  {
    std::lock_guard<std::mutex> lock(intake_mutex_);
    prepare.swap(routes_to_prepare_);
  }
  for (const auto& [kind, client_id] : prepare) {
    auto route = routes_->Get(client_id);
    if (!route.ok()) {
      spdlog::debug("event=route_not_prepared client={} {}", client_id, route.status().ToString());
      continue;
    }
    (*route)->Reply(kind, *endpoints_[kind]);
  }
}

void DesignService::TakeCancels() {
  idl::Cancel cancel;
  fdds::SampleInfo info;
  while (dds::TakeNextValid(cancel_reader_, &cancel, &info)) {
    const std::string key = cancel.client_id() + "#" + std::to_string(cancel.request_id());
    std::lock_guard<std::mutex> lock(mutex_);
    if (auto it = in_flight_.find(key); it != in_flight_.end()) {
      // Only the participant that sent the request may cancel it: a client id and a request id
      // are no secret (under DDS Security another certificate may write cancels too), and a
      // client's cancel writer lives in the participant its requests come from.
      const auto& requester = it->second->identity.writer_guid().guidPrefix;
      const auto& sender = info.sample_identity.writer_guid().guidPrefix;
      if (sender != requester) {
        spdlog::warn(
            "event=cancel_refused client={} request={} reason=\"the cancel comes from "
            "participant {}, the request from {}\"",
            cancel.client_id(), cancel.request_id(), dds::PrefixToString(sender),
            dds::PrefixToString(requester));
        continue;
      }
      it->second->cancel = true;
      spdlog::info("event=cancel_requested client={} request={}", cancel.client_id(),
                   cancel.request_id());
    }
  }
}

void DesignService::Admit(std::size_t kind, dds::ReceivedRequest request) {
  const Clock::time_point received = Clock::now();
  ++received_;
  const idl::RequestHeader& header = request.header;
  // The requester's reply route, made now so that its writer matches the client's reply
  // reader while the request is validated, queued and run.
  StatusOr<std::shared_ptr<dds::ClientRoute>> route = routes_->Get(header.client_id());
  if (!route.ok()) {
    // An empty id, or one that is no partition name (wildcards): nowhere to reply.
    spdlog::warn("event=dropped reason=bad_client_id kind={} request={} {}", kinds_[kind].name,
                 header.request_id(), route.status().ToString());
    return;
  }
  const std::string key = Key(header);
  std::optional<RememberedReply> cached;
  {
    // With mutex_ held, in_flight_ first: a job is remembered (write-ahead) before its reply
    // and forgotten by in_flight_ after it, so a retry sees one or the other, never neither.
    std::lock_guard<std::mutex> lock(mutex_);
    if (in_flight_.count(key) != 0) {
      // A retry of a request still queued or running: its one reply is on the way.
      spdlog::info("event=retry_in_flight kind={} client={} request={} attempt={}",
                   kinds_[kind].name, header.client_id(), header.request_id(), header.attempt());
      return;
    }
    cached = cache_->Find(key);
  }
  const std::uint64_t fingerprint =
      request.document.ok() ? RequestFingerprint(kinds_[kind].name, *request.document) : 0;
  if (cached && cached->request_fingerprint != 0 && fingerprint != 0 &&
      cached->request_fingerprint != fingerprint) {
    // Not a retry: the request id was used before for another request. Not remembered.
    ++served_error_;
    spdlog::warn("event=request_id_reused kind={} client={} request={} attempt={}",
                 kinds_[kind].name, header.client_id(), header.request_id(), header.attempt());
    Reply(kind, header, request.identity,
          InvalidArgument("$.header.request_id",
                          "request id " + std::to_string(header.request_id()) + " of client " +
                              header.client_id() +
                              " was answered before for a different request; use a new id"),
          nullptr, 0, 0, received, false);
    return;
  }
  if (cached) {
    // A retry of an answered request (by this instance, or by the one before it when the
    // journal is on): the same reply again, not a second computation.
    ++cache_hits_;
    spdlog::info("event=replay kind={} client={} request={} attempt={} status={}",
                 kinds_[kind].name, header.client_id(), header.request_id(), header.attempt(),
                 StatusCodeName(cached->status.code()));
    Reply(kind, header, request.identity, cached->status,
          cached->result ? &*cached->result : nullptr, cached->queue_ms, cached->run_ms, received,
          true);
    return;
  }
  auto reject = [&](const Status& status, bool remember) {
    if (remember) Remember(key, status, 0, 0, nullptr, fingerprint);
    Reply(kind, header, request.identity, status, nullptr, 0, 0, received, false);
  };
  if (!request.document.ok()) {
    ++served_error_;
    reject(request.document.status(), true);
    return;
  }
  // The one validation: the registry's, as on the --local path.
  Status valid;
  try {
    valid = kinds_[kind].validate(*request.document);
  } catch (const std::exception& error) {
    valid = InternalError(std::string("validation threw: ") + error.what());
  }
  if (!valid.ok()) {
    ++served_error_;
    reject(valid, true);
    return;
  }
  if (!accepting_) {
    ++served_error_;
    reject(Status(StatusCode::kShuttingDown, "rdesignd " + options_.instance_id + " is stopping"),
           false);
    return;
  }
  if (options_.echo) {
    std::unique_lock<std::mutex> lock(mutex_);
    if (auto it = echo_results_.find(kind); it != echo_results_.end()) {
      const nlohmann::json result = it->second;
      lock.unlock();
      ++served_ok_;
      Reply(kind, header, request.identity, Status::Ok(), &result, 0, 0, received, false);
      return;
    }
  }
  auto job = std::make_shared<Job>();
  job->kind = kind;
  job->header = header;
  job->fingerprint = fingerprint;
  job->document = std::move(*request.document);
  job->identity = request.identity;
  job->received = received;
  job->route = std::move(*route);
  const double deadline_ms =
      header.deadline_ms() > 0 ? header.deadline_ms() : options_.default_deadline_ms;
  if (deadline_ms > 0) {
    job->deadline = received + std::chrono::microseconds(static_cast<long long>(deadline_ms * 1e3));
  }
  ClientAdmission::Decision decision;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    // A retry that arrived while this one was validated is still the same request.
    if (in_flight_.count(key) != 0) return;
    decision = admission_.TryAdmit(header.client_id(), queue_.size());
    if (decision == ClientAdmission::Decision::kAdmitted) {
      job->counted = true;
      queue_.push_back(job);
      in_flight_[key] = job;
    }
  }
  if (decision == ClientAdmission::Decision::kAdmitted) {
    queue_changed_.notify_one();
    return;
  }
  // Refusals are not remembered: a retry later may be admitted.
  ++rejected_full_;
  ++served_error_;
  if (decision == ClientAdmission::Decision::kClientLimit) {
    ++rejected_client_;
    const int limit = admission_.max_per_client();
    spdlog::warn("event=rejected reason=client_limit kind={} client={} request={} limit={}",
                 kinds_[kind].name, header.client_id(), header.request_id(), limit);
    reject(Status(StatusCode::kResourceExhausted,
                  "client " + header.client_id() + " has " + std::to_string(limit) +
                      " requests in flight (--max-queued-per-client " + std::to_string(limit) +
                      "); retry after one is answered"),
           false);
    return;
  }
  spdlog::warn("event=rejected reason=queue_full kind={} client={} request={} depth={}",
               kinds_[kind].name, header.client_id(), header.request_id(), options_.queue_capacity);
  reject(Status(StatusCode::kResourceExhausted, "queue full (" +
                                                    std::to_string(options_.queue_capacity) +
                                                    " requests waiting); retry later"),
         false);
}

void DesignService::WorkerLoop() {
  while (true) {
    std::shared_ptr<Job> job;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      queue_changed_.wait(lock, [this] { return stopping_workers_ || !queue_.empty(); });
      if (queue_.empty()) return;  // stopping and drained
      job = queue_.front();
      queue_.pop_front();
      ++running_;
    }
    RunJob(job);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      Finished(*job);
      --running_;
    }
    queue_changed_.notify_all();
  }
}

void DesignService::RunJob(const std::shared_ptr<Job>& job) {
  const io::DesignKind& kind = kinds_[job->kind];
  const Clock::time_point start = Clock::now();
  const double queue_ms = MsBetween(job->received, start);
  RunControl control;
  control.cancel_flag = &job->cancel;
  control.deadline = job->deadline;
  auto last_progress = std::make_shared<Clock::time_point>(start - std::chrono::seconds(1));
  control.progress = [this, job, last_progress](double fraction, std::string_view stage) {
    const Clock::time_point now = Clock::now();
    if (fraction < 1.0 && now - *last_progress < std::chrono::milliseconds(100)) return;
    *last_progress = now;
    idl::Progress progress;
    progress.client_id(job->header.client_id());
    progress.request_id(job->header.request_id());
    progress.instance_id(options_.instance_id);
    progress.fraction(fraction);
    progress.stage(std::string(stage));
    job->route->WriteProgress(progress);
  };
  StatusOr<nlohmann::json> result = Status(StatusCode::kInternal, "not run");
  if (job->shutdown) {
    result = Status(StatusCode::kShuttingDown, "rdesignd " + options_.instance_id + " is stopping");
  } else if (job->cancel) {
    result = Cancelled("cancelled before it started");
  } else if (Clock::now() > job->deadline) {
    result = DeadlineExceeded("deadline passed while queued");
  } else {
    try {
      result = kind.run(job->document, control);
    } catch (const std::exception& error) {
      result = InternalError(std::string("the engine threw: ") + error.what());
    }
  }
  const double run_ms = MsBetween(start, Clock::now());
  Status status = result.status();
  if (job->shutdown && !status.ok()) {
    status = Status(StatusCode::kShuttingDown, "rdesignd " + options_.instance_id +
                                                   " stopped before finishing (" +
                                                   status.message() + ")");
  }
  if (status.ok()) {
    ++served_ok_;
    if (options_.echo) {
      std::lock_guard<std::mutex> lock(mutex_);
      echo_results_.emplace(job->kind, *result);
    }
  } else {
    ++served_error_;
  }
  const nlohmann::json* body = status.ok() ? &*result : nullptr;
  {
    // Still in in_flight_ (a retry gets nothing extra) until the worker loop forgets it.
    std::lock_guard<std::mutex> lock(mutex_);
    ReleaseAdmission(*job);
  }
  // Write-ahead: remembered (journaled) before the reply, so that a reply a client may have
  // seen is never computed again, even across a crash. SHUTTING_DOWN is not remembered
  // (IsRememberedStatus): the next instance computes the retry.
  Remember(Key(job->header), status, queue_ms, run_ms, body, job->fingerprint);
  Reply(job->kind, job->header, job->identity, status, body, queue_ms, run_ms, job->received,
        false);
}

void DesignService::Reply(std::size_t kind, const idl::RequestHeader& request,
                          const eprosima::fastrtps::rtps::SampleIdentity& identity,
                          const Status& status, const nlohmann::json* result, double queue_ms,
                          double run_ms, Clock::time_point received, bool from_cache) {
  // This client's own route: its reply writer of this kind, in its reply partition. Looked up
  // again (not the job's copy) because the lookup marks the route used: its idle time then
  // counts from the reply, not from the request.
  StatusOr<std::shared_ptr<dds::ClientRoute>> route = routes_->Get(request.client_id());
  if (!route.ok()) {
    spdlog::error("event=reply_lost kind={} client={} request={} reason=\"no reply route: {}\"",
                  kinds_[kind].name, request.client_id(), request.request_id(),
                  route.status().ToString());
    return;
  }
  idl::ReplyHeader header;
  header.client_id(request.client_id());
  header.request_id(request.request_id());
  header.instance_id(options_.instance_id);
  header.status(idl_codec::ToIdl(status.code()));
  header.message(status.message());
  header.field_path(status.field_path());
  header.timings().queue_ms(queue_ms);
  header.timings().run_ms(run_ms);
  header.timings().total_ms(MsBetween(received, Clock::now()));
  header.from_cache(from_cache);
  // The lost-reply race: the writer is VOLATILE, so a reply written before it has matched a
  // reader of the requesting participant would be lost to it. Not matched yet: the route
  // holds the reply and writes it on the match (its flusher); this thread goes on at once.
  const dds::ClientRoute::Delivery delivery = (*route)->WriteOrHold(
      kind, *endpoints_[kind], identity.writer_guid().guidPrefix, header, result, identity);
  switch (delivery) {
    case dds::ClientRoute::Delivery::kNoWriter:
      spdlog::error("event=reply_lost kind={} client={} request={} reason=\"no reply writer\"",
                    kinds_[kind].name, request.client_id(), request.request_id());
      return;
    case dds::ClientRoute::Delivery::kDropped:  // logged by the route
      return;
    case dds::ClientRoute::Delivery::kHeld:
      spdlog::info(
          "event=reply_held kind={} client={} request={} status={} reason=\"the reply writer has "
          "not matched the requester's reply reader yet; written on the match\"",
          kinds_[kind].name, request.client_id(), request.request_id(),
          StatusCodeName(status.code()));
      return;
    case dds::ClientRoute::Delivery::kWritten:
    case dds::ClientRoute::Delivery::kRefused:
      break;
  }
  spdlog::info(
      "event=reply kind={} client={} request={} attempt={} status={} field_path={} queue_ms={:.2f} "
      "run_ms={:.2f} total_ms={:.2f} cached={} written={}",
      kinds_[kind].name, request.client_id(), request.request_id(), request.attempt(),
      StatusCodeName(status.code()), status.field_path(), queue_ms, run_ms,
      header.timings().total_ms(), from_cache, delivery == dds::ClientRoute::Delivery::kWritten);
}

void DesignService::ReleaseAdmission(Job& job) {
  if (!job.counted) return;
  job.counted = false;
  admission_.Release(job.header.client_id());
}

void DesignService::Finished(Job& job) {
  ReleaseAdmission(job);
  in_flight_.erase(Key(job.header));
}

void DesignService::Remember(const std::string& key, const Status& status, double queue_ms,
                             double run_ms, const nlohmann::json* result,
                             std::uint64_t request_fingerprint) {
  if (Status written = cache_->Remember(key, status, queue_ms, run_ms, result, request_fingerprint);
      !written.ok()) {
    // The reply still goes out and stays remembered in memory; only a restart would forget it.
    spdlog::error("event=journal_error key={} {}", key, written.ToString());
  }
}

void DesignService::PublishStatus() {
  idl::ServiceStatus status;
  status.instance_id(options_.instance_id);
  status.host(HostName());
  status.pid(getpid());
  status.participant_guid_prefix(participant_->GuidPrefixString());
  for (const auto& kind : kinds_) status.kinds().push_back(kind.name);
  status.accepting(accepting_);
  status.workers(options_.workers);
  status.queue_capacity(options_.queue_capacity);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    status.queue_depth(static_cast<std::uint32_t>(queue_.size()));
  }
  status.in_flight(static_cast<std::uint32_t>(running_.load()));
  status.received(received_);
  status.served_ok(served_ok_);
  status.served_error(served_error_);
  status.rejected_full(rejected_full_);
  status.cache_hits(cache_hits_);
  status.uptime_s(MsBetween(started_, Clock::now()) / 1e3);
  status_writer_->write(&status);
}

void DesignService::StatusLoop() {
  const auto period = std::chrono::microseconds(static_cast<long>(options_.status_period_ms * 1e3));
  while (!stopping_threads_) {
    PublishStatus();
    routes_->FlushHeld();  // backstop of the flusher (held replies go on the match) and TTL
    routes_->Sweep();      // idle or over-capacity routes whose replies are acknowledged
    std::unique_lock<std::mutex> lock(intake_mutex_);
    status_wakeup_.wait_for(lock, period, [this] { return stopping_threads_.load(); });
  }
}

void DesignService::Stop() {
  if (!started_ok_) return;
  std::call_once(stop_once_, [this] {
    spdlog::info("event=stopping instance={}", options_.instance_id);
    accepting_ = false;
    PublishStatus();
    // Queued but not started: rejected explicitly.
    std::deque<std::shared_ptr<Job>> queued;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      queued.swap(queue_);
    }
    for (const auto& job : queued) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        ReleaseAdmission(*job);
      }
      Reply(job->kind, job->header, job->identity,
            Status(StatusCode::kShuttingDown,
                   "rdesignd " + options_.instance_id + " is stopping; not started"),
            nullptr, 0, 0, job->received, false);
      std::lock_guard<std::mutex> lock(mutex_);
      Finished(*job);
    }
    queued.clear();  // their client routes must go before the participant does
    // Running: finish within the drain timeout, then cancel.
    const Clock::time_point drain_end =
        Clock::now() + std::chrono::milliseconds(static_cast<long>(options_.drain_timeout_s * 1e3));
    {
      std::unique_lock<std::mutex> lock(mutex_);
      queue_changed_.wait_until(lock, drain_end, [this] { return running_ == 0; });
      for (auto& [key, job] : in_flight_) {
        job->shutdown = true;
        job->cancel = true;
      }
      stopping_workers_ = true;
    }
    queue_changed_.notify_all();
    for (auto& worker : workers_) worker.join();
    stopping_threads_ = true;
    intake_wakeup_.notify_all();
    status_wakeup_.notify_all();
    if (intake_thread_.joinable()) intake_thread_.join();
    if (status_thread_.joinable()) status_thread_.join();
    PublishStatus();
    routes_->FlushHeld("stop");
    routes_->WaitForAcknowledgments(Clock::now() + std::chrono::seconds(2));
    // Leaving: readers see the instance disposed at once, not after the lease.
    idl::ServiceStatus key;
    key.instance_id(options_.instance_id);
    status_writer_->dispose(&key, fdds::HANDLE_NIL);
    status_writer_->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(1, 0));
    spdlog::info(
        "event=stopped instance={} received={} ok={} errors={} rejected_full={} "
        "rejected_client_limit={} cache_hits={} client_routes={} client_routes_created={} "
        "client_routes_evicted={}",
        options_.instance_id, received_.load(), served_ok_.load(), served_error_.load(),
        rejected_full_.load(), rejected_client_.load(), cache_hits_.load(), routes_->size(),
        routes_->created(), routes_->evicted());
    {
      // Every thread is joined: nothing may hold a client route past this point.
      std::lock_guard<std::mutex> lock(mutex_);
      queue_.clear();
      in_flight_.clear();
    }
    participant_->SetReaderDiscovered(nullptr);
    routes_.reset();
    endpoints_.clear();
    if (cancel_reader_ != nullptr) participant_->DeleteReader(cancel_reader_);
    if (cancel_filter_ != nullptr) participant_->get()->delete_contentfilteredtopic(cancel_filter_);
    participant_.reset();
  });
}

}  // namespace rdesign::service
