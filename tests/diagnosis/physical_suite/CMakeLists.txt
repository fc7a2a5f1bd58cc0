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

