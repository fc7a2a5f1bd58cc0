#include "common/client_id.h"

#include <unistd.h>

#include <cctype>
#include <random>

namespace rdesign::client {

Status ValidateClientId(const std::string& client_id) {
  if (client_id.empty()) return InvalidArgument("client_id", "must not be empty");
  if (client_id.size() > kMaxClientIdLength) {
    return InvalidArgument("client_id", "must have at most " + std::to_string(kMaxClientIdLength) +
                                            " characters (got " + std::to_string(client_id.size()) +
                                            ")");
  }
  for (char c : client_id) {
    const bool allowed = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') ||
                         (c >= '0' && c <= '9') || c == '-' || c == '_' || c == '.' || c == ':' ||
                         c == '@' || c == '+';
    if (!allowed) {
      return InvalidArgument("client_id",
                             "may hold only letters, digits and - _ . : @ + (it names the DDS "
                             "reply partition, where * ? [ ] \\ are wildcards); got \"" +
                                 client_id + "\"");
    }
  }
  return Status::Ok();
}

std::string ClientPartition(const std::string& client_id) {
  return std::string(kClientPartitionPrefix) + client_id;
}

std::string DefaultClientId() {
  char host[128] = {0};
  gethostname(host, sizeof host - 1);
  std::string name = host;
  // The id names a partition (ValidateClientId): any other character of the host name
  // becomes '-'.
  for (char& c : name) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '.') c = '-';
  }
  if (name.size() > 64) name.resize(64);
  std::random_device random;
  return name + "-" + std::to_string(getpid()) + "-" + std::to_string(random() % 1000000);
}

}  // namespace rdesign::client
