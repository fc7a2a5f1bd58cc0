rdesign_add_library(NAME core
  SOURCES status.cc polynomial.cc transfer_function.cc frequency.cc
  PUBLIC Eigen3::Eigen)
