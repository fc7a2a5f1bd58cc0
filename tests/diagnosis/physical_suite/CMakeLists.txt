# The independent physical blind suite for `rdesign diagnose` (issue 11). It must not share
# code with the diagnoser: it links Eigen, nlohmann_json and GoogleTest only, and the check
# at the end of this file stops the configuration if an rdesign target creeps in.
add_library(physical_suite_physics STATIC
  linear_system.cc electromechanical.cc plants.cc nonlinear_elements.cc time_domain.cc
  chain_effects.cc rig.cc)
target_include_directories(physical_suite_physics PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(physical_suite_physics PUBLIC Eigen3::Eigen)

# Cases (plants drawn inside their stated sets, effects, visibility, noise) and the scorer.
add_library(physical_suite_cases STATIC
  case_model.cc plant_catalogue.cc effect_catalogue.cc not_explainable.cc generator.cc scorer.cc)
target_link_libraries(physical_suite_cases PUBLIC physical_suite_physics nlohmann_json::nlohmann_json)

add_executable(physical_suite main.cc)
target_link_libraries(physical_suite PRIVATE physical_suite_cases)
set_target_properties(physical_suite PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

add_executable(physical_suite_physics_test physics_test.cc)
target_link_libraries(physical_suite_physics_test PRIVATE physical_suite_cases GTest::gtest GTest::gtest_main)
set_target_properties(physical_suite_physics_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
gtest_discover_tests(physical_suite_physics_test DISCOVERY_TIMEOUT 60
  PROPERTIES TIMEOUT 300 LABELS "diagnosis")


add_executable(physical_suite_test suite_test.cc)
target_link_libraries(physical_suite_test PRIVATE physical_suite_cases GTest::gtest GTest::gtest_main)
set_target_properties(physical_suite_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
gtest_discover_tests(physical_suite_test DISCOVERY_TIMEOUT 60
  PROPERTIES TIMEOUT 300 LABELS "diagnosis")

# The tuning run: generate seed 1, diagnose every case with the CLI, score. Report only until
# the rewritten diagnoser lands (then drop --report-only). Needs the rdesign and
# physical_suite targets built. The frozen seed 20261217 is never run here.
add_test(NAME diagnosis_physical_suite_tuning
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_suite.sh ${PROJECT_BINARY_DIR} 1
          ${PROJECT_BINARY_DIR}/physical-suite-tuning 312 --report-only)
set_tests_properties(diagnosis_physical_suite_tuning PROPERTIES TIMEOUT 3600 LABELS "diagnosis")

# Independence: these targets may link only each other, Eigen, nlohmann_json and GoogleTest.
set(physical_suite_allowed physical_suite_physics physical_suite_cases Eigen3::Eigen
    nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main)
foreach(target physical_suite_physics physical_suite_cases physical_suite
        physical_suite_physics_test physical_suite_test)
  get_target_property(libs ${target} LINK_LIBRARIES)
  foreach(lib IN LISTS libs)
    if(NOT lib IN_LIST physical_suite_allowed)
      message(FATAL_ERROR "physical_suite: ${target} links ${lib}; the blind suite must not use "
                          "rdesign code (allowed: ${physical_suite_allowed})")
    endif()
  endforeach()
endforeach()
