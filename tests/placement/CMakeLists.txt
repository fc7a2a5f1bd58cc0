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
