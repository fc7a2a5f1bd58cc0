# The numerical library: no DDS, no files, and threads only inside an engine call (the weighting
# e_i sweep); io/ is the JSON and artefact layer.
add_subdirectory(core)
add_subdirectory(io)
add_subdirectory(arm)
add_subdirectory(placement)
add_subdirectory(stewart)
add_subdirectory(diagnosis)
add_subdirectory(weighting)
add_subdirectory(rig)
add_subdirectory(identification)
