# The higher-fidelity rig simulator that generates measured-like frd/1 data for the diagnosis.
rdesign_add_library(NAME rig
  SOURCES rig.cc
  PUBLIC rdesign::core Eigen3::Eigen)
