// The request/reply endpoints of one request kind, for the service and for a client. Topics:
//   rdesign/<kind>/request   <Kind>Request   client -> service, filtered to the instance
//   rdesign/<kind>/reply     <Kind>Reply     service -> client, filtered to the client
// (weighting, placement and diagnose have typed bodies; any other kind uses GenericRequest /
// GenericReply). Replies carry the request's sample identity as related_sample_identity and
// the client's request id in their header. Above this layer requests and results are JSON.
#pragma once

#include <fastdds/rtps/common/SampleIdentity.h>

#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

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

class ServerEndpoint {
 public:
  virtual ~ServerEndpoint() = default;
  // Takes one request; false when none is left.
  virtual bool TakeRequest(ReceivedRequest* out) = 0;
  // `result` only for an OK header. False if the writer refused.
  virtual bool WriteReply(const idl::ReplyHeader& header, const nlohmann::json* result,
                          const eprosima::fastrtps::rtps::SampleIdentity& related) = 0;
  virtual const MatchTracker& reply_matches() const = 0;
  virtual eprosima::fastdds::dds::DataWriter* reply_writer() = 0;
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

// The reply reader only sees replies whose header.client_id is `client_id`; `on_reply` runs on
// the DDS listener thread when replies arrive.
StatusOr<std::unique_ptr<ClientEndpoint>> MakeClientEndpoint(Participant& participant,
                                                             const std::string& kind,
                                                             const std::string& client_id,
                                                             std::function<void()> on_reply);

// Quotes a DDS-SQL string parameter ('...'), rejecting quotes inside.
std::string SqlString(const std::string& value);

}  // namespace rdesign::dds
