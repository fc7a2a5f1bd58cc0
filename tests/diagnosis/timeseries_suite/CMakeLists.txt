# The time-domain blind suite for `rdesign diagnose` with logged runs (issue 12): rigs from the
# physical suite's own physics (not the diagnoser's), logs diagnosed from the requests alone,
# scored against labels the diagnoser never sees. Links the physical suite's physics and
# nlohmann_json only (checked below).
add_executable(timeseries_suite main.cc suite.cc log_rigs.cc)
target_link_libraries(timeseries_suite PRIVATE physical_suite_physics nlohmann_json::nlohmann_json)
set_target_properties(timeseries_suite PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

set(timeseries_suite_allowed physical_suite_physics nlohmann_json::nlohmann_json)
get_target_property(timeseries_suite_libs timeseries_suite LINK_LIBRARIES)
foreach(lib IN LISTS timeseries_suite_libs)
  if(NOT lib IN_LIST timeseries_suite_allowed)
    message(FATAL_ERROR "timeseries_suite links ${lib}; the blind suite must not use rdesign code")
  endif()
endforeach()

# The tuning seed (1), 10 cases per label: generate, diagnose with the CLI, score. Fails only
# when a case gets no result; the scores are reported. The frozen seed is never run here.
add_test(NAME diagnosis_timeseries_suite_tuning
  COMMAND ${PROJECT_SOURCE_DIR}/tests/diagnosis/physical_suite/run_suite.sh ${PROJECT_BINARY_DIR} 1
          ${PROJECT_BINARY_DIR}/timeseries-suite-tuning 50 --suite timeseries_suite)
set_tests_properties(diagnosis_timeseries_suite_tuning PROPERTIES TIMEOUT 600 LABELS "diagnosis")

add_executable(timeseries_suite_physics_test log_rigs_test.cc log_rigs.cc)
target_link_libraries(timeseries_suite_physics_test PRIVATE physical_suite_physics GTest::gtest GTest::gtest_main)
set_target_properties(timeseries_suite_physics_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
gtest_discover_tests(timeseries_suite_physics_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "diagnosis")
