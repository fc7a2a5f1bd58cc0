// RAII around one DomainParticipant and everything it creates: topics (one per name, the type
// registered once), content-filtered topics, one publisher and one subscriber, and the
// writers/readers made from the XML endpoint profiles. The destructor deletes them in order.
#pragma once

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/ContentFilteredTopic.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "dds/dds_options.h"
#include "rdesign/core/status.h"

namespace rdesign::dds {

// Participant-level events worth a log line. With DDS Security (Debian's Fast DDS has
// HAVE_SECURITY 1) every remote participant's authentication ends here:
//   warning  "event=participant_auth refused participant guid=<GUID>"
//   info     "event=participant_auth authorized participant guid=<GUID>"
// (tests/security/secure_service_test.sh greps rdesignd's log for the first). Attached with an
// empty status mask, so it never takes data callbacks away from the readers' listeners.
//
// It also reports remote readers as they are discovered (topic, partitions, participant), for
// the service to make a client's reply route before that client's first request.
class ParticipantEventLogger final : public eprosima::fastdds::dds::DomainParticipantListener {
 public:
  using ReaderDiscovered =
      std::function<void(const std::string& topic, const std::vector<std::string>& partitions)>;
  void on_subscriber_discovery(eprosima::fastdds::dds::DomainParticipant* participant,
                               eprosima::fastrtps::rtps::ReaderDiscoveryInfo&& info) override;
  void SetReaderDiscovered(ReaderDiscovered callback) {
    std::lock_guard<std::mutex> lock(mutex_);
    reader_discovered_ = std::move(callback);
  }

#if HAVE_SECURITY
  // Fast DDS 2.9's name (later versions call it on_participant_authentication).
  void onParticipantAuthentication(
      eprosima::fastdds::dds::DomainParticipant* participant,
      eprosima::fastrtps::rtps::ParticipantAuthenticationInfo&& info) override;
#endif

 private:
  std::mutex mutex_;
  ReaderDiscovered reader_discovered_;
};

class Participant {
 public:
  // Loads options.profiles_file, creates the participant from options.profile on
  // options.domain, with a participant id whose shared-memory ports no killed process left
  // behind (unless the profile sets an id or initial peers). UNAVAILABLE with the reason when
  // Fast DDS refuses.
  static StatusOr<std::unique_ptr<Participant>> Create(const DdsOptions& options,
                                                       const std::string& name);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  // The topic `topic_name` of type `type` (registered under its own name on first use).
  eprosima::fastdds::dds::Topic* GetTopic(const std::string& topic_name,
                                          eprosima::fastdds::dds::TypeSupport type);
  // A content filter on `topic` (class RDESIGN_FIELDS, dds/field_filter.h: expression
  // "client_id" or "target_instance", parameters the accepted values); nullptr (logged) if
  // Fast DDS rejects it.
  eprosima::fastdds::dds::ContentFilteredTopic* CreateFilter(
      const std::string& name, eprosima::fastdds::dds::Topic* topic, const std::string& expression,
      const std::vector<std::string>& parameters);
  // A writer/reader from an XML endpoint profile, in `publisher`/`subscriber` (default: the
  // participant's own, in the default partition).
  eprosima::fastdds::dds::DataWriter* CreateWriter(
      eprosima::fastdds::dds::Topic* topic, const std::string& profile,
      eprosima::fastdds::dds::DataWriterListener* listener,
      eprosima::fastdds::dds::Publisher* publisher = nullptr);
  eprosima::fastdds::dds::DataReader* CreateReader(
      eprosima::fastdds::dds::TopicDescription* topic, const std::string& profile,
      eprosima::fastdds::dds::DataReaderListener* listener,
      eprosima::fastdds::dds::Subscriber* subscriber = nullptr);
  // Deletes a writer/reader from whichever publisher/subscriber made it (nullptr: nothing).
  void DeleteWriter(eprosima::fastdds::dds::DataWriter* writer);
  void DeleteReader(eprosima::fastdds::dds::DataReader* reader);
  // A publisher/subscriber in the one partition `partition` (the per-client reply partitions,
  // dds/endpoints.h); nullptr (logged) if Fast DDS refuses. Delete only after its writers or
  // readers.
  eprosima::fastdds::dds::Publisher* CreatePublisher(const std::string& partition);
  eprosima::fastdds::dds::Subscriber* CreateSubscriber(const std::string& partition);
  void DeletePublisher(eprosima::fastdds::dds::Publisher* publisher);
  void DeleteSubscriber(eprosima::fastdds::dds::Subscriber* subscriber);

  eprosima::fastdds::dds::DomainParticipant* get() const { return participant_; }
  // Hex GUID prefix, as announced in ServiceStatus.participant_guid_prefix.
  std::string GuidPrefixString() const;
  const DdsOptions& options() const { return options_; }
  // Called on a Fast DDS thread for every newly discovered remote reader (keep it short; no
  // DDS entity creation in it). Unset it before the callee goes.
  void SetReaderDiscovered(ParticipantEventLogger::ReaderDiscovered callback) {
    event_logger_.SetReaderDiscovered(std::move(callback));
  }

 private:
  explicit Participant(DdsOptions options) : options_(std::move(options)) {}

  DdsOptions options_;
  ParticipantEventLogger event_logger_;  // outlives participant_ (deleted in ~Participant)
  std::mutex mutex_;
  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  std::map<std::string, eprosima::fastdds::dds::Topic*> topics_;
  int chosen_id_ = -1;  // the participant id Create chose (-1: the profile's or Fast DDS's)
};

// Hex text of a GUID prefix, and back (false for malformed text).
std::string PrefixToString(const eprosima::fastrtps::rtps::GuidPrefix_t& prefix);
bool PrefixFromString(const std::string& text, eprosima::fastrtps::rtps::GuidPrefix_t* prefix);

}  // namespace rdesign::dds
