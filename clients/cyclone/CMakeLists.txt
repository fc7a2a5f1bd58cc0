# rdesign-cyclone: a client of rdesignd written against Cyclone DDS (its own IDL compiler, idlc,
# run on idl/rdesign.idl here), proof that a user of another DDS vendor (e.g. ROS 2 on Cyclone)
# can talk to the Fast DDS service. Optional: without CycloneDDS it is skipped (the test then
# reports SKIP, or fails when RDESIGN_CYCLONE_REQUIRED=1, as in CI).
find_package(CycloneDDS 0.10 CONFIG QUIET)
find_program(RDESIGN_CYCLONE_IDLC idlc)  # Debian's cyclonedds-tools, apart from the library
if(NOT CycloneDDS_FOUND OR NOT TARGET CycloneDDS::ddsc OR NOT RDESIGN_CYCLONE_IDLC)
  message(STATUS "clients/cyclone: CycloneDDS or its idlc not found (Debian: cyclonedds-dev "
                 "cyclonedds-tools, scripts/install-deps.sh); rdesign-cyclone and its test are "
                 "skipped")
  return()
endif()
enable_language(C)  # idlc generates C

# C types and topic descriptors from the one IDL. case-sensitive: IDL identifiers that differ
# only in case collide by default (`Envelope envelope`), as with fastddsgen -cs.
# idlc_generate makes an INTERFACE target whose generated sources every consumer would compile
# again; one static library compiles them once.
idlc_generate(TARGET rdesign_cyclone_idl_sources FILES ${PROJECT_SOURCE_DIR}/idl/rdesign.idl
              FEATURES case-sensitive WARNINGS no-implicit-extensibility)
add_library(rdesign_cyclone_idl STATIC)
add_library(rdesign::cyclone_idl ALIAS rdesign_cyclone_idl)
target_link_libraries(rdesign_cyclone_idl PRIVATE rdesign_cyclone_idl_sources
                      PUBLIC CycloneDDS::ddsc)
target_include_directories(rdesign_cyclone_idl PUBLIC ${CMAKE_CURRENT_BINARY_DIR})

# Cyclone entities (RAII), the JSON <-> sample mapping and the request/reply exchange.
add_library(rdesign_cyclone_client STATIC cyclone_client.cc typed_json.cc)
add_library(rdesign::cyclone_client ALIAS rdesign_cyclone_client)
target_include_directories(rdesign_cyclone_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
                           PRIVATE ${PROJECT_SOURCE_DIR}/idl)  # codec/array3.h, header-only
target_link_libraries(rdesign_cyclone_client PUBLIC rdesign::cyclone_idl CycloneDDS::ddsc
                      rdesign::client_id rdesign::io nlohmann_json::nlohmann_json)

add_executable(rdesign-cyclone main.cc)
target_link_libraries(rdesign-cyclone PRIVATE rdesign::cyclone_client rdesign::cli_common
                      rdesign::io CLI11::CLI11)
