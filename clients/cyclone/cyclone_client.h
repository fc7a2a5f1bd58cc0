// A Cyclone DDS client of rdesignd, matching what clients/common/service_client.h does with
// Fast DDS, on the same topics, type names, partitions and QoS (deploy/rdesign-dds-profiles.xml):
//  - the status topic rdesign/status (reliable, transient-local, keep last 1, manual-by-topic
//    liveliness 2 s) names the live instances; one serving the kind is picked (the least loaded,
//    or --instance), and the request addressed to it in header.target_instance;
//  - the request goes on rdesign/<kind>/request (reliable, volatile, keep last 256, default
//    partition) once the request writer has matched a reader of that instance's participant
//    (ServiceStatus.participant_guid_prefix);
//  - the reply comes on rdesign/<kind>/reply to a reader in the partition
//    "rdesign.client.<client_id>" (reliable, volatile, keep last 256), correlated by client id
//    and request id; a request without a reply is re-sent, with the same id, every
//    resend_interval_s (the service answers a retry from its result cache).
// Single-threaded; one call at a time.
#pragma once

#include <dds/dds.h>

#include <chrono>
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "rdesign/core/status.h"
#include "typed_json.h"

namespace rdesign::cyclone {

struct Wire;  // where a kind's samples keep their parts (cyclone_client.cc)

// Owns one Cyclone entity: deleted (with its children) when this goes.
class Entity {
 public:
  Entity() = default;
  explicit Entity(dds_entity_t handle) : handle_(handle) {}
  ~Entity() { Reset(); }
  Entity(Entity&& other) noexcept : handle_(other.handle_) { other.handle_ = 0; }
  Entity& operator=(Entity&& other) noexcept {
    if (this != &other) {
      Reset();
      handle_ = other.handle_;
      other.handle_ = 0;
    }
    return *this;
  }
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;
  dds_entity_t get() const { return handle_; }

 private:
  void Reset() {
    if (handle_ > 0) dds_delete(handle_);
    handle_ = 0;
  }
  dds_entity_t handle_ = 0;
};

// Owns a QoS object.
struct QosDeleter {
  void operator()(dds_qos_t* qos) const { dds_delete_qos(qos); }
};
using Qos = std::unique_ptr<dds_qos_t, QosDeleter>;

struct ClientOptions {
  int domain = 0;          // DDS domain (rdesignd's --domain / RDESIGN_DOMAIN)
  std::string client_id;   // names the reply partition; default "<host>-<pid>-<random>"
  std::string instance;    // only this rdesignd instance ("" = the least loaded live one)
  double timeout_s = 120;  // for an instance, the match and the reply together
  // Re-send (same request id) when no reply came for this long.
  double resend_interval_s = 10;
};

struct CallOutcome {
  Status status;          // the service's status (or UNAVAILABLE / DEADLINE_EXCEEDED here)
  nlohmann::json result;  // the result JSON when status is OK
  std::string instance;   // who answered
};

class Client {
 public:
  // INVALID_ARGUMENT at "--domain", "--client-id" or "--timeout" for a bad option; UNAVAILABLE
  // when Cyclone refuses an entity.
  static StatusOr<std::unique_ptr<Client>> Create(ClientOptions options);
  CallOutcome Call(const std::string& kind, const nlohmann::json& request);
  const std::string& client_id() const { return options_.client_id; }

 private:
  explicit Client(ClientOptions options) : options_(std::move(options)) {}
  struct Instance {
    std::string id;
    std::string guid_prefix;
  };
  struct KindEndpoints;
  enum class Peers { kReaders, kWriters };
  StatusOr<Instance> WaitForInstance(const std::string& kind,
                                     std::chrono::steady_clock::time_point until);
  // Whether `entity` (a writer: kReaders; a reader: kWriters) has matched an endpoint of the
  // participant with this GUID prefix; and waiting for it until `until`.
  bool MatchedParticipant(dds_entity_t entity, Peers peers, const std::string& guid_prefix) const;
  bool WaitForMatch(dds_entity_t entity, Peers peers, const std::string& guid_prefix,
                    std::chrono::steady_clock::time_point until) const;
  // Takes replies until the one to `request_id` (true, decoded into `out`) or none is left.
  bool TakeReply(const KindEndpoints& endpoints, const Wire& wire, std::uint64_t request_id,
                 CallOutcome* out) const;
  static CallOutcome DecodeReply(const KindEndpoints& endpoints, const Wire& wire,
                                 const void* sample);

  ClientOptions options_;
  Entity participant_;
  Entity status_topic_;
  Entity status_reader_;
  Entity reply_subscriber_;
  std::uint64_t next_request_id_ = 0;
};

}  // namespace rdesign::cyclone
