// Malformed samples. fastddsgen 2.3.0's deserialize() lets fastcdr exceptions (e.g.
// BadParamException for a bad encapsulation header) escape; on a keyed topic Fast DDS 2.9
// deserialises on its receive thread to compute the key when the writer sent no key hash, where
// an exception terminates the process. Every topic of the service and of the clients is therefore
// registered with a GuardedType (deserialize() reports failure instead of throwing: Fast DDS
// then drops the sample), and readers take through TakeNextValid.
// Internal header of rdesign::dds.
#pragma once

#include <spdlog/spdlog.h>

#include <exception>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/topic/TopicDescription.hpp>

namespace rdesign::dds {

// A generated PubSubType whose deserialize() returns false on a malformed payload (logged once
// per sample) instead of throwing.
//
// It also announces no XTypes TypeInformation in discovery (matching is by type name, as with
// Fast DDS's own clients): Cyclone DDS 0.10 finds Fast DDS 2.9's PID_TYPE_INFORMATION malformed
// and ignores every endpoint that carries it, so no other-vendor client could match
// (docs/service.md "Other DDS vendors"). The type objects stay registered locally.
template <typename PubSubType>
class GuardedType : public PubSubType {
 public:
  GuardedType() { this->auto_fill_type_information(false); }

  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    try {
      return PubSubType::deserialize(payload, data);
    } catch (const std::exception& error) {
      spdlog::warn("event=malformed_sample type={} action=dropped error=\"{}\"",
                   this->getName(), error.what());
      return false;
    }
  }
};

template <typename PubSubType>
eprosima::fastdds::dds::TypeSupport GuardedTypeSupport() {
  return eprosima::fastdds::dds::TypeSupport(new GuardedType<PubSubType>());
}

// Takes the next sample with valid data from `reader` into `sample`/`info`; false when none is
// left. Samples without data (disposals, unregistrations) are skipped unless `keep_invalid`
// (then returned with info->valid_data false).
template <typename Sample>
bool TakeNextValid(eprosima::fastdds::dds::DataReader* reader, Sample* sample,
                   eprosima::fastdds::dds::SampleInfo* info, bool keep_invalid = false) {
  while (reader->take_next_sample(sample, info) == ReturnCode_t::RETCODE_OK) {
    if (info->valid_data || keep_invalid) return true;
  }
  return false;
}

}  // namespace rdesign::dds
