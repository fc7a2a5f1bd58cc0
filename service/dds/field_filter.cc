#include "dds/field_filter.h"

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fastcdr/exceptions/Exception.h>

#include <fastdds/dds/topic/IContentFilter.hpp>
#include <string>
#include <vector>

namespace rdesign::dds {
namespace {

namespace fdds = eprosima::fastdds::dds;

class FieldFilter final : public fdds::IContentFilter {
 public:
  FieldFilter(bool target_instance, std::vector<std::string> accepted)
      : target_instance_(target_instance), accepted_(std::move(accepted)) {}

  bool evaluate(const SerializedPayload& payload, const FilterSampleInfo&,
                const GUID_t&) const override {
    try {
      eprosima::fastcdr::FastBuffer buffer(reinterpret_cast<char*>(payload.data), payload.length);
      eprosima::fastcdr::Cdr cdr(buffer, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN,
                                 eprosima::fastcdr::Cdr::DDS_CDR);
      cdr.read_encapsulation();
      std::string value;
      cdr >> value;
      if (target_instance_) {
        std::uint64_t request_id = 0;
        cdr >> request_id;
        cdr >> value;
      }
      for (const auto& accepted : accepted_) {
        if (value == accepted) return true;
      }
      return false;
    } catch (const eprosima::fastcdr::exception::Exception&) {
      return false;  // not an rdesign sample: nobody's
    }
  }

 private:
  bool target_instance_;
  std::vector<std::string> accepted_;
};

// DDS-SQL style quoted parameters ('value') are accepted too, so callers can share SqlString.
std::string Unquote(const char* parameter) {
  std::string value = parameter != nullptr ? parameter : "";
  if (value.size() >= 2 && value.front() == '\'' && value.back() == '\'') {
    value = value.substr(1, value.size() - 2);
  }
  return value;
}

class FieldFilterFactoryImpl final : public fdds::IContentFilterFactory {
 public:
  ReturnCode_t create_content_filter(const char*, const char*, const fdds::TopicDataType*,
                                     const char* filter_expression,
                                     const ParameterSeq& filter_parameters,
                                     fdds::IContentFilter*& filter_instance) override {
    if (filter_expression == nullptr) {
      // Parameters changed on an existing filter: not used by rdesign.
      return ReturnCode_t::RETCODE_UNSUPPORTED;
    }
    const std::string expression = filter_expression;
    if (expression != "client_id" && expression != "target_instance") {
      return ReturnCode_t::RETCODE_BAD_PARAMETER;
    }
    std::vector<std::string> accepted;
    for (fdds::LoanableCollection::size_type i = 0; i < filter_parameters.length(); ++i) {
      accepted.push_back(Unquote(filter_parameters[i]));
    }
    delete static_cast<FieldFilter*>(filter_instance);  // a previous instance, if any
    filter_instance = new FieldFilter(expression == "target_instance", std::move(accepted));
    return ReturnCode_t::RETCODE_OK;
  }

  ReturnCode_t delete_content_filter(const char*, fdds::IContentFilter* filter_instance) override {
    delete static_cast<FieldFilter*>(filter_instance);
    return ReturnCode_t::RETCODE_OK;
  }
};

}  // namespace

fdds::IContentFilterFactory* FieldFilterFactory() {
  static FieldFilterFactoryImpl factory;
  return &factory;
}

}  // namespace rdesign::dds
