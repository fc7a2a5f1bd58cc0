rdesign_add_test(weighting_test weighting_test.cc LIBS rdesign::weighting TIMEOUT 120)
