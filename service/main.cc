// rdesignd: the long-running design service over Fast DDS (docs/service.md). Runs until
// SIGINT/SIGTERM, then stops cleanly.
#include "rdesign/io/design_registry.h"
#include "service_main.h"

int main(int argc, char** argv) {
  return rdesign::service::ServiceMain(argc, argv, rdesign::io::DesignKinds());
}
