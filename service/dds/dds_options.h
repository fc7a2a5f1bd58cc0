// Where a participant lives: domain, participant profile and the XML file of profiles.
// Flags override the environment, which overrides the defaults, so a deployment (issue 6:
// discovery server, security) only adds a profile and sets RDESIGN_DDS_PROFILE.
#pragma once

#include <string>

#include "rdesign/core/status.h"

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
  // The text of RDESIGN_DOMAIN when it is not an integer (FromEnvironment keeps it for
  // Validate rather than falling back to a default); empty otherwise. A --domain flag, which
  // overrides the environment, clears it.
  std::string invalid_domain_text;

  // Largest domain id Fast DDS's default port mapping allows: 7400 + 250 * domain plus the
  // per-participant offsets must stay below 65536.
  static constexpr int kMaxDomain = 232;

  // Defaults overridden by the environment.
  static DdsOptions FromEnvironment();
  // INVALID_ARGUMENT at "--domain" (naming RDESIGN_DOMAIN when it came from there) unless the
  // domain is an integer in [0, kMaxDomain].
  Status Validate() const;
};

}  // namespace rdesign::dds
