# Sliding-mode pole placement for a flexible arm (Theorems 1-3, Ipopt design, verification,
# simulation). Ipopt and Ceres (Jets) are private: they appear only in .cc / *_internal.h.
rdesign_add_library(NAME placement
  SOURCES sliding_mode.cc design.cc pole_design_nlp.cc verification.cc simulation.cc
  PUBLIC rdesign::arm rdesign::core Eigen3::Eigen
  PRIVATE PkgConfig::IPOPT Ceres::ceres)

# Request parsing (the one validation), result encoding, artefacts, registry entry.
rdesign_add_library(NAME placement_json
  SOURCES placement_json.cc
  PUBLIC rdesign::placement rdesign::arm_json rdesign::io)
