# rdesignd, the long-running Fast DDS design service (docs/service.md).
find_package(spdlog REQUIRED)

# DDS plumbing shared by the service and the clients: participant RAII, profiles, endpoints.
add_library(rdesign_dds STATIC dds/dds_options.cc dds/participant.cc dds/endpoints.cc
  dds/field_filter.cc dds/client_routes.cc)
add_library(rdesign::dds ALIAS rdesign_dds)
target_include_directories(rdesign_dds PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rdesign_dds PUBLIC rdesign::idl_codec rdesign::client_id spdlog::spdlog
                      Threads::Threads)
target_compile_definitions(rdesign_dds PRIVATE
  RDESIGN_DEFAULT_DDS_PROFILES="${PROJECT_SOURCE_DIR}/deploy/rdesign-dds-profiles.xml")

# The replies remembered for retries and their on-disk journal (no DDS: tested and benchmarked
# on its own).
add_library(rdesign_result_cache STATIC result_cache.cc)
add_library(rdesign::result_cache ALIAS rdesign_result_cache)
target_include_directories(rdesign_result_cache PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rdesign_result_cache PUBLIC rdesign::core nlohmann_json::nlohmann_json
  PRIVATE rdesign::io spdlog::spdlog)

# The service itself, as a library so that a test build can add test-only kinds.
add_library(rdesign_service STATIC design_service.cc service_main.cc solve_helpers.cc)
add_library(rdesign::service ALIAS rdesign_service)
target_include_directories(rdesign_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rdesign_service PUBLIC rdesign::dds rdesign::designs rdesign::result_cache
  CLI11::CLI11)

add_executable(rdesignd main.cc)
target_link_libraries(rdesignd PRIVATE rdesign::service)
