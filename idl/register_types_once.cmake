# Post-processes fastddsgen's rdesign.cxx: its constructors each call registerrdesignTypes()
# (see idl/CMakeLists.txt); rdesign::dds::Participant calls it once instead.
file(READ "${FILE}" text)
string(REPLACE "    registerrdesignTypes();\n"
               "    // type objects: registered once by rdesign::dds::Participant\n" text "${text}")
file(WRITE "${FILE}" "${text}")
