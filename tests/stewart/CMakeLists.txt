rdesign_add_test(stewart_test stewart_test.cc LIBS rdesign::stewart_json TIMEOUT 60)
