// The label classes of the contract: none, each library effect alone, pair, triple, and
// effects outside the library.
#pragma once

#include <string>
#include <vector>

namespace physical_suite {

inline const std::vector<std::string>& LabelClasses() {
  static const std::vector<std::string> classes = {
      "none", "delay", "actuator_lag", "resonance", "gain_error", "cross_coupling",
      "coulomb_friction", "backlash", "truncated_mode", "payload_mismatch", "pair", "triple",
      "not_explainable"};
  return classes;
}

}  // namespace physical_suite
