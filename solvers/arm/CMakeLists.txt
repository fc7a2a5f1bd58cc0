# Clamped Euler-Bernoulli beam with tip mass: frequency equation, modes, modal data, arm model.
rdesign_add_library(NAME arm
  SOURCES flexible_arm.cc
  PUBLIC rdesign::core Eigen3::Eigen)

# The shared JSON form of an arm (placement and diagnosis requests).
rdesign_add_library(NAME arm_json
  SOURCES arm_json.cc
  PUBLIC rdesign::arm rdesign::io)
