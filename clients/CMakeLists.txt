# Client ids and their reply partitions, whatever the client's DDS vendor.
add_library(rdesign_client_id STATIC common/client_id.cc)
add_library(rdesign::client_id ALIAS rdesign_client_id)
target_include_directories(rdesign_client_id PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rdesign_client_id PUBLIC rdesign::core)
set_target_properties(rdesign_client_id PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_library(rdesign_cli_common STATIC common/cli_common.cc)
add_library(rdesign::cli_common ALIAS rdesign_cli_common)
target_include_directories(rdesign_cli_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rdesign_cli_common PUBLIC rdesign::core nlohmann_json::nlohmann_json)

# Batches of jobs from a JSON-lines file, with their outcomes streamed, sweeps expanded into
# batches, HTML reports of results and sweeps (rdesign batch, sweep, report).
add_library(rdesign_batch STATIC common/batch.cc common/sweep.cc common/report.cc)
add_library(rdesign::batch ALIAS rdesign_batch)
target_include_directories(rdesign_batch PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rdesign_batch PUBLIC rdesign::core nlohmann_json::nlohmann_json
                      PRIVATE rdesign::designs rdesign::io Threads::Threads)

add_executable(rdesign rdesign/main.cc)
target_link_libraries(rdesign PRIVATE rdesign::cli_common rdesign::batch rdesign::designs
                      rdesign::identification_json
                      CLI11::CLI11)

if(TARGET rdesign_dds)
  # The service client: instance choice from the status topic, matching, retries, failover.
  add_library(rdesign_service_client STATIC common/service_client.cc)
  add_library(rdesign::service_client ALIAS rdesign_service_client)
  target_include_directories(rdesign_service_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(rdesign_service_client PUBLIC rdesign::dds PRIVATE rdesign::io)

  target_link_libraries(rdesign PRIVATE rdesign::service_client)
  target_compile_definitions(rdesign PRIVATE RDESIGN_HAVE_SERVICE=1)

  add_executable(rdesign-load rdesign-load/main.cc)
  # rdesign::designs: the data files of a request are embedded by each kind's own reader.
  target_link_libraries(rdesign-load PRIVATE rdesign::service_client rdesign::cli_common
                        rdesign::designs rdesign::io CLI11::CLI11)
endif()

# A client of rdesignd written against Cyclone DDS (optional: skipped without CycloneDDS).
add_subdirectory(cyclone)
