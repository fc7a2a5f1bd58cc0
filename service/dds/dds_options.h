// Where a participant lives: domain, participant profile and the XML file of profiles.
// Flags override the environment, which overrides the defaults, so a deployment (issue 6:
// discovery server, security) only adds a profile and sets RDESIGN_DDS_PROFILE.
#pragma once

#include <string>

namespace rdesign::dds {

struct DdsOptions {
  // DDS domain id. Env RDESIGN_DOMAIN; default 0.
  int domain = 0;
  // Participant profile in `profiles_file`: "rdesign_default" (builtin transports),
  // "rdesign_udp" (UDPv4 over loopback only), "rdesign_shm" (shared memory only).
  // Env RDESIGN_DDS_PROFILE.
  std::string profile = "rdesign_default";
  // The XML profiles. Env RDESIGN_DDS_PROFILES_FILE; default deploy/rdesign-dds-profiles.xml
  // of the source tree this binary was built from.
  std::string profiles_file;

  // Defaults overridden by the environment.
  static DdsOptions FromEnvironment();
};

}  // namespace rdesign::dds
