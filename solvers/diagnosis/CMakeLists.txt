# Sim-to-real gap diagnosis: gap localisation, effect library, Ceres fits, held-out scoring.
rdesign_add_library(NAME diagnosis
  SOURCES nominal.cc effect_models.cc diagnosis.cc
  PUBLIC rdesign::core Eigen3::Eigen
  PRIVATE Ceres::ceres)
