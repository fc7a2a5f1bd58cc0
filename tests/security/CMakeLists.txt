# DDS Security: PKI scripts, the probe participant and (with rdesignd) the secured service.
# Labels: security (and netns where network namespaces are used); exit 77 = SKIP.
find_package(fastrtps QUIET)
if(NOT fastrtps_FOUND)
  message(STATUS "tests/security: Fast DDS not found, security tests not built")
  return()
endif()
add_executable(dds_probe dds_probe.cc)
target_link_libraries(dds_probe PRIVATE fastrtps fastcdr)
set_target_properties(dds_probe PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)

add_test(NAME security_make_pki
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/make_pki_test.sh
          ${PROJECT_SOURCE_DIR}/deploy/security/make-pki.sh)
set_tests_properties(security_make_pki PROPERTIES LABELS "security" TIMEOUT 60)

# Needs root for network namespaces and tcpdump; SKIPs (77) otherwise.
add_test(NAME security_probe_netns
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/secure_probe_test.sh
          ${PROJECT_SOURCE_DIR}/deploy/security/make-pki.sh $<TARGET_FILE:dds_probe>)
set_tests_properties(security_probe_netns PROPERTIES LABELS "security;netns" TIMEOUT 120
  SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)

# A client that sends a request under another client's id (secure_service_test.sh, part 5).
if(TARGET rdesign_dds)
  add_executable(spoof_client spoof_client.cc)
  target_link_libraries(spoof_client PRIVATE rdesign::dds rdesign::io)
  set_target_properties(spoof_client PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
endif()
