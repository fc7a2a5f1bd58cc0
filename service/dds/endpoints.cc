#include "dds/endpoints.h"

#include <fastdds/rtps/common/WriteParams.h>
#include <spdlog/spdlog.h>

#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include "codec/codec.h"
#include "dds/take_next_valid.h"
#include "rdesignPubSubTypes.h"

namespace rdesign::dds {
namespace {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::rtps::SampleIdentity;
using eprosima::fastrtps::rtps::WriteParams;

// Per-kind wire types and where the JSON body goes in them.
// A kind whose request carries a typed `body` and whose reply a typed `result`.
template <typename RequestT, typename RequestTypeT, typename ReplyT, typename ReplyTypeT>
struct TypedBodyWire {
  using Request = RequestT;
  using RequestType = RequestTypeT;
  using Reply = ReplyT;
  using ReplyType = ReplyTypeT;
  static void Put(const nlohmann::json& j, Request& r) {
    idl_codec::Encode(j, r.body(), r.envelope());
  }
  static StatusOr<nlohmann::json> Get(const Request& r) {
    return idl_codec::Decode(r.body(), r.envelope());
  }
  static void Put(const nlohmann::json& j, Reply& r) {
    idl_codec::Encode(j, r.result(), r.envelope());
  }
  static StatusOr<nlohmann::json> Get(const Reply& r) {
    return idl_codec::Decode(r.result(), r.envelope());
  }
};
using WeightingWire = TypedBodyWire<idl::WeightingRequest, idl::WeightingRequestPubSubType,
                                    idl::WeightingReply, idl::WeightingReplyPubSubType>;
using PlacementWire = TypedBodyWire<idl::PlacementRequest, idl::PlacementRequestPubSubType,
                                    idl::PlacementReply, idl::PlacementReplyPubSubType>;
using DiagnoseWire = TypedBodyWire<idl::DiagnoseRequest, idl::DiagnoseRequestPubSubType,
                                   idl::DiagnoseReply, idl::DiagnoseReplyPubSubType>;
struct GenericWire {
  using Request = idl::GenericRequest;
  using RequestType = idl::GenericRequestPubSubType;
  using Reply = idl::GenericReply;
  using ReplyType = idl::GenericReplyPubSubType;
  template <typename Sample>
  static void Put(const nlohmann::json& j, Sample& r) {
    idl_codec::NoBody none;
    idl_codec::Encode(j, none, r.envelope());
  }
  template <typename Sample>
  static StatusOr<nlohmann::json> Get(const Sample& r) {
    return idl_codec::Decode(idl_codec::NoBody{}, r.envelope());
  }
};

// A WriterMatchListener that also calls `on_reader_matched` after each new match.
class ReplyWriterListener final : public WriterMatchListener {
 public:
  void on_publication_matched(fdds::DataWriter* writer,
                              const fdds::PublicationMatchedStatus& info) override {
    WriterMatchListener::on_publication_matched(writer, info);  // matches() first
    if (info.current_count_change > 0 && on_reader_matched) on_reader_matched();
  }
  std::function<void()> on_reader_matched;  // set before the writer is created
};

// One client's reply writer of one kind, in that client's reply partition.
template <typename Wire>
class TypedReplyWriter final : public ReplyWriter {
 public:
  explicit TypedReplyWriter(Participant& participant) : participant_(participant) {}
  ~TypedReplyWriter() override { participant_.DeleteWriter(writer_); }

  Status Init(fdds::Topic* reply_topic, fdds::Publisher* publisher,
              std::function<void()> on_reader_matched) {
    listener_.on_reader_matched = std::move(on_reader_matched);
    writer_ = participant_.CreateWriter(reply_topic, "rdesign_reply_writer", &listener_, publisher);
    if (writer_ == nullptr) {
      return Unavailable("cannot create the reply writer on " + reply_topic->get_name());
    }
    return Status::Ok();
  }

  bool WriteReply(const idl::ReplyHeader& header, const nlohmann::json* result,
                  const SampleIdentity& related) override {
    typename Wire::Reply reply;
    reply.header(header);
    if (result != nullptr) Wire::Put(*result, reply);
    WriteParams params;
    params.related_sample_identity(related);
    return writer_->write(&reply, params);
  }
  const MatchTracker& matches() const override { return listener_.tracker; }
  fdds::DataWriter* writer() override { return writer_; }

 private:
  Participant& participant_;
  fdds::DataWriter* writer_ = nullptr;
  ReplyWriterListener listener_;
};

template <typename Wire>
class TypedServerEndpoint final : public ServerEndpoint {
 public:
  explicit TypedServerEndpoint(Participant& participant) : participant_(participant) {}
  ~TypedServerEndpoint() override {
    participant_.DeleteReader(reader_);
    if (filter_ != nullptr) participant_.get()->delete_contentfilteredtopic(filter_);
  }

  Status Init(const std::string& kind, const std::string& instance_id,
              std::function<void()> on_request) {
    fdds::Topic* request_topic = participant_.GetTopic(
        RequestTopicName(kind), GuardedTypeSupport<typename Wire::RequestType>());
    reply_topic_ = participant_.GetTopic(ReplyTopicName(kind),
                                         GuardedTypeSupport<typename Wire::ReplyType>());
    if (request_topic == nullptr || reply_topic_ == nullptr) {
      return Unavailable("cannot create the " + kind + " topics");
    }
    // Only requests addressed to this instance, or to any: several instances never compute
    // the same addressed request (issue 6).
    filter_ =
        participant_.CreateFilter(RequestTopicName(kind) + "/for/" + instance_id, request_topic,
                                  "target_instance", {SqlString(instance_id), SqlString("")});
    if (filter_ == nullptr) return Unavailable("cannot create the " + kind + " request filter");
    request_listener_.on_data = [on_request = std::move(on_request)](auto*) { on_request(); };
    reader_ = participant_.CreateReader(filter_, "rdesign_request_reader", &request_listener_);
    if (reader_ == nullptr) return Unavailable("cannot create the " + kind + " request reader");
    return Status::Ok();
  }

  bool TakeRequest(ReceivedRequest* out) override {
    typename Wire::Request sample;
    fdds::SampleInfo info;
    if (!TakeNextValid(reader_, &sample, &info)) return false;
    out->header = sample.header();
    out->identity = info.sample_identity;
    out->document = Wire::Get(sample);
    return true;
  }

  StatusOr<std::unique_ptr<ReplyWriter>> CreateReplyWriter(
      fdds::Publisher* publisher, std::function<void()> on_reader_matched) override {
    auto writer = std::make_unique<TypedReplyWriter<Wire>>(participant_);
    RDESIGN_RETURN_IF_ERROR(writer->Init(reply_topic_, publisher, std::move(on_reader_matched)));
    return std::unique_ptr<ReplyWriter>(std::move(writer));
  }

 private:
  Participant& participant_;
  fdds::ContentFilteredTopic* filter_ = nullptr;
  fdds::Topic* reply_topic_ = nullptr;
  fdds::DataReader* reader_ = nullptr;
  ReaderMatchListener request_listener_;
};

template <typename Wire>
class TypedClientEndpoint final : public ClientEndpoint {
 public:
  explicit TypedClientEndpoint(Participant& participant) : participant_(participant) {}
  ~TypedClientEndpoint() override {
    participant_.DeleteReader(reader_);
    participant_.DeleteWriter(writer_);
    if (filter_ != nullptr) participant_.get()->delete_contentfilteredtopic(filter_);
  }

  Status Init(const std::string& kind, const std::string& client_id,
              fdds::Subscriber* reply_subscriber, std::function<void()> on_reply) {
    fdds::Topic* request_topic = participant_.GetTopic(
        RequestTopicName(kind), GuardedTypeSupport<typename Wire::RequestType>());
    fdds::Topic* reply_topic = participant_.GetTopic(
        ReplyTopicName(kind), GuardedTypeSupport<typename Wire::ReplyType>());
    if (request_topic == nullptr || reply_topic == nullptr) {
      return Unavailable("cannot create the " + kind + " topics");
    }
    // The reply partition already keeps other clients' replies off this reader (and off the
    // wire to it); the client_id filter (evaluated here, dds/field_filter.h) stays as a cheap
    // second check against a writer in the wrong partition.
    filter_ = participant_.CreateFilter(ReplyTopicName(kind) + "/for/" + client_id, reply_topic,
                                        "client_id", {SqlString(client_id)});
    if (filter_ == nullptr) return Unavailable("cannot create the " + kind + " reply filter");
    reply_listener_.on_data = [on_reply = std::move(on_reply)](auto*) { on_reply(); };
    writer_ =
        participant_.CreateWriter(request_topic, "rdesign_request_writer", &request_listener_);
    reader_ = participant_.CreateReader(filter_, "rdesign_reply_reader", &reply_listener_,
                                        reply_subscriber);
    if (reader_ == nullptr || writer_ == nullptr) {
      return Unavailable("cannot create the " + kind + " request writer / reply reader");
    }
    return Status::Ok();
  }

  StatusOr<SampleIdentity> SendRequest(const idl::RequestHeader& header,
                                       const nlohmann::json& request) override {
    typename Wire::Request sample;
    sample.header(header);
    Wire::Put(request, sample);
    WriteParams params;
    if (!writer_->write(&sample, params)) {
      return Unavailable("the request writer refused the request (history full?)");
    }
    return params.sample_identity();
  }

  bool TakeReply(ReceivedReply* out) override {
    typename Wire::Reply sample;
    fdds::SampleInfo info;
    if (!TakeNextValid(reader_, &sample, &info)) return false;
    out->header = sample.header();
    out->related = info.related_sample_identity;
    if (sample.header().status() == idl::STATUS_OK) {
      out->result = Wire::Get(sample);
    } else {
      out->result = Status(StatusCode::kInternal, "error reply");
    }
    return true;
  }

  const MatchTracker& request_matches() const override { return request_listener_.tracker; }
  const MatchTracker& reply_matches() const override { return reply_listener_.tracker; }

 private:
  Participant& participant_;
  fdds::ContentFilteredTopic* filter_ = nullptr;
  fdds::DataWriter* writer_ = nullptr;
  fdds::DataReader* reader_ = nullptr;
  WriterMatchListener request_listener_;
  ReaderMatchListener reply_listener_;
};

template <template <typename> class Endpoint, typename Base, typename... Args>
StatusOr<std::unique_ptr<Base>> Make(Participant& participant, const std::string& kind,
                                     Args&&... args) {
  auto build = [&](auto wire) -> StatusOr<std::unique_ptr<Base>> {
    using Wire = decltype(wire);
    auto endpoint = std::make_unique<Endpoint<Wire>>(participant);
    RDESIGN_RETURN_IF_ERROR(endpoint->Init(kind, std::forward<Args>(args)...));
    return std::unique_ptr<Base>(std::move(endpoint));
  };
  if (kind == "weighting") return build(WeightingWire{});
  if (kind == "placement") return build(PlacementWire{});
  if (kind == "diagnose") return build(DiagnoseWire{});
  return build(GenericWire{});
}

}  // namespace

std::string RequestTopicName(const std::string& kind) { return "rdesign/" + kind + "/request"; }
std::string ReplyTopicName(const std::string& kind) { return "rdesign/" + kind + "/reply"; }

std::string SqlString(const std::string& value) {
  std::string quoted = "'";
  for (char c : value) {
    if (c != '\'') quoted += c;
  }
  return quoted + "'";
}

StatusOr<std::unique_ptr<ServerEndpoint>> MakeServerEndpoint(Participant& participant,
                                                             const std::string& kind,
                                                             const std::string& instance_id,
                                                             std::function<void()> on_request) {
  return Make<TypedServerEndpoint, ServerEndpoint>(participant, kind, instance_id,
                                                   std::move(on_request));
}

StatusOr<std::unique_ptr<ClientEndpoint>> MakeClientEndpoint(Participant& participant,
                                                             const std::string& kind,
                                                             const std::string& client_id,
                                                             fdds::Subscriber* reply_subscriber,
                                                             std::function<void()> on_reply) {
  return Make<TypedClientEndpoint, ClientEndpoint>(participant, kind, client_id, reply_subscriber,
                                                   std::move(on_reply));
}

}  // namespace rdesign::dds
