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
