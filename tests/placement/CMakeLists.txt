rdesign_add_test(placement_test placement_test.cc LIBS rdesign::placement rdesign::arm Threads::Threads
  LABELS placement)
rdesign_add_test(placement_json_test placement_json_test.cc
  LIBS rdesign::placement_json rdesign::designs LABELS placement)
# The CLI tests run the real binary.
add_dependencies(placement_json_test rdesign)

if(RDESIGN_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  rdesign_add_benchmark(placement_benchmark placement_benchmark.cc
    LIBS rdesign::placement rdesign::arm)
endif()

# Theorem 1 against Octave's place (SLICOT) on the same system, r = 1..10. Optional like the
# fuzz build: SKIPPED (77) without octave and octave-control.
add_test(NAME placement_octave_place_comparison
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/octave/place_compare.sh ${PROJECT_BINARY_DIR} 10 --check)
set_tests_properties(placement_octave_place_comparison PROPERTIES
  SKIP_RETURN_CODE 77 LABELS "placement;octave" TIMEOUT 600)
