cmake_minimum_required(VERSION 3.22)
project(rdesign VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

# Everything a user runs lands in build/bin (the README and the tests rely on it).
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

option(RDESIGN_BUILD_TESTS "Build the GoogleTest suite" ON)
option(RDESIGN_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(RDESIGN_BUILD_SERVICE "Build the Fast DDS service and clients" ON)

# All dependencies come from Debian 12 packages (scripts/install-deps.sh lists them).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Ceres 2.1 REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)   # adds -DHAVE_CSTDDEF
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)
find_package(Threads REQUIRED)

add_compile_options(-Wall -Wextra -Wno-unused-parameter)
# Debug info as split DWARF (a .dwo beside each object instead of a copy in every one of the
# ~80 executables that link the same static libraries), and what stays in an executable
# (line tables, name indexes) compressed: rdesign is 24 MB instead of 300, the build tree was
# 8.8 GB. gdb reads both.
option(RDESIGN_SPLIT_DWARF "GCC: keep debug info in .dwo files beside the objects" ON)
if(RDESIGN_SPLIT_DWARF AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  add_compile_options("$<$<CONFIG:RelWithDebInfo,Debug>:-gsplit-dwarf>")
  add_link_options("$<$<CONFIG:RelWithDebInfo,Debug>:LINKER:--compress-debug-sections=zlib>")
endif()

include(cmake/RdesignHelpers.cmake)

add_subdirectory(solvers)
if(RDESIGN_BUILD_SERVICE)
  add_subdirectory(idl)
  add_subdirectory(service)
endif()
add_subdirectory(clients)

if(RDESIGN_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
