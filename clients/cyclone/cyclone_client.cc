#include "cyclone_client.h"

#include <cmath>
#include <cstddef>
#include <cstring>
#include <map>
#include <random>
#include <thread>
#include <vector>

#include "common/client_id.h"

namespace rdesign::cyclone {

// Where each kind's samples keep their parts. Every request is {header, [body], envelope} and
// every reply {header, [result], envelope}, the header first (offset 0).
struct Wire {
  const dds_topic_descriptor_t* request;
  std::size_t request_envelope;
  const dds_topic_descriptor_t* reply;
  const char* reply_body;  // the typed result member (nullptr: envelope only)
  std::size_t reply_envelope;
};
namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

#define RDESIGN_TYPED_WIRE(Request, Reply)                                             \
  Wire {                                                                               \
    &rdesign_idl_##Request##_desc, offsetof(rdesign_idl_##Request, envelope),          \
        &rdesign_idl_##Reply##_desc, "result", offsetof(rdesign_idl_##Reply, envelope) \
  }

Wire WireFor(const std::string& kind) {
  if (kind == "placement") return RDESIGN_TYPED_WIRE(PlacementRequest, PlacementReply);
  if (kind == "weighting") return RDESIGN_TYPED_WIRE(WeightingRequest, WeightingReply);
  if (kind == "diagnose") return RDESIGN_TYPED_WIRE(DiagnoseRequest, DiagnoseReply);
  return Wire{&rdesign_idl_GenericRequest_desc, offsetof(rdesign_idl_GenericRequest, envelope),
              &rdesign_idl_GenericReply_desc, nullptr,
              offsetof(rdesign_idl_GenericReply, envelope)};
}

Qos ReliableVolatile(int depth) {
  Qos qos(dds_create_qos());
  dds_qset_reliability(qos.get(), DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_durability(qos.get(), DDS_DURABILITY_VOLATILE);
  dds_qset_history(qos.get(), DDS_HISTORY_KEEP_LAST, depth);
  // Fast DDS 2.9 reads and writes XCDR1 (plain CDR) only: stated, not left to Cyclone.
  const dds_data_representation_id_t xcdr1 = DDS_DATA_REPRESENTATION_XCDR1;
  dds_qset_data_representation(qos.get(), 1, &xcdr1);
  return qos;
}

std::string HexPrefix(const dds_guid_t& guid) {
  static const char* digits = "0123456789abcdef";
  std::string text;
  for (int i = 0; i < 12; ++i) {
    text += digits[guid.v[i] >> 4];
    text += digits[guid.v[i] & 15];
  }
  return text;
}

Clock::duration Seconds(double seconds) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
}

// A request sample of `wire`'s type: the header filled, the typed body zero (its strings NULL,
// which Cyclone writes as ""), the envelope holding the whole request (typed_json.h).
class RequestSample {
 public:
  RequestSample(const Wire& wire, std::string client_id, std::uint64_t request_id,
                std::string target, std::string kind, const json& request)
      : client_id_(std::move(client_id)),
        target_(std::move(target)),
        kind_(std::move(kind)),
        envelope_(request),
        bytes_(wire.request->m_size, 0) {
    auto* header = reinterpret_cast<rdesign_idl_RequestHeader*>(bytes_.data());
    header->client_id = client_id_.data();
    header->request_id = request_id;
    header->target_instance = target_.data();
    header->kind = kind_.data();
    header->deadline_ms = 0;
    std::memcpy(bytes_.data() + wire.request_envelope, &envelope_.envelope(),
                sizeof(rdesign_idl_Envelope));
  }
  // Writes the next attempt (1, 2, ...).
  dds_return_t Write(dds_entity_t writer) {
    header()->attempt = ++attempt_;
    return dds_write(writer, bytes_.data());
  }
  std::uint32_t attempt() const { return attempt_; }
  std::uint64_t request_id() const {
    return reinterpret_cast<const rdesign_idl_RequestHeader*>(bytes_.data())->request_id;
  }

 private:
  rdesign_idl_RequestHeader* header() {
    return reinterpret_cast<rdesign_idl_RequestHeader*>(bytes_.data());
  }
  std::string client_id_, target_, kind_;  // the header points into these
  EnvelopeForDocument envelope_;
  std::vector<unsigned char> bytes_;
  std::uint32_t attempt_ = 0;
};

}  // namespace

// One kind's topics, request writer and reply reader.
struct Client::KindEndpoints {
  Entity request_topic, reply_topic, writer, reader;
  std::unique_ptr<TypeLibrary> reply_types;
};

CallOutcome Client::DecodeReply(const KindEndpoints& endpoints, const Wire& wire,
                                const void* sample) {
  CallOutcome out;
  const auto* reply = static_cast<const rdesign_idl_ReplyHeader*>(sample);
  const auto code = static_cast<StatusCode>(reply->status);
  out.instance = reply->instance_id != nullptr ? reply->instance_id : "";
  out.status = Status(code, reply->message != nullptr ? reply->message : "",
                      reply->field_path != nullptr ? reply->field_path : "");
  if (code != StatusCode::kOk) return out;
  StatusOr<json> body = json::object();
  if (wire.reply_body != nullptr) {
    const TypeLayout::Member* member = endpoints.reply_types->RootMember(wire.reply_body);
    body = DecodeSample(*member->type, static_cast<const char*>(sample) + member->offset);
  }
  const auto* envelope = reinterpret_cast<const rdesign_idl_Envelope*>(
      static_cast<const char*>(sample) + wire.reply_envelope);
  StatusOr<json> result = body.ok() ? ApplyEnvelope(std::move(*body), *envelope) : body.status();
  if (result.ok()) {
    out.result = std::move(*result);
  } else {
    out.status = result.status().WithContext("undecodable reply");
  }
  return out;
}

StatusOr<std::unique_ptr<Client>> Client::Create(ClientOptions options) {
  if (options.domain < 0 || options.domain > 232) {
    return InvalidArgument(
        "--domain", "must be an integer in [0, 232] (got " + std::to_string(options.domain) + ")");
  }
  if (!(options.timeout_s > 0) || !std::isfinite(options.timeout_s)) {
    return InvalidArgument("--timeout", "must be a finite number > 0");
  }
  if (!(options.resend_interval_s > 0) || !std::isfinite(options.resend_interval_s)) {
    return InvalidArgument("--resend-interval", "must be a finite number > 0");
  }
  if (options.client_id.empty()) options.client_id = client::DefaultClientId();
  if (Status valid = client::ValidateClientId(options.client_id); !valid.ok()) {
    return InvalidArgument("--client-id", valid.message());
  }
  std::unique_ptr<Client> self(new Client(options));
  self->participant_ = Entity(dds_create_participant(options.domain, nullptr, nullptr));
  if (self->participant_.get() < 0) {
    return Unavailable(std::string("Cyclone DDS refused the participant: ") +
                       dds_strretcode(self->participant_.get()) + " (check CYCLONEDDS_URI)");
  }
  const dds_entity_t participant = self->participant_.get();
  self->status_topic_ = Entity(dds_create_topic(participant, &rdesign_idl_ServiceStatus_desc,
                                                "rdesign/status", nullptr, nullptr));
  Qos status_qos = ReliableVolatile(1);
  dds_qset_durability(status_qos.get(), DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_liveliness(status_qos.get(), DDS_LIVELINESS_MANUAL_BY_TOPIC, DDS_SECS(2));
  self->status_reader_ =
      Entity(dds_create_reader(participant, self->status_topic_.get(), status_qos.get(), nullptr));
  // Replies (and progress) reach only readers of this client's own partition.
  Qos partition(dds_create_qos());
  const std::string reply_partition = client::ClientPartition(options.client_id);
  const char* partitions[] = {reply_partition.c_str()};
  dds_qset_partition(partition.get(), 1, partitions);
  self->reply_subscriber_ = Entity(dds_create_subscriber(participant, partition.get(), nullptr));
  if (self->status_topic_.get() < 0 || self->status_reader_.get() < 0 ||
      self->reply_subscriber_.get() < 0) {
    return Unavailable("Cyclone DDS refused the status reader or the reply subscriber");
  }
  std::random_device random;
  // A random start, as the Fast DDS client does: a restarted client reusing its id never
  // collides with replies the service still remembers.
  self->next_request_id_ = (static_cast<std::uint64_t>(random()) << 20) + 1;
  return self;
}

StatusOr<Client::Instance> Client::WaitForInstance(const std::string& kind,
                                                   Clock::time_point until) {
  struct Seen {
    Instance instance;
    double load = 0;
    Clock::time_point at;
  };
  std::map<std::string, Seen> live;
  while (true) {
    void* samples[16] = {nullptr};
    dds_sample_info_t infos[16];
    const int count = dds_take(status_reader_.get(), samples, infos, 16, 16);
    for (int i = 0; i < count; ++i) {
      const auto* status = static_cast<const rdesign_idl_ServiceStatus*>(samples[i]);
      if (!infos[i].valid_data) continue;
      const std::string id = status->instance_id;
      bool serves = false;
      for (std::uint32_t k = 0; k < status->kinds._length; ++k) {
        serves = serves || kind == status->kinds._buffer[k];
      }
      if (!serves || !status->accepting ||
          (!options_.instance.empty() && id != options_.instance)) {
        live.erase(id);
        continue;
      }
      live[id] = Seen{{id, status->participant_guid_prefix},
                      (status->queue_depth + status->in_flight) /
                          static_cast<double>(std::max<std::uint32_t>(1, status->workers)),
                      Clock::now()};
    }
    if (count > 0) dds_return_loan(status_reader_.get(), samples, count);
    const Seen* best = nullptr;
    for (const auto& [id, seen] : live) {
      // Written every status period; older than the 2 s liveliness lease means gone.
      if (Clock::now() - seen.at > std::chrono::milliseconds(2500)) continue;
      if (best == nullptr || seen.load < best->load) best = &seen;
    }
    if (best != nullptr) return best->instance;
    if (Clock::now() >= until) {
      return Unavailable("no live rdesignd instance serves \"" + kind + "\" on domain " +
                         std::to_string(options_.domain) +
                         (options_.instance.empty() ? "" : " with id " + options_.instance) +
                         " (is CYCLONEDDS_URI set to reach it?)");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

bool Client::MatchedParticipant(dds_entity_t entity, Peers peers,
                                const std::string& guid_prefix) const {
  dds_instance_handle_t handles[64];
  const dds_return_t count = peers == Peers::kReaders
                                 ? dds_get_matched_subscriptions(entity, handles, 64)
                                 : dds_get_matched_publications(entity, handles, 64);
  bool matched = false;
  for (dds_return_t i = 0; i < count && i < 64 && !matched; ++i) {
    dds_builtintopic_endpoint_t* peer = peers == Peers::kReaders
                                            ? dds_get_matched_subscription_data(entity, handles[i])
                                            : dds_get_matched_publication_data(entity, handles[i]);
    if (peer == nullptr) continue;
    matched = HexPrefix(peer->participant_key) == guid_prefix;
    dds_builtintopic_free_endpoint(peer);
  }
  return matched;
}

bool Client::WaitForMatch(dds_entity_t entity, Peers peers, const std::string& guid_prefix,
                          Clock::time_point until) const {
  while (!MatchedParticipant(entity, peers, guid_prefix)) {
    if (Clock::now() >= until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return true;
}

CallOutcome Client::Call(const std::string& kind, const json& request) {
  CallOutcome out;
  const Clock::time_point until = Clock::now() + Seconds(options_.timeout_s);
  const Wire wire = WireFor(kind);
  const dds_entity_t participant = participant_.get();
  KindEndpoints endpoints;
  const std::string request_topic = "rdesign/" + kind + "/request";
  const std::string reply_topic = "rdesign/" + kind + "/reply";
  endpoints.request_topic =
      Entity(dds_create_topic(participant, wire.request, request_topic.c_str(), nullptr, nullptr));
  endpoints.reply_topic =
      Entity(dds_create_topic(participant, wire.reply, reply_topic.c_str(), nullptr, nullptr));
  Qos request_qos = ReliableVolatile(256);
  endpoints.writer = Entity(
      dds_create_writer(participant, endpoints.request_topic.get(), request_qos.get(), nullptr));
  endpoints.reader = Entity(dds_create_reader(reply_subscriber_.get(), endpoints.reply_topic.get(),
                                              request_qos.get(), nullptr));
  if (endpoints.writer.get() < 0 || endpoints.reader.get() < 0) {
    out.status = Unavailable("Cyclone DDS refused the " + kind + " request writer or reply reader");
    return out;
  }
  if (wire.reply_body != nullptr) {
    auto types = TypeLibrary::ForTopic(endpoints.reply_topic.get(), *wire.reply);
    if (!types.ok()) {
      out.status = types.status();
      return out;
    }
    endpoints.reply_types = std::move(*types);
  }

  auto instance = WaitForInstance(kind, until);
  if (!instance.ok()) {
    out.status = instance.status();
    return out;
  }
  out.instance = instance->id;
  // Sent only once the instance's request reader has matched: a volatile request written
  // before that would be lost.
  if (!WaitForMatch(endpoints.writer.get(), Peers::kReaders, instance->guid_prefix, until)) {
    out.status = Unavailable("instance " + instance->id +
                             " is alive but its request reader never matched this client");
    return out;
  }

  RequestSample sample(wire, options_.client_id, next_request_id_++, instance->id, kind, request);
  // Cyclone's volatile reader drops what a writer wrote before the reader matched it, though
  // Fast DDS may have matched the reader already and taken the reply for delivered; and the
  // instance may make its reply writer for this client only when the request arrives. So when
  // the reply writer was not matched at the send, the request goes again once it is (the
  // service answers a retry from its result cache), and again every resend_interval_s.
  bool reply_writer_matched = false;
  Clock::time_point sent_at;
  while (Clock::now() < until) {
    const bool newly_matched =
        !reply_writer_matched &&
        MatchedParticipant(endpoints.reader.get(), Peers::kWriters, instance->guid_prefix);
    if (sample.attempt() == 0 || newly_matched ||
        Clock::now() - sent_at >= Seconds(options_.resend_interval_s)) {
      reply_writer_matched = reply_writer_matched || newly_matched;
      if (dds_return_t rc = sample.Write(endpoints.writer.get()); rc < 0) {
        out.status =
            Unavailable(std::string("Cyclone DDS refused the request: ") + dds_strretcode(rc));
        return out;
      }
      sent_at = Clock::now();
    }
    if (TakeReply(endpoints, wire, sample.request_id(), &out)) return out;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  out.status = DeadlineExceeded("no reply from " + instance->id + " within " +
                                std::to_string(options_.timeout_s) + " s (the request was sent " +
                                std::to_string(sample.attempt()) + " times)");
  return out;
}

bool Client::TakeReply(const KindEndpoints& endpoints, const Wire& wire, std::uint64_t request_id,
                       CallOutcome* out) const {
  void* samples[1] = {nullptr};
  dds_sample_info_t info;
  while (dds_take(endpoints.reader.get(), samples, &info, 1, 1) > 0) {
    const auto* reply = static_cast<const rdesign_idl_ReplyHeader*>(samples[0]);
    // A reply to an earlier send of this id is the same answer; anything else is not ours.
    const bool ours = info.valid_data && reply->client_id != nullptr &&
                      options_.client_id == reply->client_id && reply->request_id == request_id;
    if (ours) *out = DecodeReply(endpoints, wire, samples[0]);
    dds_return_loan(endpoints.reader.get(), samples, 1);
    if (ours) return true;
  }
  return false;
}

}  // namespace rdesign::cyclone
