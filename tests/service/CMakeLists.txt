if(NOT TARGET rdesign_service)
  return()
endif()
# Integration tests of rdesignd and its clients: real processes over loopback UDP and shared
# memory (the XML profiles select the transport), one DDS domain per test process.
add_library(rdesign_service_testing STATIC test_kinds.cc process.cc)
target_include_directories(rdesign_service_testing PUBLIC ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(rdesign_service_testing PUBLIC rdesign::designs rdesign::io)

# The real service code with the test-only kinds added (tests/service/test_kinds.h).
add_executable(rdesignd-test rdesignd_test_main.cc)
target_link_libraries(rdesignd-test PRIVATE rdesign::service rdesign_service_testing)
set_target_properties(rdesignd-test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)

rdesign_add_test(service_test service_test.cc
  LIBS rdesign_service_testing rdesign::service_client rdesign::idl_codec
  LABELS service TIMEOUT 300)
add_dependencies(service_test rdesignd-test rdesignd rdesign rdesign-load)

# The options rdesignd and its clients share, refused naming their flags (no DDS traffic).
rdesign_add_test(client_options_test client_options_test.cc
  LIBS rdesign::service rdesign::service_client LABELS service)

rdesign_add_test(idl_codec_test idl_codec_test.cc LIBS rdesign::idl_codec rdesign::designs LABELS service)

# The result journal of rdesignd (service/result_cache.h), without DDS.
rdesign_add_test(result_cache_test result_cache_test.cc LIBS rdesign::result_cache LABELS service)

# rdesignd --state-dir SIGKILLed and restarted: retries answered from the journal.
rdesign_add_test(restart_journal_test restart_journal_test.cc
  LIBS rdesign_service_testing rdesign::service_client LABELS service TIMEOUT 120)
add_dependencies(restart_journal_test rdesignd-test)

# A participant SIGKILLed inside a sample and restarted is heard again over shared memory.
add_executable(shm_peer shm_peer.cc)
target_link_libraries(shm_peer PRIVATE rdesign::dds)
set_target_properties(shm_peer PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
rdesign_add_test(shm_restart_test shm_restart_test.cc
  LIBS rdesign_service_testing rdesign::dds LABELS service TIMEOUT 120)
add_dependencies(shm_restart_test shm_peer)

# Placement solves in helper processes (service/solve_helpers.h): results, a killed helper, cancel.
rdesign_add_test(solve_helper_test solve_helper_test.cc LIBS rdesign::service LABELS service TIMEOUT 300)
add_dependencies(solve_helper_test rdesignd)

# rdesignd reads no data file a request names unless started with --data-dir (docs/security.md).
rdesign_add_test(data_files_test data_files_test.cc
  LIBS rdesign_service_testing rdesign::service_client LABELS service TIMEOUT 300)
add_dependencies(data_files_test rdesignd rdesign)

if(RDESIGN_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  find_package(spdlog REQUIRED)
  rdesign_add_benchmark(result_cache_benchmark bench/result_cache_benchmark.cc
    LIBS rdesign::result_cache spdlog::spdlog)
endif()

# rdesign batch: bad lines refused, outcomes as single runs, --resume after a partial line and
# after a SIGKILL over two real rdesignd instances.
rdesign_add_test(batch_test batch_test.cc
  LIBS rdesign_service_testing rdesign::batch rdesign::io LABELS service TIMEOUT 300)
add_dependencies(batch_test rdesignd rdesign)

# rdesign report: pages that fetch nothing, loaded and screenshotted by headless Chromium.
rdesign_add_test(report_test report_test.cc
  LIBS rdesign_service_testing rdesign::io LABELS service TIMEOUT 600)
add_dependencies(report_test rdesign)
# A client of another DDS vendor (rdesign-cyclone, Cyclone DDS) against a real rdesignd: its
# placement and weighting results equal rdesign's (Fast DDS) and --local's. Without CycloneDDS
# the test reports SKIP with the reason, or fails when RDESIGN_CYCLONE_REQUIRED=1 (CI).
if(TARGET rdesign-cyclone)
  rdesign_add_test(cyclone_interop_test cyclone_interop_test.cc
    LIBS rdesign_service_testing rdesign::io LABELS service TIMEOUT 600)
  add_dependencies(cyclone_interop_test rdesignd rdesign rdesign-cyclone)
  # Its JSON <-> sample mapping, without network traffic.
  rdesign_add_test(cyclone_typed_json_test cyclone_typed_json_test.cc
    LIBS rdesign::cyclone_client rdesign::io LABELS service)
else()
  add_test(NAME cyclone_interop_test
    COMMAND sh -c "echo 'CycloneDDS was not found when this build was configured (Debian: cyclonedds-dev cyclonedds-tools, scripts/install-deps.sh); rdesign-cyclone is not built'; [ \"$RDESIGN_CYCLONE_REQUIRED\" = 1 ] && exit 1; exit 77")
  set_tests_properties(cyclone_interop_test PROPERTIES LABELS service SKIP_RETURN_CODE 77)
endif()
