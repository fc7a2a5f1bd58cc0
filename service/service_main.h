// rdesignd's command line, shared by rdesignd (the registry's kinds) and the integration
// tests' daemon (the same kinds plus test-only ones, tests/service/).
#pragma once

#include <vector>

#include "rdesign/io/design_registry.h"

namespace rdesign::service {

// Parses the flags, starts the service, blocks until SIGINT/SIGTERM, stops; the exit code.
int ServiceMain(int argc, char** argv, std::vector<io::DesignKind> kinds);

}  // namespace rdesign::service
