# Sim-to-real gap diagnosis: gap localisation, the effect library as terms, Ceres fits, the
# search for the combination, the verdict.
rdesign_add_library(NAME diagnosis
  SOURCES nominal.cc describing_functions.cc terms.cc model.cc search.cc gap.cc verdict.cc diagnosis.cc
          feedback.cc
  PUBLIC rdesign::core Eigen3::Eigen
  PRIVATE Ceres::ceres rdesign::rig)

# Nominals of the project's plants (Stewart, arm) and the `diagnose` request layer.
rdesign_add_library(NAME diagnosis_json
  SOURCES plant_nominals.cc diagnosis_json.cc time_domain_check.cc
  PUBLIC rdesign::diagnosis rdesign::io rdesign::stewart_json rdesign::arm_json
         rdesign::identification_json)
