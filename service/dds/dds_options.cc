#include "dds/dds_options.h"

#include <cctype>
#include <cerrno>
#include <climits>
#include <cstdlib>
#include <string>

namespace rdesign::dds {

DdsOptions DdsOptions::FromEnvironment() {
  DdsOptions options;
  options.profiles_file = RDESIGN_DEFAULT_DDS_PROFILES;
  if (const char* domain = std::getenv("RDESIGN_DOMAIN"); domain != nullptr && *domain != 0) {
    char* end = nullptr;
    errno = 0;
    const long value = std::strtol(domain, &end, 10);
    // Strict: the whole text is the number (strtol alone would skip leading blanks).
    if (std::isspace(static_cast<unsigned char>(*domain)) || *end != 0 || errno == ERANGE ||
        value < INT_MIN || value > INT_MAX) {
      options.invalid_domain_text = domain;
    } else {
      options.domain = static_cast<int>(value);
    }
  }
  if (const char* profile = std::getenv("RDESIGN_DDS_PROFILE"); profile != nullptr && *profile) {
    options.profile = profile;
  }
  if (const char* file = std::getenv("RDESIGN_DDS_PROFILES_FILE"); file != nullptr && *file) {
    options.profiles_file = file;
  }
  return options;
}

Status DdsOptions::Validate() const {
  if (!invalid_domain_text.empty()) {
    return InvalidArgument("--domain", "RDESIGN_DOMAIN must be an integer in [0, " +
                                           std::to_string(kMaxDomain) + "], got '" +
                                           invalid_domain_text + "'");
  }
  if (domain < 0 || domain > kMaxDomain) {
    return InvalidArgument("--domain", "must be in [0, " + std::to_string(kMaxDomain) + "], got " +
                                           std::to_string(domain));
  }
  return Status::Ok();
}

}  // namespace rdesign::dds
