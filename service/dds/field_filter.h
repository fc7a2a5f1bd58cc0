// A content filter on the leading header fields of rdesign samples, evaluated on the CDR bytes
// without building a DynamicData (the DDS-SQL filter does, which costs milliseconds on a 64 kB
// reply that every client must filter: writer-side filtering is off, see participant.cc).
//
// Filter class "RDESIGN_FIELDS"; the expression names the field, the parameters are the
// accepted values (any one matches):
//   "client_id"        the first string of the sample (RequestHeader/ReplyHeader/Progress/
//                      Cancel all start with it)
//   "target_instance"  the string after (string, uint64): RequestHeader.target_instance and
//                      Cancel.target_instance
#pragma once

#include <fastdds/dds/topic/IContentFilterFactory.hpp>

namespace rdesign::dds {

inline constexpr const char* kFieldFilterClass = "RDESIGN_FIELDS";

// The factory to register with DomainParticipant::register_content_filter_factory (stateless,
// shared by all participants).
eprosima::fastdds::dds::IContentFilterFactory* FieldFilterFactory();

}  // namespace rdesign::dds
