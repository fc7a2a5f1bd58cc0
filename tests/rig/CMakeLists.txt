rdesign_add_test(rig_test rig_test.cc LIBS rdesign::rig rdesign::stewart LABELS rig)
