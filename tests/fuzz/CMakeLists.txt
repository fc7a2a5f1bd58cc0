# Fuzzing request decoding and validation (JSON text and IDL/CDR samples).
#  - Every build (g++): make_fuzz_seeds + fuzz_replay run the seed corpus (examples/ and
#    tests/fuzz/corpus/) through both targets: test fuzz_corpus_replay.
#  - RDESIGN_BUILD_FUZZERS=ON with clang (a separate build dir, e.g. build-fuzz; see
#    tests/fuzz/run-fuzz.sh): json_request_fuzzer and idl_request_fuzzer with libFuzzer,
#    AddressSanitizer (leak detection on) and UBSan, and the bounded ctest runs fuzz_*_bounded.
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

if(RDESIGN_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "RDESIGN_BUILD_FUZZERS needs clang (configure a separate build dir with "
                        "-DCMAKE_CXX_COMPILER=clang++; tests/fuzz/run-fuzz.sh does)")
  endif()
  # Everything in this build dir is compiled with -fsanitize=fuzzer-no-link,address,undefined
  # (run-fuzz.sh sets CMAKE_CXX_FLAGS); the fuzzer binaries add libFuzzer's main.
  foreach(target json_request_fuzzer idl_request_fuzzer)
    add_executable(${target} ${target}.cc)
    target_link_libraries(${target} PRIVATE rdesign_fuzz_targets)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
    set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  endforeach()
  # Bounded runs for ctest (RDESIGN_FUZZ_SECONDS, default 30 s each = 60 s for both).
  foreach(kind json idl)
    add_test(NAME fuzz_${kind}_bounded
      COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fuzz-once.sh $<TARGET_FILE:${kind}_request_fuzzer>
              ${kind} $<TARGET_FILE:make_fuzz_seeds> ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR})
    set_tests_properties(fuzz_${kind}_bounded PROPERTIES LABELS "fuzz" TIMEOUT 900)
  endforeach()
endif()
