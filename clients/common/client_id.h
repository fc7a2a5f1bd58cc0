// Client ids, whatever the client's DDS vendor: each names the DDS partition of its client's
// replies and progress, "rdesign.client.<client_id>" (docs/service.md).
#pragma once

#include <cstddef>
#include <string>

#include "rdesign/core/status.h"

namespace rdesign::client {

inline constexpr const char* kClientPartitionPrefix = "rdesign.client.";
inline constexpr std::size_t kMaxClientIdLength = 128;

// The partition of a client's replies and progress: "rdesign.client.<client_id>".
std::string ClientPartition(const std::string& client_id);

// A client id names a partition, so it may hold only letters, digits and "-_.:@+" (no
// partition wildcards * ? [ ] \, no quotes), 1 to kMaxClientIdLength characters.
// INVALID_ARGUMENT with field path "client_id" otherwise. The client checks its own id; the
// service drops requests whose id fails (it has nowhere to reply).
Status ValidateClientId(const std::string& client_id);

// "<host>-<pid>-<random>", the host name's characters outside the id's alphabet made '-'.
std::string DefaultClientId();

}  // namespace rdesign::client
