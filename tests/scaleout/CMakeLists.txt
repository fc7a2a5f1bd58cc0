# Scale-out across hosts (network namespaces) and the deploy/ files. Labels: netns, deploy.
# Exit 77 = SKIP (no namespaces / tools). dds_probe is built in tests/security.
find_package(fastrtps QUIET)
if(NOT fastrtps_FOUND)
  return()
endif()
add_test(NAME scaleout_deploy_files
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/deploy_files_test.sh ${PROJECT_SOURCE_DIR}
          $<TARGET_FILE:dds_probe>)
set_tests_properties(scaleout_deploy_files PROPERTIES LABELS "deploy" TIMEOUT 120)

add_test(NAME scaleout_discovery_server_probe
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/discovery_probe_test.sh
          ${PROJECT_SOURCE_DIR}/deploy/multi-host/render-profiles.sh $<TARGET_FILE:dds_probe>)
set_tests_properties(scaleout_discovery_server_probe PROPERTIES LABELS "netns" TIMEOUT 120
  SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)

if(NOT TARGET rdesign_service)
  return()
endif()
# The real service with a CPU-bound test-only kind (test_spin) for the throughput comparison.
add_executable(rdesignd-scale rdesignd_scale_main.cc)
target_link_libraries(rdesignd-scale PRIVATE rdesign::service)
set_target_properties(rdesignd-scale PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)

# Hosts in network namespaces: ds1, ds2 (discovery servers), svc1, svc2 (rdesignd), cli.
add_test(NAME scaleout_two_hosts_netns
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scaleout_test.sh ${PROJECT_BINARY_DIR}/bin
          ${PROJECT_BINARY_DIR}/tests ${PROJECT_SOURCE_DIR})
set_tests_properties(scaleout_two_hosts_netns PROPERTIES LABELS "netns;scaleout" TIMEOUT 300
  SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)

# Throughput of two one-worker instances against one, CPU-bound requests: asserted by default
# (RDESIGN_SCALEOUT_MIN_RATIO, default 1.6); about 70 s; SKIP on fewer than 2 cores, and
# INCONCLUSIVE (SKIP) when processes outside the test took the CPU the instances needed.
add_test(NAME scaleout_scaling_ratio_netns
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scaling_ratio_test.sh ${PROJECT_BINARY_DIR}/bin
          ${PROJECT_BINARY_DIR}/tests ${PROJECT_SOURCE_DIR})
set_tests_properties(scaleout_scaling_ratio_netns PROPERTIES LABELS "netns;scaleout" TIMEOUT 300
  SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)

add_test(NAME scaleout_flood_resource_exhausted
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/flood_test.sh ${PROJECT_BINARY_DIR}/bin
          ${PROJECT_BINARY_DIR}/tests)
set_tests_properties(scaleout_flood_resource_exhausted PROPERTIES LABELS "scaleout" TIMEOUT 120
  SKIP_RETURN_CODE 77)

# The secured service (tests/security/secure_service_test.sh) needs rdesignd-scale from here.
add_test(NAME security_service_netns
  COMMAND bash ${PROJECT_SOURCE_DIR}/tests/security/secure_service_test.sh
          ${PROJECT_BINARY_DIR}/bin ${PROJECT_BINARY_DIR}/tests ${PROJECT_SOURCE_DIR})
set_tests_properties(security_service_netns PROPERTIES LABELS "security;netns" TIMEOUT 300
  SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
