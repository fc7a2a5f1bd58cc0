# Case generator shared by the per-effect tests and the blind suite.
add_library(diagnosis_blind_cases STATIC blind_cases.cc)
target_include_directories(diagnosis_blind_cases PUBLIC ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(diagnosis_blind_cases PUBLIC rdesign::rig rdesign::diagnosis_json)

# The blind suite: generate (labels apart), diagnose (requests only), score.
add_executable(diagnosis_blind_suite blind_suite_main.cc)
target_link_libraries(diagnosis_blind_suite PRIVATE diagnosis_blind_cases)
set_target_properties(diagnosis_blind_suite PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
add_test(NAME diagnosis_blind_suite
  COMMAND diagnosis_blind_suite all --cases 72 --seed 1 --dir ${PROJECT_BINARY_DIR}/blind-suite)
set_tests_properties(diagnosis_blind_suite PROPERTIES TIMEOUT 420 LABELS "diagnosis")

rdesign_add_test(diagnosis_test diagnosis_test.cc
  LIBS diagnosis_blind_cases rdesign::designs LABELS diagnosis TIMEOUT 300)
# The CLI test runs the real binary.
add_dependencies(diagnosis_test rdesign)
rdesign_add_test(diagnosis_describing_functions_test describing_functions_test.cc
  LIBS rdesign::diagnosis LABELS diagnosis)
# The internal describing functions (solvers/diagnosis/describing_functions.h).
target_include_directories(diagnosis_describing_functions_test PRIVATE ${PROJECT_SOURCE_DIR}/solvers)

if(RDESIGN_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  rdesign_add_benchmark(diagnosis_benchmark diagnosis_benchmark.cc LIBS diagnosis_blind_cases)
endif()

# The independent physical blind suite (its own generator and scorer, no rdesign code).
add_subdirectory(physical_suite)

# diagnose fed with logged runs (timeseries/1); the rig simulated by the test's own RK4.
rdesign_add_test(diagnosis_timeseries_test diagnosis_timeseries_test.cc
  LIBS rdesign::diagnosis_json LABELS diagnosis TIMEOUT 300)

# diagnose with closed-loop data (loop); the rig's loop simulated by the test's own RK4.
rdesign_add_test(diagnosis_loop_test diagnosis_loop_test.cc
  LIBS rdesign::diagnosis_json LABELS diagnosis TIMEOUT 300)

# rdesign excite (the real binary), its signal through the test's own rig, diagnosed.
rdesign_add_test(diagnosis_excite_test diagnosis_excite_test.cc
  LIBS rdesign::diagnosis_json LABELS diagnosis TIMEOUT 300)
add_dependencies(diagnosis_excite_test rdesign)

# The DaISy robot-arm example's log against a plain DFT of the file (examples/data).
rdesign_add_test(diagnosis_daisy_test diagnosis_daisy_test.cc
  LIBS rdesign::diagnosis_json LABELS diagnosis)

# The time-domain blind suite: logs from the physical suite's physics, diagnosed and scored.
add_subdirectory(timeseries_suite)
