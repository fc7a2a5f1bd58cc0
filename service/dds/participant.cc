#include "dds/participant.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <filesystem>
#include <set>
#include <sstream>

#include "dds/field_filter.h"
#include "rdesignTypeObject.h"

namespace rdesign::dds {

namespace fdds = eprosima::fastdds::dds;

namespace {

// Whether a shared-memory port's exclusive-lock file is in /dev/shm: held by a live reader, or
// left behind by one that died without closing (Fast DDS 2.9 names it
// "fastrtps_port<port>_el" and removes it on a clean close).
bool PortLockFileExists(std::uint32_t port) {
  std::error_code error;
  return std::filesystem::exists("/dev/shm/fastrtps_port" + std::to_string(port) + "_el", error);
}

// A participant id whose unicast shared-memory ports no process holds or has left behind, or -1
// (Fast DDS then picks one). Why: when a process is SIGKILLed while its receive thread is busy,
// Fast DDS 2.9's port watchdog never marks its ports dead; a new participant that takes the same
// id unlinks and recreates them, and every writer that outlived the dead process keeps pushing
// into the unlinked copy: the restarted rdesignd (or client) never hears from them.
int FreshParticipantId(const fdds::DomainParticipantQos& qos, int domain,
                       const std::set<int>& taken_here) {
  const eprosima::fastrtps::rtps::PortParameters& port = qos.wire_protocol().port;
  constexpr int kMaxParticipantId = 119;  // the 250 ports a domain spans
  for (int id = 0; id <= kMaxParticipantId; ++id) {
    // As PortParameters::getUnicastPort, which exits the process past 65535.
    const std::uint64_t metatraffic = std::uint64_t{port.portBase} +
                                      std::uint64_t{port.domainIDGain} * domain + port.offsetd1 +
                                      std::uint64_t{port.participantIDGain} * id;
    const std::uint64_t user = metatraffic - port.offsetd1 + port.offsetd3;
    if (std::max(metatraffic, user) > 65535) break;
    if (taken_here.count(id) == 0 && !PortLockFileExists(metatraffic) &&
        !PortLockFileExists(user)) {
      return id;
    }
  }
  return -1;
}

// The ids this process's participants hold: Fast DDS refuses a second participant with an id
// used in the same process, and one without shared memory leaves no lock file to see.
struct IdsInUse {
  std::mutex mutex;
  std::set<int> ids;
};
IdsInUse& ParticipantIdsInUse() {
  static IdsInUse* ids = new IdsInUse;  // never destroyed: participants may outlive statics
  return *ids;
}

// A participant from `qos`, or nullptr. Fast DDS 2.9 hands back a participant that failed to
// enable (a duplicate id, for one) instead of nullptr; it is deleted here.
fdds::DomainParticipant* CreateEnabled(int domain, const fdds::DomainParticipantQos& qos,
                                       fdds::DomainParticipantListener* listener) {
  fdds::DomainParticipantFactory* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipant* participant =
      factory->create_participant(domain, qos, listener, fdds::StatusMask::none());
  if (participant != nullptr && !participant->is_enabled()) {
    factory->delete_participant(participant);
    participant = nullptr;
  }
  return participant;
}

}  // namespace

StatusOr<std::unique_ptr<Participant>> Participant::Create(const DdsOptions& options,
                                                           const std::string& name) {
  // Type objects for the DDS-SQL content filters; registering twice is harmless.
  static std::once_flag types_once;
  std::call_once(types_once, [] { ::registerrdesignTypes(); });

  fdds::DomainParticipantFactory* factory = fdds::DomainParticipantFactory::get_instance();
  static std::mutex load_mutex;
  static std::string loaded_file;
  {
    std::lock_guard<std::mutex> lock(load_mutex);
    if (!options.profiles_file.empty() && loaded_file != options.profiles_file) {
      if (factory->load_XML_profiles_file(options.profiles_file) != ReturnCode_t::RETCODE_OK) {
        return Unavailable("cannot load DDS profiles from " + options.profiles_file);
      }
      loaded_file = options.profiles_file;
    }
  }
  // The environment's default profiles file (FASTRTPS_DEFAULT_PROFILES_FILE: the secured set-ups
  // name their profiles there), which create_participant_with_profile would have loaded itself.
  factory->load_profiles();
  fdds::DomainParticipantQos qos;
  if (factory->get_participant_qos_from_profile(options.profile, qos) != ReturnCode_t::RETCODE_OK) {
    return Unavailable("no participant profile \"" + options.profile + "\" in " +
                       options.profiles_file);
  }
  std::unique_ptr<Participant> self(new Participant(options));
  {
    // Choosing and taking the id is one step per process; across processes, a lost race only
    // costs Fast DDS's usual move to the next free port.
    IdsInUse& in_use = ParticipantIdsInUse();
    std::lock_guard<std::mutex> lock(in_use.mutex);
    // Only where discovery is by multicast: initial peers are reached at the ports of the
    // first few participant ids (maxInitialPeersRange, 4), so a chosen id past them could leave
    // two participants that never meet.
    const bool automatic = qos.wire_protocol().participant_id < 0 &&
                           qos.wire_protocol().builtin.initialPeersList.empty();
    if (automatic) {
      qos.wire_protocol().participant_id = FreshParticipantId(qos, options.domain, in_use.ids);
    }
    self->participant_ = CreateEnabled(options.domain, qos, &self->event_logger_);
    if (self->participant_ == nullptr && automatic && qos.wire_protocol().participant_id >= 0) {
      // Refused with the chosen id (held by a participant made elsewhere in this process):
      // Fast DDS's own choice.
      qos.wire_protocol().participant_id = -1;
      self->participant_ = CreateEnabled(options.domain, qos, &self->event_logger_);
    }
    if (self->participant_ != nullptr && automatic && qos.wire_protocol().participant_id >= 0) {
      self->chosen_id_ = qos.wire_protocol().participant_id;
      in_use.ids.insert(self->chosen_id_);
    }
  }
  if (self->participant_ == nullptr) {
    return Unavailable("cannot create a DDS participant with profile \"" + options.profile +
                       "\" on domain " + std::to_string(options.domain) +
                       " (profiles: " + options.profiles_file + ")");
  }
  if (self->participant_->register_content_filter_factory(
          kFieldFilterClass, FieldFilterFactory()) != ReturnCode_t::RETCODE_OK) {
    return Unavailable("cannot register the rdesign content filter");
  }
  self->publisher_ = self->participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  self->subscriber_ = self->participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (self->publisher_ == nullptr || self->subscriber_ == nullptr) {
    return Unavailable("cannot create the DDS publisher/subscriber");
  }
  spdlog::debug("participant name={} domain={} profile={} guid_prefix={}", name, options.domain,
                options.profile, self->GuidPrefixString());
  return self;
}

void ParticipantEventLogger::on_subscriber_discovery(
    fdds::DomainParticipant*, eprosima::fastrtps::rtps::ReaderDiscoveryInfo&& info) {
  if (info.status != eprosima::fastrtps::rtps::ReaderDiscoveryInfo::DISCOVERED_READER) return;
  std::lock_guard<std::mutex> lock(mutex_);
  if (!reader_discovered_) return;
  reader_discovered_(info.info.topicName().to_string(), info.info.m_qos.m_partition.names());
}

#if HAVE_SECURITY
void ParticipantEventLogger::onParticipantAuthentication(
    fdds::DomainParticipant* participant,
    eprosima::fastrtps::rtps::ParticipantAuthenticationInfo&& info) {
  std::ostringstream guid;
  guid << info.guid;
  const std::string local =
      participant != nullptr ? PrefixToString(participant->guid().guidPrefix) : std::string("?");
  if (info.status ==
      eprosima::fastrtps::rtps::ParticipantAuthenticationInfo::UNAUTHORIZED_PARTICIPANT) {
    spdlog::warn("event=participant_auth refused participant guid={} local_guid_prefix={}",
                 guid.str(), local);
  } else {
    spdlog::info("event=participant_auth authorized participant guid={} local_guid_prefix={}",
                 guid.str(), local);
  }
}
#endif

Participant::~Participant() {
  if (participant_ == nullptr) return;
  participant_->delete_contained_entities();
  fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  if (chosen_id_ >= 0) {
    IdsInUse& in_use = ParticipantIdsInUse();
    std::lock_guard<std::mutex> lock(in_use.mutex);
    in_use.ids.erase(chosen_id_);
  }
}

fdds::Topic* Participant::GetTopic(const std::string& topic_name, fdds::TypeSupport type) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (auto it = topics_.find(topic_name); it != topics_.end()) return it->second;
  type.register_type(participant_);
  fdds::Topic* topic =
      participant_->create_topic(topic_name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  if (topic != nullptr) {
    topics_[topic_name] = topic;
  } else {
    spdlog::warn(
        "event=endpoint_refused entity=topic topic={} type={} reason=\"Fast DDS refused "
        "(permissions or type)\"",
        topic_name, type.get_type_name());
  }
  return topic;
}

fdds::ContentFilteredTopic* Participant::CreateFilter(const std::string& name, fdds::Topic* topic,
                                                      const std::string& expression,
                                                      const std::vector<std::string>& parameters) {
  std::lock_guard<std::mutex> lock(mutex_);
  fdds::ContentFilteredTopic* filtered = participant_->create_contentfilteredtopic(
      name, topic, expression, parameters, kFieldFilterClass);
  if (filtered == nullptr) spdlog::error("content filter rejected: {} on {}", expression, name);
  return filtered;
}

fdds::DataWriter* Participant::CreateWriter(fdds::Topic* topic, const std::string& profile,
                                            fdds::DataWriterListener* listener,
                                            fdds::Publisher* publisher) {
  if (topic == nullptr) return nullptr;
  if (publisher == nullptr) publisher = publisher_;
  fdds::DataWriterQos qos;
  if (publisher->get_datawriter_qos_from_profile(profile, qos) != ReturnCode_t::RETCODE_OK) {
    spdlog::error("no data_writer profile \"{}\" in {}", profile, options_.profiles_file);
    return nullptr;
  }
  // No writer-side content filtering: Fast DDS 2.9.1 crashes in
  // ContentFilterInfo::cdr_serialize (ReaderFilterCollection::update_filter_info) when a
  // writer filters for many readers (seen here with ~20 reply readers and 64 kB replies; the
  // same crash is eProsima/Fast-DDS#4878, still open for 2.14). The readers' content filters
  // still apply, on the reader side. docs/service.md says what that costs.
  qos.writer_resource_limits().reader_filters_allocation =
      eprosima::fastrtps::ResourceLimitedContainerConfig(0u, 0u, 0u);
  fdds::DataWriter* writer = publisher->create_datawriter(topic, qos, listener);
  if (writer == nullptr) {
    // With DDS Security this is what a permissions document that does not grant the topic
    // looks like; the caller decides what to do without the writer.
    spdlog::warn(
        "event=endpoint_refused entity=data_writer topic={} profile={} reason=\"Fast DDS "
        "refused (publish permission or QoS)\"",
        topic->get_name(), profile);
  }
  return writer;
}

fdds::DataReader* Participant::CreateReader(fdds::TopicDescription* topic,
                                            const std::string& profile,
                                            fdds::DataReaderListener* listener,
                                            fdds::Subscriber* subscriber) {
  if (topic == nullptr) return nullptr;
  if (subscriber == nullptr) subscriber = subscriber_;
  fdds::DataReader* reader = subscriber->create_datareader_with_profile(topic, profile, listener);
  if (reader == nullptr) {
    spdlog::warn(
        "event=endpoint_refused entity=data_reader topic={} profile={} reason=\"Fast DDS "
        "refused (subscribe permission, profile or QoS)\"",
        topic->get_name(), profile);
  }
  return reader;
}

void Participant::DeleteWriter(fdds::DataWriter* writer) {
  if (writer != nullptr)
    const_cast<fdds::Publisher*>(writer->get_publisher())->delete_datawriter(writer);
}
void Participant::DeleteReader(fdds::DataReader* reader) {
  if (reader != nullptr) {
    const_cast<fdds::Subscriber*>(reader->get_subscriber())->delete_datareader(reader);
  }
}

fdds::Publisher* Participant::CreatePublisher(const std::string& partition) {
  fdds::PublisherQos qos = participant_->get_default_publisher_qos();
  qos.partition().clear();
  qos.partition().push_back(partition.c_str());
  fdds::Publisher* publisher = participant_->create_publisher(qos);
  if (publisher == nullptr) {
    spdlog::warn("event=endpoint_refused entity=publisher partition={}", partition);
  }
  return publisher;
}

fdds::Subscriber* Participant::CreateSubscriber(const std::string& partition) {
  fdds::SubscriberQos qos = participant_->get_default_subscriber_qos();
  qos.partition().clear();
  qos.partition().push_back(partition.c_str());
  fdds::Subscriber* subscriber = participant_->create_subscriber(qos);
  if (subscriber == nullptr) {
    spdlog::warn("event=endpoint_refused entity=subscriber partition={}", partition);
  }
  return subscriber;
}

void Participant::DeletePublisher(fdds::Publisher* publisher) {
  if (publisher != nullptr) participant_->delete_publisher(publisher);
}
void Participant::DeleteSubscriber(fdds::Subscriber* subscriber) {
  if (subscriber != nullptr) participant_->delete_subscriber(subscriber);
}

std::string Participant::GuidPrefixString() const {
  return PrefixToString(participant_->guid().guidPrefix);
}

std::string PrefixToString(const eprosima::fastrtps::rtps::GuidPrefix_t& prefix) {
  std::string text;
  char byte[3];
  for (unsigned i = 0; i < eprosima::fastrtps::rtps::GuidPrefix_t::size; ++i) {
    std::snprintf(byte, sizeof byte, "%02x", prefix.value[i]);
    text += byte;
  }
  return text;
}

bool PrefixFromString(const std::string& text, eprosima::fastrtps::rtps::GuidPrefix_t* prefix) {
  if (text.size() != 2 * eprosima::fastrtps::rtps::GuidPrefix_t::size) return false;
  for (unsigned i = 0; i < eprosima::fastrtps::rtps::GuidPrefix_t::size; ++i) {
    unsigned value = 0;
    if (std::sscanf(text.c_str() + 2 * i, "%2x", &value) != 1) return false;
    prefix->value[i] = static_cast<eprosima::fastrtps::rtps::octet>(value);
  }
  return true;
}

}  // namespace rdesign::dds
