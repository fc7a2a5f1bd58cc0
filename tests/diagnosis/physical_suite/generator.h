// `physical_suite generate`: the case plan (every label class, plant and placement), the
// visibility rules, the measurement noise, and the request and label files.
#pragma once

#include <cstdint>
#include <string>

namespace physical_suite {

struct GenerateOptions {
  uint64_t seed = 1;
  int cases = 312;
  std::string dir;
};

// Writes dir/cases/caseNNN.request.json and dir/labels.json; returns the process exit code.
int Generate(const GenerateOptions& options);

}  // namespace physical_suite
