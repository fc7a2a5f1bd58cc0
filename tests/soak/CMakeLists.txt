# Soak: bounded rdesign-load against rdesignd with memory sampling (RDESIGN_SOAK_SECONDS for the
# long run). Label soak.
if(NOT TARGET rdesign-load OR NOT TARGET rdesignd-scale)
  return()
endif()
add_test(NAME soak_rdesign_load
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/soak_test.sh ${PROJECT_BINARY_DIR}/bin
          ${PROJECT_BINARY_DIR}/tests ${PROJECT_SOURCE_DIR})
set_tests_properties(soak_rdesign_load PROPERTIES LABELS "soak" TIMEOUT 400 SKIP_RETURN_CODE 77)
