# The Stewart-platform DIDO plant of one leg pair and its perturbation sampler (math-notes A.1).
rdesign_add_library(NAME stewart
  SOURCES dido_plant.cc
  PUBLIC rdesign::core)

# Its JSON readers (shared by the weighting and diagnosis requests).
rdesign_add_library(NAME stewart_json
  SOURCES stewart_json.cc
  PUBLIC rdesign::stewart rdesign::io)
