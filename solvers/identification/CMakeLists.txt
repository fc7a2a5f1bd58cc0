# From logged time series to frequency responses (periodic and Welch estimates), excitation
# signals, and the simulation of a linear model on a log. Numerics only.
rdesign_add_library(NAME identification
  SOURCES timeseries.cc fft.cc detrend.cc periodicity.cc periodic_estimate.cc welch_estimate.cc
          estimation.cc excitation.cc simulation.cc
  PUBLIC rdesign::core Eigen3::Eigen)

# The JSON and CSV forms of a logged run (timeseries/1) and of the estimate's options.
rdesign_add_library(NAME identification_json
  SOURCES timeseries_json.cc
  PUBLIC rdesign::identification rdesign::io)
