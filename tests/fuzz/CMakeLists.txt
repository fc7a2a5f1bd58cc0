# Fuzzing request decoding and validation (JSON text and IDL/CDR samples).
#  - Every build (g++): make_fuzz_seeds + fuzz_replay run the seed corpus (examples/ and
#    tests/fuzz/corpus/) through both targets: test fuzz_corpus_replay.
#  - Every build also registers the bounded libFuzzer runs fuzz_json_requests_libfuzzer_bounded
#    and fuzz_idl_requests_libfuzzer_bounded (label fuzz, RDESIGN_FUZZ_SECONDS each, default 60).
#    libFuzzer needs clang, so the fuzzers live in a second build dir, RDESIGN_FUZZ_BUILD_DIR
#    (default <this build dir>-fuzz, i.e. build-fuzz for build/), made by tests/fuzz/run-fuzz.sh
#    with -fsanitize=fuzzer-no-link,address,undefined; scripts/run-tests.sh builds it before
#    ctest, and the fixture test fuzz_libfuzzer_build brings an existing one up to date.
#    Without clang or libFuzzer, or without that build, the three tests SKIP (77) with the
#    reason and the command, unless RDESIGN_FUZZ_REQUIRED=1 (set by scripts/run-tests.sh, i.e.
#    in CI) makes that a failure (and lets the fixture make the build).
#  - RDESIGN_BUILD_FUZZERS=ON (only in that clang build dir) builds json_request_fuzzer and
#    idl_request_fuzzer themselves, and the same two tests run them in place.
option(RDESIGN_BUILD_FUZZERS "Build the libFuzzer targets (needs clang)" OFF)
if(NOT TARGET rdesign_idl_codec)
  message(STATUS "tests/fuzz: the IDL codec is not built (RDESIGN_BUILD_SERVICE=OFF); no fuzz targets")
  return()
endif()

add_library(rdesign_fuzz_targets STATIC fuzz_targets.cc)
target_include_directories(rdesign_fuzz_targets PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rdesign_fuzz_targets PUBLIC rdesign::designs rdesign::idl_codec)

add_executable(make_fuzz_seeds make_fuzz_seeds.cc)
target_link_libraries(make_fuzz_seeds PRIVATE rdesign::idl_codec rdesign::io)
add_executable(fuzz_replay fuzz_replay.cc)
target_link_libraries(fuzz_replay PRIVATE rdesign_fuzz_targets)
set_target_properties(make_fuzz_seeds fuzz_replay PROPERTIES
  RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)

set(RDESIGN_FUZZ_SEEDS ${CMAKE_CURRENT_BINARY_DIR}/seeds)
add_test(NAME fuzz_corpus_replay
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/replay.sh $<TARGET_FILE:make_fuzz_seeds>
          $<TARGET_FILE:fuzz_replay> ${PROJECT_SOURCE_DIR} ${RDESIGN_FUZZ_SEEDS})
set_tests_properties(fuzz_corpus_replay PROPERTIES LABELS "fuzz" TIMEOUT 120)

set(RDESIGN_FUZZ_BOUNDED ${CMAKE_CURRENT_SOURCE_DIR}/libfuzzer_bounded.sh)
if(NOT RDESIGN_BUILD_FUZZERS)
  set(RDESIGN_FUZZ_BUILD_DIR "${PROJECT_BINARY_DIR}-fuzz" CACHE PATH
      "Build dir of the clang libFuzzer build that the bounded fuzz tests use")
  add_test(NAME fuzz_libfuzzer_build
    COMMAND ${CMAKE_COMMAND} -E env BUILD_DIR=${RDESIGN_FUZZ_BUILD_DIR}
            bash ${CMAKE_CURRENT_SOURCE_DIR}/run-fuzz.sh --update)
  set_tests_properties(fuzz_libfuzzer_build PROPERTIES LABELS "fuzz" TIMEOUT 1800
    SKIP_RETURN_CODE 77 FIXTURES_SETUP fuzz_libfuzzer)
  foreach(kind json idl)
    add_test(NAME fuzz_${kind}_requests_libfuzzer_bounded
      COMMAND bash ${RDESIGN_FUZZ_BOUNDED} ${kind} ${RDESIGN_FUZZ_BUILD_DIR}/tests
              ${PROJECT_SOURCE_DIR} ${RDESIGN_FUZZ_BUILD_DIR}/tests/fuzz)
    set_tests_properties(fuzz_${kind}_requests_libfuzzer_bounded PROPERTIES LABELS "fuzz"
      TIMEOUT 900 SKIP_RETURN_CODE 77 FIXTURES_REQUIRED fuzz_libfuzzer)
  endforeach()
  return()
endif()

if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "RDESIGN_BUILD_FUZZERS needs clang (configure a separate build dir with "
                      "-DCMAKE_CXX_COMPILER=clang++; tests/fuzz/run-fuzz.sh does)")
endif()
# Everything in this build dir is compiled with -fsanitize=fuzzer-no-link,address,undefined
# (run-fuzz.sh sets CMAKE_CXX_FLAGS); the fuzzer binaries add libFuzzer's main.
# Except the generated type objects: they run only when a DomainParticipant registers the types
# (rdesign::dds::Participant), which the fuzzers never create, and instrumenting their huge
# straight-line functions was the largest single cost of this build.
get_target_property(rdesign_idl_dir rdesign_idl SOURCE_DIR)
get_target_property(rdesign_idl_sources rdesign_idl SOURCES)
foreach(source ${rdesign_idl_sources})
  if(source MATCHES "TypeObject\\.cxx$")
    set_source_files_properties(${source} DIRECTORY ${rdesign_idl_dir}
      PROPERTIES COMPILE_OPTIONS "-fno-sanitize=all")
  endif()
endforeach()
foreach(target json_request_fuzzer idl_request_fuzzer)
  add_executable(${target} ${target}.cc)
  target_link_libraries(${target} PRIVATE rdesign_fuzz_targets)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
endforeach()
foreach(kind json idl)
  add_test(NAME fuzz_${kind}_requests_libfuzzer_bounded
    COMMAND bash ${RDESIGN_FUZZ_BOUNDED} ${kind} ${PROJECT_BINARY_DIR}/tests ${PROJECT_SOURCE_DIR}
            ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(fuzz_${kind}_requests_libfuzzer_bounded PROPERTIES LABELS "fuzz"
    TIMEOUT 900 SKIP_RETURN_CODE 77)
endforeach()
