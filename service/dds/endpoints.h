// The request/reply endpoints of one request kind, for the service and for a client. Topics:
//   rdesign/<kind>/request   <Kind>Request   client -> service, filtered to the instance
//   rdesign/<kind>/reply     <Kind>Reply     service -> client, in the client's partition
// Replies (and progress) travel in a DDS partition per client, ClientPartition(client_id): the
// client's reply readers live in a Subscriber of that partition, and the service writes each
// client's replies with writers of its own in a Publisher of the same partition
// (service/dds/client_routes.h), so a reply is sent only to its requester's readers.
// (weighting, placement and diagnose have typed bodies; any other kind uses GenericRequest /
// GenericReply). Replies carry the request's sample identity as related_sample_identity and
// the client's request id in their header. Above this layer requests and results are JSON.
#pragma once

#include <fastdds/rtps/common/SampleIdentity.h>

#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "common/client_id.h"
#include "dds/match_tracker.h"
#include "dds/participant.h"
#include "rdesign.h"
#include "rdesign/core/status.h"

namespace rdesign::dds {

std::string RequestTopicName(const std::string& kind);
std::string ReplyTopicName(const std::string& kind);
inline constexpr const char* kStatusTopic = "rdesign/status";
inline constexpr const char* kProgressTopic = "rdesign/progress";
inline constexpr const char* kCancelTopic = "rdesign/cancel";

struct ReceivedRequest {
  idl::RequestHeader header;
  // The request JSON rebuilt from the sample (format errors: INVALID_ARGUMENT).
  StatusOr<nlohmann::json> document = Status(StatusCode::kInternal, "not decoded");
  eprosima::fastrtps::rtps::SampleIdentity identity;
};

struct ReceivedReply {
  idl::ReplyHeader header;
  // The result JSON for an OK reply.
  StatusOr<nlohmann::json> result = Status(StatusCode::kInternal, "not decoded");
  eprosima::fastrtps::rtps::SampleIdentity related;
};

// One client's reply writer of one kind (profile rdesign_reply_writer).
class ReplyWriter {
 public:
  virtual ~ReplyWriter() = default;
  // `result` only for an OK header. False if the writer refused.
  virtual bool WriteReply(const idl::ReplyHeader& header, const nlohmann::json* result,
                          const eprosima::fastrtps::rtps::SampleIdentity& related) = 0;
  // The reply readers this writer has matched (only its client's, by the partition).
  virtual const MatchTracker& matches() const = 0;
  virtual eprosima::fastdds::dds::DataWriter* writer() = 0;
};

class ServerEndpoint {
 public:
  virtual ~ServerEndpoint() = default;
  // Takes one request; false when none is left.
  virtual bool TakeRequest(ReceivedRequest* out) = 0;
  // A reply writer of this kind in `publisher` (a client's reply partition). `on_reader_matched`
  // (optional) is called each time the writer matches a reader, after matches() has it. It
  // runs inside Fast DDS: on a discovery thread, or on the creating thread from within this
  // call (a reader of this process), so it must only signal, never write or take a lock the
  // caller may hold (ClientRoutes wakes its flusher thread).
  virtual StatusOr<std::unique_ptr<ReplyWriter>> CreateReplyWriter(
      eprosima::fastdds::dds::Publisher* publisher, std::function<void()> on_reader_matched) = 0;
};

// The request reader only sees requests addressed to `instance_id` (or to any instance);
// `on_request` is called on the DDS listener thread when requests arrive.
StatusOr<std::unique_ptr<ServerEndpoint>> MakeServerEndpoint(Participant& participant,
                                                             const std::string& kind,
                                                             const std::string& instance_id,
                                                             std::function<void()> on_request);

class ClientEndpoint {
 public:
  virtual ~ClientEndpoint() = default;
  virtual StatusOr<eprosima::fastrtps::rtps::SampleIdentity> SendRequest(
      const idl::RequestHeader& header, const nlohmann::json& request) = 0;
  virtual bool TakeReply(ReceivedReply* out) = 0;
  virtual const MatchTracker& request_matches() const = 0;
  virtual const MatchTracker& reply_matches() const = 0;
};

// The reply reader is created in `reply_subscriber` (the client's reply partition) and also
// filters on header.client_id == `client_id`; `on_reply` runs on the DDS listener thread when
// replies arrive.
StatusOr<std::unique_ptr<ClientEndpoint>> MakeClientEndpoint(
    Participant& participant, const std::string& kind, const std::string& client_id,
    eprosima::fastdds::dds::Subscriber* reply_subscriber, std::function<void()> on_reply);

// The client id rules (common/client_id.h), shared with clients of other DDS vendors.
using client::ClientPartition;
using client::kClientPartitionPrefix;
using client::kMaxClientIdLength;
using client::ValidateClientId;

// Quotes a DDS-SQL string parameter ('...'), rejecting quotes inside.
std::string SqlString(const std::string& value);

}  // namespace rdesign::dds
