# Pathological but well-formed designs, answered clearly within their deadline (g++ build).
rdesign_add_test(robustness_pathological_test pathological_test.cc
  LIBS rdesign::designs LABELS robustness TIMEOUT 120)

# Malformed samples on the wire (under the service's type names) leave rdesignd up and serving.
if(TARGET rdesignd-scale AND TARGET dds_probe AND TARGET rdesign-load)
  add_test(NAME robustness_malformed_samples
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/malformed_sample_test.sh ${PROJECT_BINARY_DIR}/bin
            ${PROJECT_BINARY_DIR}/tests ${PROJECT_SOURCE_DIR})
  set_tests_properties(robustness_malformed_samples PROPERTIES LABELS "robustness" TIMEOUT 120
    SKIP_RETURN_CODE 77)
endif()

# rdesign-load's mix: data files embedded (rdesignd reads none), bad entries refused, no crash.
if(TARGET rdesignd AND TARGET rdesign-load)
  add_test(NAME robustness_load_mix_embeds_data_and_refuses_bad_entries
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/load_mix_test.sh ${PROJECT_BINARY_DIR}/bin
            ${PROJECT_SOURCE_DIR})
  set_tests_properties(robustness_load_mix_embeds_data_and_refuses_bad_entries PROPERTIES
    LABELS "robustness" TIMEOUT 180 SKIP_RETURN_CODE 77)
endif()
