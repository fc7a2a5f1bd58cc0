// rdesignd-test: the real rdesignd (same ServiceMain, same service code) with the test-only
// kinds added to the registry's, for the integration tests that need a controllable request.
#include "service/test_kinds.h"
#include "service_main.h"

int main(int argc, char** argv) {
  return rdesign::service::ServiceMain(argc, argv, rdesign::testing::KindsWithTestKinds());
}
