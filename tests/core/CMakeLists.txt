rdesign_add_test(core_test core_test.cc LIBS rdesign::core)
