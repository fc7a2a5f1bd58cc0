rdesign_add_test(placement_test placement_test.cc LIBS rdesign::placement rdesign::arm)
