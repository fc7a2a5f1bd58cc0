# The JSON and artefact layer over the engines: request parsing with JSON paths, result
# encoding, plots and exports, and the table of request kinds shared by the CLI and service.
rdesign_add_library(NAME io
  SOURCES json_cursor.cc plot.cc design_registry.cc
  PUBLIC rdesign::core nlohmann_json::nlohmann_json)
