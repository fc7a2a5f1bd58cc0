#include "dds/dds_options.h"

#include <cstdlib>

namespace rdesign::dds {

DdsOptions DdsOptions::FromEnvironment() {
  DdsOptions options;
  options.profiles_file = RDESIGN_DEFAULT_DDS_PROFILES;
  if (const char* domain = std::getenv("RDESIGN_DOMAIN"); domain != nullptr && *domain != 0) {
    options.domain = std::atoi(domain);
  }
  if (const char* profile = std::getenv("RDESIGN_DDS_PROFILE"); profile != nullptr && *profile) {
    options.profile = profile;
  }
  if (const char* file = std::getenv("RDESIGN_DDS_PROFILES_FILE"); file != nullptr && *file) {
    options.profiles_file = file;
  }
  return options;
}

}  // namespace rdesign::dds
