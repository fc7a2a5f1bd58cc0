# The uncertainty weighting-function engine (math-notes A.2-A.3); Ceres stays private.
rdesign_add_library(NAME weighting
  SOURCES cover.cc error_sweep.cc joint_fit.cc wc_fit.cc design.cc
  PUBLIC rdesign::stewart
  PRIVATE Ceres::ceres Threads::Threads)

# Its JSON layer: request parsing, result encoding, plots and MATLAB / python-control exports.
rdesign_add_library(NAME weighting_json
  SOURCES weighting_json.cc weighting_artifacts.cc
  PUBLIC rdesign::weighting rdesign::stewart_json rdesign::io
  PRIVATE PkgConfig::MATIO)
