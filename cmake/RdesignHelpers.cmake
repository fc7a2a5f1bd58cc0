# rdesign_add_library(NAME <name> SOURCES ... [PUBLIC ...] [PRIVATE ...])
# One target per module, exported under the namespaced alias rdesign::<name>.
function(rdesign_add_library)
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
  add_library(rdesign_${ARG_NAME} STATIC ${ARG_SOURCES})
  add_library(rdesign::${ARG_NAME} ALIAS rdesign_${ARG_NAME})
  target_include_directories(rdesign_${ARG_NAME}
    PUBLIC ${PROJECT_SOURCE_DIR}/solvers/include
    PRIVATE ${PROJECT_SOURCE_DIR}/solvers)
  target_link_libraries(rdesign_${ARG_NAME} PUBLIC ${ARG_PUBLIC} PRIVATE ${ARG_PRIVATE})
  set_target_properties(rdesign_${ARG_NAME} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()

# rdesign_add_test(<name> <source> [LIBS ...] [LABELS ...] [TIMEOUT s])
# Registers a GoogleTest binary; each TEST() becomes its own CTest entry.
function(rdesign_add_test NAME SOURCE)
  cmake_parse_arguments(ARG "" "TIMEOUT" "LIBS;LABELS" ${ARGN})
  add_executable(${NAME} ${SOURCE})
  target_link_libraries(${NAME} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_include_directories(${NAME} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(${NAME} PRIVATE
    RDESIGN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    RDESIGN_BINARY_DIR="${PROJECT_BINARY_DIR}")
  set_target_properties(${NAME} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  gtest_discover_tests(${NAME} DISCOVERY_TIMEOUT 60
    PROPERTIES TIMEOUT ${ARG_TIMEOUT} LABELS "${ARG_LABELS}")
endfunction()

# rdesign_add_benchmark(<name> <source> [LIBS ...])
function(rdesign_add_benchmark NAME SOURCE)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  add_executable(${NAME} ${SOURCE})
  target_link_libraries(${NAME} PRIVATE ${ARG_LIBS} benchmark::benchmark)
  set_target_properties(${NAME} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
endfunction()
