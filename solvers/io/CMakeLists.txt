# The JSON and artefact layer: request parsing with JSON paths, plots, shared formats.
rdesign_add_library(NAME io
  SOURCES json_cursor.cc plot.cc
  PUBLIC rdesign::core nlohmann_json::nlohmann_json)

# The table of request kinds that the CLI and the service share. Each engine's JSON layer
# (rdesign::<engine>_json) is linked here and adds one entry in design_registry.cc.
rdesign_add_library(NAME designs
  SOURCES design_registry.cc
  PUBLIC rdesign::io rdesign::weighting_json rdesign::diagnosis_json rdesign::placement_json)
