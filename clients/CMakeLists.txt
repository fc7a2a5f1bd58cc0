add_library(rdesign_cli_common STATIC common/cli_common.cc)
add_library(rdesign::cli_common ALIAS rdesign_cli_common)
target_include_directories(rdesign_cli_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rdesign_cli_common PUBLIC rdesign::core nlohmann_json::nlohmann_json)

add_executable(rdesign rdesign/main.cc)
target_link_libraries(rdesign PRIVATE rdesign::cli_common rdesign::designs CLI11::CLI11)
