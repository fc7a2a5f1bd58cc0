rdesign_add_test(arm_test flexible_arm_test.cc LIBS rdesign::arm rdesign::arm_json)
