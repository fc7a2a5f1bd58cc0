// The JSON of an Array3 (idl/rdesign.idl: [n0][n1][n2] numbers, row-major), for the codec and
// for clients of other DDS vendors. Header-only and free of any DDS vendor's types.
#pragma once

#include <cstddef>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

namespace rdesign::idl_codec {

// Why the sizes do not describe exactly `count` values (nullopt: they do). They must be each at
// least 1 and at most the count (all 0 for no values), their product (computed without
// overflow) the count, so that a sample can never make a decoder build more than 3 x count
// values.
inline std::optional<std::string> Array3SizeError(std::size_t n0, std::size_t n1, std::size_t n2,
                                                  std::size_t count) {
  std::string why;
  if (count == 0) {
    if (n0 != 0 || n1 != 0 || n2 != 0) why = "no values, so every size must be 0";
  } else if (n0 == 0 || n1 == 0 || n2 == 0) {
    why = "a size is 0";
  } else if (n0 > count || n1 > count || n2 > count) {
    why = "a size exceeds the value count";
  } else if (n0 * n1 > count || n0 * n1 * n2 != count) {  // n0, n1 <= count < 2^32: no overflow
    why = "the product of the sizes is not the value count";
  }
  if (why.empty()) return std::nullopt;
  return "Array3 sizes " + std::to_string(n0) + "x" + std::to_string(n1) + "x" +
         std::to_string(n2) + " do not match its " + std::to_string(count) + " values (" + why +
         ")";
}

// The nested arrays of n0 x n1 x n2 `values` (sizes already checked by Array3SizeError).
inline nlohmann::json Array3ToJson(std::size_t n0, std::size_t n1, std::size_t n2,
                                   const double* values) {
  nlohmann::json out = nlohmann::json::array();
  std::size_t k = 0;
  for (std::size_t a = 0; a < n0; ++a) {
    nlohmann::json plane = nlohmann::json::array();
    for (std::size_t b = 0; b < n1; ++b) {
      nlohmann::json row = nlohmann::json::array();
      for (std::size_t c = 0; c < n2; ++c) row.push_back(values[k++]);
      plane.push_back(std::move(row));
    }
    out.push_back(std::move(plane));
  }
  return out;
}

}  // namespace rdesign::idl_codec
