# GLPK (Debian libglpk-dev, no CMake or pkg-config file): the LP of the log-Chebyshev W_c baseline.
if(NOT TARGET GLPK::GLPK)
  find_path(GLPK_INCLUDE_DIR glpk.h REQUIRED)
  find_library(GLPK_LIBRARY glpk REQUIRED)
  add_library(GLPK::GLPK UNKNOWN IMPORTED)
  set_target_properties(GLPK::GLPK PROPERTIES
    IMPORTED_LOCATION "${GLPK_LIBRARY}" INTERFACE_INCLUDE_DIRECTORIES "${GLPK_INCLUDE_DIR}")
endif()

# The uncertainty weighting-function engine (math-notes A.2-A.3); Ceres stays private.
rdesign_add_library(NAME weighting
  SOURCES cover.cc error_sweep.cc joint_fit.cc rational_weight.cc wc_target.cc wc_proof.cc
          wc_fit.cc wc_lp.cc wc_search.cc design.cc
  PUBLIC rdesign::stewart
  PRIVATE Ceres::ceres Threads::Threads GLPK::GLPK)

# Its JSON layer: request parsing, result encoding, plots and MATLAB / python-control exports.
rdesign_add_library(NAME weighting_json
  SOURCES weighting_json.cc weighting_artifacts.cc
  PUBLIC rdesign::weighting rdesign::stewart_json rdesign::io
  PRIVATE PkgConfig::MATIO)
