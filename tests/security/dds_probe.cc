// dds_probe: a minimal Fast DDS participant for the security and deployment tests. It publishes
// or subscribes one text topic with a participant profile from XML (e.g. the secured profiles
// that deploy/security/make-pki.sh writes), and logs the DDS Security authentication events, so
// the tests can check the PKI, governance and permissions documents on their own, before and
// beside the real rdesignd.
//
//   dds_probe pub --xml F --profile P --topic T --text S [--count N] [--wait-match-s W]
//   dds_probe sub --xml F --profile P --topic T --expect S [--timeout-s W]
//   (--type-name N registers the type under another name; --raw-hex HEX sends HEX as the whole
//   serialized payload: a malformed sample for the robustness test; --partition P, repeatable,
//   puts the writer or reader in partition P instead of the default one: the security tests
//   use it to try another client's reply partition; --switch-partition P (sub only): once the
//   reader has matched a writer (or after --wait-match-s), move the subscriber to partition P
//   with set_qos, a change Fast DDS 2.9 does not re-check locally against the permissions, and
//   report how many writers the reader matches and how many samples arrive in the next
//   --timeout-s ("dds_probe: after the switch: matched=N data=M"); the test uses it to show the
//   writer side's own check of the reader (check_remote_datareader); --durability
//   volatile|transient_local, default transient_local)
//
// Exit codes: 0 success; 3 no match / expected text not received in time; 4 the writer or reader
// could not be created (permissions refused it); 5 the participant could not be created (bad
// certificate, tampered or unsigned governance/permissions); 2 usage.
#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fastrtps/config.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <cstring>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <iostream>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;

namespace {

// One unbounded string, CDR-encoded: the smallest type that can carry a known plaintext.
struct Text {
  std::string value;
};

// When set (--raw-hex), every sample is these bytes as they are, encapsulation included: the
// robustness test uses it to send a malformed sample under another type's name.
std::vector<unsigned char> g_raw_payload;

class TextType : public fdds::TopicDataType {
 public:
  explicit TextType(const std::string& name) {
    setName(name.c_str());
    m_typeSize = 64 * 1024 + 8;  // the largest text the probe sends, plus encapsulation
    m_isGetKeyDefined = false;
  }
  bool serialize(void* data, rtps::SerializedPayload_t* payload) override {
    const auto* text = static_cast<Text*>(data);
    if (!g_raw_payload.empty()) {
      if (g_raw_payload.size() > payload->max_size) return false;
      std::memcpy(payload->data, g_raw_payload.data(), g_raw_payload.size());
      payload->length = static_cast<uint32_t>(g_raw_payload.size());
      return true;
    }
    eprosima::fastcdr::FastBuffer buffer(reinterpret_cast<char*>(payload->data), payload->max_size);
    eprosima::fastcdr::Cdr cdr(buffer, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN,
                               eprosima::fastcdr::Cdr::DDS_CDR);
    payload->encapsulation =
        cdr.endianness() == eprosima::fastcdr::Cdr::BIG_ENDIANNESS ? CDR_BE : CDR_LE;
    try {
      cdr.serialize_encapsulation();
      cdr << text->value;
    } catch (const std::exception&) {
      return false;
    }
    payload->length = static_cast<uint32_t>(cdr.getSerializedDataLength());
    return true;
  }
  bool deserialize(rtps::SerializedPayload_t* payload, void* data) override {
    auto* text = static_cast<Text*>(data);
    eprosima::fastcdr::FastBuffer buffer(reinterpret_cast<char*>(payload->data), payload->length);
    eprosima::fastcdr::Cdr cdr(buffer, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN,
                               eprosima::fastcdr::Cdr::DDS_CDR);
    try {
      cdr.read_encapsulation();
      cdr >> text->value;
    } catch (const std::exception&) {
      return false;
    }
    return true;
  }
  std::function<uint32_t()> getSerializedSizeProvider(void* data) override {
    const auto* text = static_cast<Text*>(data);
    if (!g_raw_payload.empty()) {
      const auto size = static_cast<uint32_t>(g_raw_payload.size());
      return [size]() { return size; };
    }
    return [text]() { return static_cast<uint32_t>(4 + 4 + text->value.size() + 1 + 3); };
  }
  void* createData() override { return new Text(); }
  void deleteData(void* data) override { delete static_cast<Text*>(data); }
  bool getKey(void*, rtps::InstanceHandle_t*, bool) override { return false; }
};

std::string GuidText(const rtps::GUID_t& guid) {
  std::ostringstream out;
  out << guid;
  return out.str();
}

class Listener : public fdds::DomainParticipantListener {
 public:
#if HAVE_SECURITY
  void onParticipantAuthentication(fdds::DomainParticipant*,
                                   rtps::ParticipantAuthenticationInfo&& info) override {
    if (info.status == rtps::ParticipantAuthenticationInfo::AUTHORIZED_PARTICIPANT) {
      std::cout << "dds_probe: authorized participant " << GuidText(info.guid) << std::endl;
    } else {
      std::cout << "dds_probe: refused participant " << GuidText(info.guid) << std::endl;
    }
  }
#endif
  void on_publication_matched(fdds::DataWriter*, const fdds::PublicationMatchedStatus& s) override {
    std::lock_guard<std::mutex> lock(mutex);
    matched = s.current_count;
    changed.notify_all();
  }
  void on_subscription_matched(fdds::DataReader*,
                               const fdds::SubscriptionMatchedStatus& s) override {
    std::lock_guard<std::mutex> lock(mutex);
    matched = s.current_count;
    std::cout << "dds_probe: reader matches " << s.current_count << " writer(s)" << std::endl;
    changed.notify_all();
  }
  void on_data_available(fdds::DataReader* reader) override {
    {
      std::lock_guard<std::mutex> lock(mutex);
      ++data_notifications;  // also for samples of another type that Text cannot decode
    }
    Text text;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&text, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      std::lock_guard<std::mutex> lock(mutex);
      std::cout << "dds_probe: received \"" << text.value << "\"" << std::endl;
      received.push_back(text.value);
      changed.notify_all();
    }
  }

  std::mutex mutex;
  std::condition_variable changed;
  int matched = 0;
  int data_notifications = 0;
  std::vector<std::string> received;
};

struct Args {
  std::string mode;
  std::vector<std::string> xml_files;
  std::string profile;
  int domain = -1;
  std::string topic = "rdesign_probe/text";
  std::string type_name = "rdesign_probe::Text";
  std::string raw_hex;
  std::vector<std::string> partitions;
  std::string switch_partition;
  std::string durability = "transient_local";
  std::string text = "hello";
  std::string expect;
  int count = 5;
  double wait_match_s = 10;
  double timeout_s = 10;
};

bool ParseArgs(int argc, char** argv, Args* args) {
  if (argc < 2) return false;
  args->mode = argv[1];
  if (args->mode != "pub" && args->mode != "sub") return false;
  for (int i = 2; i < argc; ++i) {
    const std::string flag = argv[i];
    if (i + 1 >= argc) return false;
    const std::string value = argv[++i];
    if (flag == "--xml")
      args->xml_files.push_back(value);
    else if (flag == "--profile")
      args->profile = value;
    else if (flag == "--domain")
      args->domain = std::stoi(value);
    else if (flag == "--topic")
      args->topic = value;
    else if (flag == "--type-name")
      args->type_name = value;
    else if (flag == "--raw-hex")
      args->raw_hex = value;
    else if (flag == "--partition")
      args->partitions.push_back(value);
    else if (flag == "--switch-partition")
      args->switch_partition = value;
    else if (flag == "--durability")
      args->durability = value;
    else if (flag == "--text")
      args->text = value;
    else if (flag == "--expect")
      args->expect = value;
    else if (flag == "--count")
      args->count = std::stoi(value);
    else if (flag == "--wait-match-s")
      args->wait_match_s = std::stod(value);
    else if (flag == "--timeout-s")
      args->timeout_s = std::stod(value);
    else
      return false;
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  if (!ParseArgs(argc, argv, &args)) {
    std::cerr
        << "usage: dds_probe pub|sub [--xml F]... [--profile P] [--domain N] [--topic T] "
           "[--text S] [--expect S] [--count N] [--wait-match-s W] [--timeout-s W] [--type-name N] "
           "[--raw-hex HEX] [--partition P]... [--switch-partition P] [--durability D]\n";
    return 2;
  }
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  for (const auto& file : args.xml_files) {
    if (factory->load_XML_profiles_file(file) != ReturnCode_t::RETCODE_OK) {
      std::cerr << "dds_probe: cannot load XML profiles " << file << "\n";
      return 2;
    }
  }
  Listener listener;
  const int domain = args.domain >= 0 ? args.domain : 0;
  fdds::DomainParticipant* participant = nullptr;
  // Not data_on_readers: it would take precedence over the reader's on_data_available.
  const fdds::StatusMask mask = fdds::StatusMask::all() >> fdds::StatusMask::data_on_readers();
  if (args.profile.empty()) {
    participant =
        factory->create_participant(domain, fdds::PARTICIPANT_QOS_DEFAULT, &listener, mask);
  } else {
    participant = factory->create_participant_with_profile(domain, args.profile, &listener, mask);
  }
  if (participant == nullptr) {
    std::cout << "dds_probe: participant not created (profile \"" << args.profile
              << "\": bad identity, or governance/permissions not valid)" << std::endl;
    return 5;
  }
  for (size_t i = 0; i + 1 < args.raw_hex.size(); i += 2) {
    g_raw_payload.push_back(
        static_cast<unsigned char>(std::stoi(args.raw_hex.substr(i, 2), nullptr, 16)));
  }
  fdds::TypeSupport type(new TextType(args.type_name));
  type.register_type(participant);
  fdds::Topic* topic =
      participant->create_topic(args.topic, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  if (topic == nullptr) {
    std::cout << "dds_probe: topic " << args.topic << " not created" << std::endl;
    factory->delete_participant(participant);
    return 4;
  }
  int exit_code = 0;
  const auto deadline_after = [](double seconds) {
    return std::chrono::steady_clock::now() +
           std::chrono::milliseconds(static_cast<int64_t>(seconds * 1000));
  };
  if (args.mode == "pub") {
    fdds::PublisherQos publisher_qos = participant->get_default_publisher_qos();
    for (const auto& partition : args.partitions) {
      publisher_qos.partition().push_back(partition.c_str());
    }
    fdds::Publisher* publisher = participant->create_publisher(publisher_qos);
    fdds::DataWriterQos qos = fdds::DATAWRITER_QOS_DEFAULT;
    qos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
    qos.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
    qos.history().kind = fdds::KEEP_ALL_HISTORY_QOS;
    fdds::DataWriter* writer =
        publisher ? publisher->create_datawriter(topic, qos, &listener) : nullptr;
    if (writer == nullptr) {
      std::cout << "dds_probe: writer on " << args.topic << " refused" << std::endl;
      exit_code = 4;
    } else {
      std::unique_lock<std::mutex> lock(listener.mutex);
      const bool matched = listener.changed.wait_until(lock, deadline_after(args.wait_match_s),
                                                       [&] { return listener.matched > 0; });
      lock.unlock();
      if (!matched) {
        std::cout << "dds_probe: no reader matched on " << args.topic << std::endl;
        exit_code = 3;
      } else {
        std::cout << "dds_probe: matched a reader on " << args.topic << std::endl;
        for (int i = 0; i < args.count; ++i) {
          Text text{args.text};
          writer->write(&text);
          std::this_thread::sleep_for(std::chrono::milliseconds(100));
        }
        writer->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(5, 0));
      }
    }
  } else {
    fdds::SubscriberQos subscriber_qos = participant->get_default_subscriber_qos();
    for (const auto& partition : args.partitions) {
      subscriber_qos.partition().push_back(partition.c_str());
    }
    fdds::Subscriber* subscriber = participant->create_subscriber(subscriber_qos);
    fdds::DataReaderQos qos = fdds::DATAREADER_QOS_DEFAULT;
    qos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
    // Volatile to match the service's VOLATILE reply writers.
    qos.durability().kind = args.durability == "volatile" ? fdds::VOLATILE_DURABILITY_QOS
                                                          : fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
    qos.history().kind = fdds::KEEP_ALL_HISTORY_QOS;
    fdds::DataReader* reader =
        subscriber ? subscriber->create_datareader(topic, qos, &listener) : nullptr;
    if (reader == nullptr) {
      std::cout << "dds_probe: reader on " << args.topic << " refused" << std::endl;
      exit_code = 4;
    } else if (!args.switch_partition.empty()) {
      std::unique_lock<std::mutex> lock(listener.mutex);
      listener.changed.wait_until(lock, deadline_after(args.wait_match_s),
                                  [&] { return listener.matched > 0; });
      std::cout << "dds_probe: before the switch: matched=" << listener.matched
                << " data=" << listener.data_notifications << std::endl;
      lock.unlock();
      subscriber_qos.partition().clear();
      subscriber_qos.partition().push_back(args.switch_partition.c_str());
      if (subscriber->set_qos(subscriber_qos) != ReturnCode_t::RETCODE_OK) {
        std::cout << "dds_probe: partition switch to " << args.switch_partition << " refused"
                  << std::endl;
        exit_code = 4;
      } else {
        std::cout << "dds_probe: partition switched to " << args.switch_partition << std::endl;
        lock.lock();
        const int data_before = listener.data_notifications;
        // Wait for any sample in the new partition. The reader-side match count alone proves
        // nothing: this side accepts the service's writer (the service may publish there); data
        // flows only if the writer's side accepts this reader too.
        listener.changed.wait_until(lock, deadline_after(args.timeout_s),
                                    [&] { return listener.data_notifications > data_before; });
        std::cout << "dds_probe: after the switch: matched=" << listener.matched
                  << " data=" << listener.data_notifications - data_before << std::endl;
      }
    } else {
      std::unique_lock<std::mutex> lock(listener.mutex);
      const bool got = listener.changed.wait_until(lock, deadline_after(args.timeout_s), [&] {
        for (const auto& r : listener.received) {
          if (args.expect.empty() || r == args.expect) return true;
        }
        return false;
      });
      if (!got) {
        std::cout << "dds_probe: expected text not received on " << args.topic << std::endl;
        exit_code = 3;
      }
    }
  }
  participant->delete_contained_entities();
  factory->delete_participant(participant);
  return exit_code;
}
