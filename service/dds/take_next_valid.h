// Taking samples safely. fastddsgen 2.3.0's deserialize() lets fastcdr exceptions (e.g.
// BadParamException for a bad encapsulation header) escape through take_next_sample() onto
// the caller's thread (notes/requests-from-issue6.md #9), so every reader of the service and
// of the clients takes through TakeNextValid: a malformed sample is logged and skipped.
// Internal header of rdesign::dds.
#pragma once

#include <spdlog/spdlog.h>

#include <exception>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/topic/TopicDescription.hpp>

namespace rdesign::dds {

// Takes the next sample with valid data from `reader` into `sample`/`info`; false when none is
// left. Malformed samples are dropped (a warning each), at most 16 per call in case Fast DDS
// leaves such a sample in the history; samples without data (disposals, unregistrations) are
// skipped unless `keep_invalid` (then returned with info->valid_data false).
template <typename Sample>
bool TakeNextValid(eprosima::fastdds::dds::DataReader* reader, Sample* sample,
                   eprosima::fastdds::dds::SampleInfo* info, bool keep_invalid = false) {
  constexpr int kMaxMalformedPerCall = 16;
  for (int malformed = 0; malformed < kMaxMalformedPerCall;) {
    ReturnCode_t code = ReturnCode_t::RETCODE_ERROR;
    try {
      code = reader->take_next_sample(sample, info);
    } catch (const std::exception& error) {
      ++malformed;
      spdlog::warn("event=malformed_sample topic={} action=dropped error=\"{}\"",
                   reader->get_topicdescription()->get_name(), error.what());
      continue;
    }
    if (code != ReturnCode_t::RETCODE_OK) return false;
    if (info->valid_data || keep_invalid) return true;
  }
  return false;
}

}  // namespace rdesign::dds
