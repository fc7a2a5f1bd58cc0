// A client of rdesignd: picks a live instance from the status topic, addresses each request to
// it (header.target_instance), sends only once its request writer has matched that instance
// (the instance replies only once its writer for this client, in this client's reply partition,
// has matched this client's reply reader), waits for the reply correlated by request id (and
// the request's sample identity), and when the instance goes away (status lease lost, disposed,
// SHUTTING_DOWN) re-sends the same request id to the next live instance. Thread-safe: several
// threads may call Call() at once (the load generator does).
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "dds/dds_options.h"
#include "dds/endpoints.h"
#include "dds/participant.h"
#include "rdesign.h"
#include "rdesign/core/status.h"

namespace rdesign::client {

struct ClientOptions {
  dds::DdsOptions dds = dds::DdsOptions::FromEnvironment();
  // Unique per client process; names the DDS partition of this client's replies and progress
  // ("rdesign.client.<client_id>"), so it may hold only letters, digits and "-_.:@+"
  // (dds::ValidateClientId). Default ("" here): "<host>-<pid>-<random>". Under DDS Security a
  // certificate may read only its own partitions (deploy/security/make-pki.sh: id NAME or
  // NAME-*, NAME its CN), so secured clients must set it (rdesign --client-id, rdesign-load
  // --client-id-prefix); an id outside the grant fails Create() with INVALID_ARGUMENT at
  // field path "client_id" (Fast DDS refuses the reply-partition readers).
  std::string client_id;
  // Only this instance ("" = the least loaded live one).
  std::string target_instance;
  // How long to wait for a live instance (first send and after a loss). Default 30 s.
  double failover_timeout_s = 30;
  // Re-send (same request id) when no reply came for this long; the service answers a retry
  // of a running request with nothing and of an answered one from its cache. Default 60 s.
  double resend_interval_s = 60;
  // An instance whose status is older than this is taken for lost. Default 2.5 s (lease 2 s).
  double instance_timeout_s = 2.5;
  // Kinds whose endpoints are created up front (others on first use).
  std::vector<std::string> kinds;

  // INVALID_ARGUMENT naming the option (the CLIs' flag names) for a bad domain, a negative or
  // non-finite failover timeout, or a non-positive resend interval or instance timeout.
  // client_id is checked by Create() (dds::ValidateClientId). Create() calls this.
  Status Validate() const;
};

struct CallOptions {
  // Relative deadline the service enforces (0: none).
  double deadline_ms = 0;
  // The client gives up after this long (0: never) with DEADLINE_EXCEEDED.
  double timeout_s = 0;
  // Re-send to another (or the restarted) instance after a SHUTTING_DOWN reply.
  bool retry_shutting_down = true;
  // Set by another thread to cancel: a Cancel is sent and the CANCELLED reply awaited.
  const std::atomic<bool>* cancel = nullptr;
  // Progress of the request (fraction of the stage, stage name), on a DDS thread.
  std::function<void(double, const std::string&)> on_progress;
  // Fixed request id (0: a new one).
  std::uint64_t request_id = 0;

  // INVALID_ARGUMENT at "--deadline-ms" / "--timeout" unless each is finite and >= 0. Call()
  // returns it without sending.
  Status Validate() const;
};

struct CallResult {
  Status status;            // the service's status, or UNAVAILABLE/DEADLINE_EXCEEDED locally
  nlohmann::json result;    // the result JSON when status is OK
  idl::ReplyHeader header;  // the reply's header (when a reply came)
  std::uint64_t request_id = 0;
  int attempts = 0;                    // sends of this request id
  std::vector<std::string> instances;  // instances it was sent to, in order
};

struct InstanceInfo {
  idl::ServiceStatus status;
  std::chrono::steady_clock::time_point last_seen;
  bool alive = false;
};

class ServiceClient {
 public:
  static StatusOr<std::unique_ptr<ServiceClient>> Create(ClientOptions options);
  ~ServiceClient();
  ServiceClient(const ServiceClient&) = delete;
  ServiceClient& operator=(const ServiceClient&) = delete;

  CallResult Call(const std::string& kind, const nlohmann::json& request,
                  const CallOptions& options = {});

  // Live instances as last seen on the status topic.
  std::vector<InstanceInfo> Instances() const;
  // Waits up to `timeout` for a live instance serving `kind`.
  bool WaitForInstance(const std::string& kind, std::chrono::steady_clock::duration timeout);

  const std::string& client_id() const { return options_.client_id; }
  // Replies received for a request id that was already answered (or never asked).
  std::uint64_t duplicate_replies() const { return duplicates_; }
  // Replies whose related_sample_identity matches none of the request's sends (kept: the
  // request id matches; counted because it should not happen).
  std::uint64_t uncorrelated_replies() const { return uncorrelated_; }
  std::uint64_t NewRequestId();
  // The reply writers (of the service instances) that this client's `kind` reply reader has
  // matched: only writers of this client's partition can match it.
  std::vector<eprosima::fastrtps::rtps::GUID_t> MatchedReplyWriters(const std::string& kind);

 private:
  explicit ServiceClient(ClientOptions options) : options_(std::move(options)) {}
  struct Pending {
    bool done = false;
    dds::ReceivedReply reply;
    std::function<void(double, const std::string&)> on_progress;
  };
  StatusOr<dds::ClientEndpoint*> Endpoint(const std::string& kind);
  std::optional<InstanceInfo> Pick(const std::string& kind, const std::set<std::string>& avoid);
  bool IsAlive(const std::string& instance_id, const std::string& prefix);
  void OnReplies(const std::string& kind);
  // Listeners of the status and progress readers (on DDS threads, `reader` the one holding the
  // samples): each takes its samples first and only then locks mutex_.
  void OnStatus(eprosima::fastdds::dds::DataReader* reader);
  void OnProgress(eprosima::fastdds::dds::DataReader* reader);
  void SendCancel(const std::string& instance, std::uint64_t request_id);

  ClientOptions options_;
  std::unique_ptr<dds::Participant> participant_;
  std::mutex endpoints_mutex_;
  std::map<std::string, std::unique_ptr<dds::ClientEndpoint>> endpoints_;

  eprosima::fastdds::dds::DataReader* status_reader_ = nullptr;
  dds::ReaderMatchListener status_listener_;
  // In this client's reply partition: the reply readers and the progress reader.
  eprosima::fastdds::dds::Subscriber* reply_subscriber_ = nullptr;
  eprosima::fastdds::dds::DataReader* progress_reader_ = nullptr;
  eprosima::fastdds::dds::ContentFilteredTopic* progress_filter_ = nullptr;
  dds::ReaderMatchListener progress_listener_;
  eprosima::fastdds::dds::DataWriter* cancel_writer_ = nullptr;

  mutable std::mutex mutex_;  // pending_, instances_
  std::condition_variable changed_;
  std::map<std::uint64_t, Pending> pending_;
  std::map<std::string, InstanceInfo> instances_;
  // The status topic's instance handle of each instance id (to find a disposed one).
  std::map<std::string, eprosima::fastrtps::rtps::InstanceHandle_t> instance_handles_;
  std::atomic<std::uint64_t> duplicates_{0};
  std::atomic<std::uint64_t> uncorrelated_{0};
  std::atomic<std::uint64_t> next_request_id_{0};
};

}  // namespace rdesign::client
