// Checks shared by the diagnose request tests: an error's path and message, a fitted
// parameter against the rig's truth, and the fit measure written from its definition.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "rdesign/diagnosis/diagnosis_json.h"

namespace rdesign::diagnosis::test_helpers {

inline void ExpectInvalid(const nlohmann::json& request, const std::string& path,
                          const std::string& fragment) {
  const auto read = ReadDiagnoseRequest(request);
  ASSERT_FALSE(read.ok());
  EXPECT_EQ(read.status().code(), StatusCode::kInvalidArgument) << read.status().ToString();
  EXPECT_EQ(read.status().field_path(), path) << read.status().ToString();
  EXPECT_NE(read.status().message().find(fragment), std::string::npos) << read.status().ToString();
}

// The fitted parameter `name` of `effect` is the rig's `truth` within 3 of its stated standard
// errors (the estimate's standard deviations are the noise the engine fits with); returns it.
inline double ExpectParameter(const nlohmann::json& effect, const std::string& name, double truth) {
  for (const nlohmann::json& p : effect.at("parameters")) {
    if (p.at("name") != name) continue;
    const double value = p.at("value").get<double>();
    const double std_error = p.at("std_error").get<double>();
    EXPECT_GT(std_error, 0.0) << p.dump();
    EXPECT_LE(std::abs(value - truth), 3.0 * std_error) << p.dump() << " truth " << truth;
    return value;
  }
  ADD_FAILURE() << "no parameter " << name << " in " << effect.dump();
  return NAN;
}

// The NRMSE of `simulated` against `measured` over the last `samples`, means removed:
// 100 (1 - |y - y_hat| / |y - mean y|).
inline double TailFit(const Eigen::VectorXd& measured, const Eigen::VectorXd& simulated,
                      Eigen::Index samples) {
  Eigen::VectorXd y = measured.tail(samples);
  Eigen::VectorXd s = simulated.tail(samples);
  y.array() -= y.mean();
  s.array() -= s.mean();
  return 100.0 * (1.0 - (y - s).norm() / y.norm());
}

}  // namespace rdesign::diagnosis::test_helpers
