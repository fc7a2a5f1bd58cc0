rdesign_add_test(weighting_test weighting_test.cc LIBS rdesign::weighting Threads::Threads TIMEOUT 120)

rdesign_add_test(wc_test wc_test.cc LIBS rdesign::weighting TIMEOUT 120)

rdesign_add_test(weighting_json_test weighting_json_test.cc
  LIBS rdesign::weighting_json rdesign::designs PkgConfig::MATIO TIMEOUT 120)
# The CLI tests run the real binary.
add_dependencies(weighting_json_test rdesign)

if(RDESIGN_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  rdesign_add_benchmark(weighting_benchmark weighting_benchmark.cc LIBS rdesign::weighting_json)
  target_compile_definitions(weighting_benchmark PRIVATE RDESIGN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
