#include "common/service_client.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <functional>
#include <random>

#include "codec/codec.h"
#include "dds/take_next_valid.h"
#include "rdesign/io/json_cursor.h"
#include "rdesignPubSubTypes.h"

namespace rdesign::client {
namespace {

namespace fdds = eprosima::fastdds::dds;
using Clock = std::chrono::steady_clock;

Clock::duration Seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

}  // namespace

Status ClientOptions::Validate() const {
  RDESIGN_RETURN_IF_ERROR(dds.Validate());
  RDESIGN_RETURN_IF_ERROR(
      io::CheckNumber("--failover-timeout", failover_timeout_s, io::NumberRule::NonNegative()));
  RDESIGN_RETURN_IF_ERROR(
      io::CheckNumber("resend_interval_s", resend_interval_s, io::NumberRule::Positive()));
  return io::CheckNumber("instance_timeout_s", instance_timeout_s, io::NumberRule::Positive());
}

Status CallOptions::Validate() const {
  RDESIGN_RETURN_IF_ERROR(
      io::CheckNumber("--deadline-ms", deadline_ms, io::NumberRule::NonNegative()));
  return io::CheckNumber("--timeout", timeout_s, io::NumberRule::NonNegative());
}

StatusOr<std::unique_ptr<ServiceClient>> ServiceClient::Create(ClientOptions options) {
  RDESIGN_RETURN_IF_ERROR(options.Validate());
  if (options.client_id.empty()) options.client_id = DefaultClientId();
  RDESIGN_RETURN_IF_ERROR(dds::ValidateClientId(options.client_id));
  std::unique_ptr<ServiceClient> self(new ServiceClient(options));
  RDESIGN_ASSIGN_OR_RETURN(self->participant_,
                           dds::Participant::Create(options.dds, "rdesign " + options.client_id));
  {
    std::random_device random;
    // Request ids start at a random point so that a restarted client reusing its client id
    // never collides with replies the service still remembers.
    self->next_request_id_ = (static_cast<std::uint64_t>(random()) << 20) + 1;
  }
  ServiceClient* raw = self.get();
  fdds::Topic* status_topic = self->participant_->GetTopic(
      dds::kStatusTopic, dds::GuardedTypeSupport<idl::ServiceStatusPubSubType>());
  fdds::Topic* progress_topic = self->participant_->GetTopic(
      dds::kProgressTopic, dds::GuardedTypeSupport<idl::ProgressPubSubType>());
  fdds::Topic* cancel_topic = self->participant_->GetTopic(
      dds::kCancelTopic, dds::GuardedTypeSupport<idl::CancelPubSubType>());
  self->status_listener_.on_data = [raw](fdds::DataReader* reader) { raw->OnStatus(reader); };
  self->status_reader_ = self->participant_->CreateReader(status_topic, "rdesign_status_reader",
                                                          &self->status_listener_);
  // Replies and progress for this client arrive in its own partition: the service writes them
  // with writers of that partition only (dds/endpoints.h), so other clients' replies never
  // reach this participant.
  self->reply_subscriber_ =
      self->participant_->CreateSubscriber(dds::ClientPartition(options.client_id));
  if (self->reply_subscriber_ == nullptr) {
    return Unavailable("cannot create the reply subscriber (partition " +
                       dds::ClientPartition(options.client_id) + ")");
  }
  // The client_id filter is a second check (dds/field_filter.h), as on the reply readers.
  self->progress_filter_ = self->participant_->CreateFilter(
      std::string(dds::kProgressTopic) + "/for/" + options.client_id, progress_topic, "client_id",
      {dds::SqlString(options.client_id)});
  self->progress_listener_.on_data = [raw](fdds::DataReader* reader) { raw->OnProgress(reader); };
  self->progress_reader_ =
      self->participant_->CreateReader(self->progress_filter_, "rdesign_progress_reader",
                                       &self->progress_listener_, self->reply_subscriber_);
  if (self->progress_reader_ == nullptr && self->progress_filter_ != nullptr) {
    // The first reader in this client's reply partition. Under DDS Security, Access-Permissions
    // refuses it when the partition is not in this certificate's subscribe grant (logged by Fast
    // DDS as "... partition not found in rule"): say which setting to change, instead of
    // running on without replies.
    return InvalidArgument(
        "client_id",
        "Fast DDS refused this client's reader in its reply partition " +
            dds::ClientPartition(options.client_id) +
            "; with DDS Security that means this certificate's grant does not cover the "
            "partition: a client certificate with CN=NAME may use the client ids NAME and "
            "NAME-... only, and a non-client identity none (docs/security.md)");
  }
  self->cancel_writer_ =
      self->participant_->CreateWriter(cancel_topic, "rdesign_cancel_writer", nullptr);
  if (self->status_reader_ == nullptr || self->progress_reader_ == nullptr ||
      self->cancel_writer_ == nullptr) {
    return Unavailable("cannot create the status/progress/cancel endpoints");
  }
  spdlog::debug("client {}: participant and status/progress/cancel endpoints ready",
                options.client_id);
  for (const auto& kind : options.kinds) {
    RDESIGN_RETURN_IF_ERROR(self->Endpoint(kind).status());
    spdlog::debug("client {}: {} endpoints ready", options.client_id, kind);
  }
  return self;
}

ServiceClient::~ServiceClient() {
  // Endpoints and readers first: their listeners point into this object. Deleted after
  // endpoints_mutex_ is released: deleting a reader waits for its running listener, which may
  // be waiting for that lock in OnReplies (and then finds no endpoint).
  std::map<std::string, std::unique_ptr<dds::ClientEndpoint>> endpoints;
  {
    std::lock_guard<std::mutex> lock(endpoints_mutex_);
    endpoints.swap(endpoints_);
  }
  endpoints.clear();
  if (participant_ != nullptr) {
    participant_->DeleteReader(status_reader_);
    participant_->DeleteReader(progress_reader_);
    if (progress_filter_ != nullptr) {
      participant_->get()->delete_contentfilteredtopic(progress_filter_);
    }
    participant_->DeleteSubscriber(reply_subscriber_);
  }
  participant_.reset();
}

std::uint64_t ServiceClient::NewRequestId() { return next_request_id_++; }

std::vector<eprosima::fastrtps::rtps::GUID_t> ServiceClient::MatchedReplyWriters(
    const std::string& kind) {
  auto endpoint = Endpoint(kind);
  if (!endpoint.ok()) return {};
  return (*endpoint)->reply_matches().guids();
}

StatusOr<dds::ClientEndpoint*> ServiceClient::Endpoint(const std::string& kind) {
  std::lock_guard<std::mutex> lock(endpoints_mutex_);
  if (auto it = endpoints_.find(kind); it != endpoints_.end()) return it->second.get();
  RDESIGN_ASSIGN_OR_RETURN(
      auto endpoint, dds::MakeClientEndpoint(*participant_, kind, options_.client_id,
                                             reply_subscriber_, [this, kind] { OnReplies(kind); }));
  dds::ClientEndpoint* raw = endpoint.get();
  endpoints_[kind] = std::move(endpoint);
  return raw;
}

void ServiceClient::OnReplies(const std::string& kind) {
  // Held while taking, so that the destructor cannot delete the endpoint under us.
  std::lock_guard<std::mutex> endpoints_lock(endpoints_mutex_);
  auto found = endpoints_.find(kind);
  if (found == endpoints_.end()) return;  // during construction; taken on the next callback
  dds::ClientEndpoint* endpoint = found->second.get();
  dds::ReceivedReply reply;
  while (endpoint->TakeReply(&reply)) {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = pending_.find(reply.header.request_id());
    if (it == pending_.end() || it->second.done) {
      ++duplicates_;
    } else {
      it->second.done = true;
      it->second.reply = std::move(reply);
    }
    reply = dds::ReceivedReply();
  }
  changed_.notify_all();
}

void ServiceClient::OnStatus(fdds::DataReader* reader) {
  // Taken before mutex_ is locked: this runs with the reader's lock held (dds/match_tracker.h),
  // so no thread may hold mutex_ while it calls into the reader, or the two deadlock.
  std::vector<std::pair<idl::ServiceStatus, fdds::SampleInfo>> samples;
  idl::ServiceStatus status;
  fdds::SampleInfo info;
  while (dds::TakeNextValid(reader, &status, &info, /*keep_invalid=*/true)) {
    samples.emplace_back(status, info);
  }
  if (samples.empty()) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& [sample, sample_info] : samples) {
      if (sample_info.valid_data) {
        InstanceInfo& instance = instances_[sample.instance_id()];
        instance.status = sample;
        instance.last_seen = Clock::now();
        // A sample is proof of life; a lost writer shows as a status older than the lease.
        // (instance_state is not used: a restarted instance with the same id writes the same
        // key while the dead incarnation's NOT_ALIVE_NO_WRITERS may still arrive.)
        instance.alive = true;
        instance_handles_[sample.instance_id()] = sample_info.instance_handle;
      } else if (sample_info.instance_state == fdds::NOT_ALIVE_DISPOSED_INSTANCE_STATE) {
        // Disposed by a clean stop: found by its key's handle.
        for (const auto& [id, handle] : instance_handles_) {
          if (handle == sample_info.instance_handle) instances_[id].alive = false;
        }
      }
    }
  }
  changed_.notify_all();
}

void ServiceClient::OnProgress(fdds::DataReader* reader) {
  idl::Progress progress;
  fdds::SampleInfo info;
  while (dds::TakeNextValid(reader, &progress, &info)) {
    std::function<void(double, const std::string&)> callback;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      auto it = pending_.find(progress.request_id());
      if (it != pending_.end()) callback = it->second.on_progress;
    }
    if (callback) callback(progress.fraction(), progress.stage());
  }
}

std::vector<InstanceInfo> ServiceClient::Instances() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<InstanceInfo> out;
  for (const auto& [id, instance] : instances_) {
    if (instance.alive &&
        Clock::now() - instance.last_seen < Seconds(options_.instance_timeout_s)) {
      out.push_back(instance);
    }
  }
  return out;
}

bool ServiceClient::IsAlive(const std::string& instance_id, const std::string& prefix) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = instances_.find(instance_id);
  return it != instances_.end() && it->second.alive &&
         it->second.status.participant_guid_prefix() == prefix &&
         Clock::now() - it->second.last_seen < Seconds(options_.instance_timeout_s);
}

std::optional<InstanceInfo> ServiceClient::Pick(const std::string& kind,
                                                const std::set<std::string>& avoid) {
  std::lock_guard<std::mutex> lock(mutex_);
  std::optional<InstanceInfo> best;
  double best_score = 0;
  std::size_t best_tie = 0;
  for (const auto& [id, instance] : instances_) {
    const idl::ServiceStatus& s = instance.status;
    if (!instance.alive || !s.accepting() ||
        Clock::now() - instance.last_seen >= Seconds(options_.instance_timeout_s)) {
      continue;
    }
    if (!options_.target_instance.empty() && id != options_.target_instance) continue;
    if (avoid.count(id + "/" + s.participant_guid_prefix()) != 0) continue;
    if (std::find(s.kinds().begin(), s.kinds().end(), kind) == s.kinds().end()) continue;
    const double score = (s.queue_depth() + s.in_flight()) /
                         static_cast<double>(std::max<std::uint32_t>(1, s.workers()));
    // Equal loads: spread clients by a hash, so that many clients starting together do not all
    // pick the same instance from the same stale status.
    const std::size_t tie = std::hash<std::string>()(options_.client_id + "/" + id);
    if (!best || score < best_score || (score == best_score && tie < best_tie)) {
      best = instance;
      best_score = score;
      best_tie = tie;
    }
  }
  return best;
}

bool ServiceClient::WaitForInstance(const std::string& kind, Clock::duration timeout) {
  const Clock::time_point end = Clock::now() + timeout;
  while (Clock::now() < end) {
    if (Pick(kind, {})) return true;
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait_for(lock, std::chrono::milliseconds(50));
  }
  return false;
}

void ServiceClient::SendCancel(const std::string& instance, std::uint64_t request_id) {
  idl::Cancel cancel;
  cancel.client_id(options_.client_id);
  cancel.request_id(request_id);
  cancel.target_instance(instance);
  cancel_writer_->write(&cancel);
}

CallResult ServiceClient::Call(const std::string& kind, const nlohmann::json& request,
                               const CallOptions& call) {
  CallResult out;
  if (Status valid = call.Validate(); !valid.ok()) {
    out.status = valid;
    return out;
  }
  out.request_id = call.request_id != 0 ? call.request_id : NewRequestId();
  auto endpoint_or = Endpoint(kind);
  if (!endpoint_or.ok()) {
    out.status = endpoint_or.status();
    return out;
  }
  dds::ClientEndpoint* endpoint = *endpoint_or;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    pending_[out.request_id].on_progress = call.on_progress;
  }
  const Clock::time_point start = Clock::now();
  // Every wait below ends by `give_up` (the call's timeout), so Call always returns in time.
  const Clock::time_point give_up =
      call.timeout_s > 0 ? start + Seconds(call.timeout_s) : Clock::time_point::max();
  const auto timed_out = [&] { return Clock::now() >= give_up; };
  std::set<std::string> avoid;  // "instance/prefix" that answered SHUTTING_DOWN
  // "instance/prefix" alive on the status topic whose endpoints did not match in time: left
  // out for a while so that another live instance gets the request.
  std::map<std::string, Clock::time_point> unmatched;
  std::string last_unmatched;  // for the error message
  std::optional<InstanceInfo> current;
  eprosima::fastrtps::rtps::GuidPrefix_t prefix;
  Clock::time_point sent_at, lost_since = start;
  bool cancel_sent = false;
  std::vector<eprosima::fastrtps::rtps::SampleIdentity> sent;

  auto send = [&] {
    idl::RequestHeader header;
    header.client_id(options_.client_id);
    header.request_id(out.request_id);
    header.target_instance(current->status.instance_id());
    header.kind(kind);
    header.deadline_ms(call.deadline_ms);
    header.attempt(static_cast<std::uint32_t>(++out.attempts));
    auto identity = endpoint->SendRequest(header, request);
    if (identity.ok()) sent.push_back(*identity);
    out.instances.push_back(current->status.instance_id());
    sent_at = Clock::now();
  };

  const auto unavailable = [&](const std::string& after) {
    std::string message = "no live rdesignd instance serves \"" + kind + "\" on domain " +
                          std::to_string(options_.dds.domain) + " (profile " +
                          options_.dds.profile + ") " + after;
    if (!last_unmatched.empty()) {
      message += "; instance " + last_unmatched +
                 " is alive but its request/reply endpoints never matched this client";
    }
    if (out.attempts > 0) {
      message += " (the request was sent " + std::to_string(out.attempts) + " times)";
    }
    return Unavailable(message);
  };

  while (true) {
    if (timed_out()) {
      // Sent and not answered: the deadline; never sent: nothing reachable.
      out.status = out.attempts > 0 && current
                       ? DeadlineExceeded("no reply within " + std::to_string(call.timeout_s) +
                                          " s (the request was sent " +
                                          std::to_string(out.attempts) + " times)")
                       : unavailable("within the call's timeout of " +
                                     std::to_string(call.timeout_s) + " s");
      break;
    }
    if (call.cancel != nullptr && call.cancel->load() && !cancel_sent && current) {
      SendCancel(current->status.instance_id(), out.request_id);
      cancel_sent = true;
    }
    if (!current) {
      std::set<std::string> skip = avoid;
      for (auto it = unmatched.begin(); it != unmatched.end();) {
        if (it->second <= Clock::now()) {
          it = unmatched.erase(it);
        } else {
          skip.insert((it++)->first);
        }
      }
      current = Pick(kind, skip);
      if (!current) {
        if (Clock::now() - lost_since > Seconds(options_.failover_timeout_s) ||
            (call.cancel != nullptr && call.cancel->load())) {
          out.status = unavailable(
              "after " + std::to_string(static_cast<int>(options_.failover_timeout_s)) + " s");
          break;
        }
        std::unique_lock<std::mutex> lock(mutex_);
        changed_.wait_for(lock, std::chrono::milliseconds(50));
        continue;
      }
      spdlog::debug("client {}: request {} -> instance {}", options_.client_id, out.request_id,
                    current->status.instance_id());
      dds::PrefixFromString(current->status.participant_guid_prefix(), &prefix);
      // Send only once the request writer has matched this instance (no lost request). The
      // reply direction cannot be awaited here: the instance may make this client's reply
      // writer (in this client's partition) only when the first request arrives, and holds a
      // reply until that writer has matched this client's reply reader (dds/client_routes.h).
      const Clock::time_point failover_end = lost_since + Seconds(options_.failover_timeout_s);
      const Clock::time_point match_end =
          std::min({Clock::now() + std::chrono::seconds(5), give_up, failover_end});
      while (Clock::now() < match_end && !endpoint->request_matches().HasPrefix(prefix)) {
        endpoint->request_matches().WaitForPrefix(prefix, std::chrono::milliseconds(20));
      }
      if (!endpoint->request_matches().HasPrefix(prefix)) {
        // Alive but not matched (e.g. partial discovery): another live instance first; this
        // one again after a pause. The timeout and the failover timeout bound the retries.
        spdlog::debug("client {}: instance {} alive but not matched; request {} tries another",
                      options_.client_id, current->status.instance_id(), out.request_id);
        last_unmatched = current->status.instance_id();
        unmatched[current->status.instance_id() + "/" + current->status.participant_guid_prefix()] =
            Clock::now() + std::chrono::seconds(2);
        current.reset();
        if (Clock::now() >= failover_end) {
          out.status = unavailable(
              "after " + std::to_string(static_cast<int>(options_.failover_timeout_s)) + " s");
          break;
        }
        continue;
      }
      spdlog::debug("client {}: matched {}, sending request {}", options_.client_id,
                    current->status.instance_id(), out.request_id);
      send();
    }
    {
      std::unique_lock<std::mutex> lock(mutex_);
      changed_.wait_for(lock, std::chrono::milliseconds(50),
                        [&] { return pending_[out.request_id].done; });
      Pending& pending = pending_[out.request_id];
      if (pending.done) {
        const bool correlated =
            std::find(sent.begin(), sent.end(), pending.reply.related) != sent.end();
        const StatusCode code = idl_codec::FromIdl(pending.reply.header.status());
        if (code == StatusCode::kShuttingDown && call.retry_shutting_down && !cancel_sent) {
          // Not computed: send the same request id to the next (or restarted) instance.
          avoid.insert(current->status.instance_id() + "/" +
                       current->status.participant_guid_prefix());
          pending.done = false;
          current.reset();
          lost_since = Clock::now();
          continue;
        }
        out.header = pending.reply.header;
        out.status =
            Status(code, pending.reply.header.message(), pending.reply.header.field_path());
        if (code == StatusCode::kOk) {
          if (pending.reply.result.ok()) {
            out.result = std::move(*pending.reply.result);
          } else {
            out.status = pending.reply.result.status().WithContext("undecodable reply");
          }
        }
        if (!correlated) ++uncorrelated_;
        break;
      }
    }
    if (!IsAlive(current->status.instance_id(), current->status.participant_guid_prefix())) {
      current.reset();  // lost: the next live instance gets the same request id
      lost_since = Clock::now();
      continue;
    }
    if (Clock::now() - sent_at > Seconds(options_.resend_interval_s)) send();
    if (cancel_sent && Clock::now() - sent_at > std::chrono::seconds(30)) {
      out.status = Cancelled("cancelled (the service did not confirm)");
      break;
    }
  }
  std::lock_guard<std::mutex> lock(mutex_);
  pending_.erase(out.request_id);
  return out;
}

}  // namespace rdesign::client
