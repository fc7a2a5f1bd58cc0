// Test-only request kinds, compiled into the integration tests' daemon (rdesignd-test) and
// into the test binary, never into the product registry. `test_sleep` is a controllable
// request: it takes `sleep_ms`, polls the RunControl every 2 ms (deadline, cancel), reports
// progress, and can be told to fail with a given code or to throw. With `release_file` the sleep
// also ends as soon as that file exists: a test keeps a request running until the event it
// waits for has happened, and `sleep_ms` is then only the bound that catches a hang.
//
//   {"value": 1.5, "sleep_ms": 20, "payload": [..floats..], "fail": "INFEASIBLE"|"THROW",
//    "release_file": "/tmp/..."}
//   -> {"value": 1.5, "doubled": 3.0, "sum": sum(payload), "payload": [...], "timing_ms": ..}
#pragma once

#include <vector>

#include "rdesign/io/design_registry.h"

namespace rdesign::testing {

io::DesignKind TestSleepKind();
// The product kinds followed by the test kinds.
std::vector<io::DesignKind> KindsWithTestKinds();

}  // namespace rdesign::testing
