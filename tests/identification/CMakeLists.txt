# The identification numerics: estimates against systems simulated here (difference equations
# and Runge-Kutta integration written in the tests, not the module's own simulation).
rdesign_add_test(identification_estimation_test estimation_test.cc
  LIBS rdesign::identification LABELS identification)
rdesign_add_test(identification_signals_test signals_test.cc
  LIBS rdesign::identification LABELS identification)
# The signals test checks the internal transform against a direct DFT.
target_include_directories(identification_signals_test PRIVATE ${PROJECT_SOURCE_DIR}/solvers)
rdesign_add_test(identification_json_test timeseries_json_test.cc
  LIBS rdesign::identification_json LABELS identification)

if(RDESIGN_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  rdesign_add_benchmark(identification_benchmark identification_benchmark.cc
    LIBS rdesign::identification)
  target_include_directories(identification_benchmark PRIVATE ${PROJECT_SOURCE_DIR}/tests)
endif()
