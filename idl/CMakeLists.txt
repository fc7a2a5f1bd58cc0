# Wire types: fastddsgen (Debian's 2.3.0) generates C++ from rdesign.idl at build time; nothing
# generated is committed. -typeobject registers the types as dynamic types, which the DDS-SQL
# content filters (replies filtered to their requester, requests to their instance) need; -cs
# because IDL is case-insensitive by default and `Envelope envelope` would clash.
find_package(fastcdr REQUIRED)
find_package(fastrtps 2.9 REQUIRED)
find_program(FASTDDSGEN fastddsgen REQUIRED)

set(RDESIGN_IDL ${CMAKE_CURRENT_SOURCE_DIR}/rdesign.idl)
set(RDESIGN_IDL_OUT ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(RDESIGN_IDL_GENERATED
  ${RDESIGN_IDL_OUT}/rdesign.h
  ${RDESIGN_IDL_OUT}/rdesign.cxx
  ${RDESIGN_IDL_OUT}/rdesignPubSubTypes.h
  ${RDESIGN_IDL_OUT}/rdesignPubSubTypes.cxx
  ${RDESIGN_IDL_OUT}/rdesignTypeObject.h
  ${RDESIGN_IDL_OUT}/rdesignTypeObject.cxx)
add_custom_command(
  OUTPUT ${RDESIGN_IDL_GENERATED}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${RDESIGN_IDL_OUT}
  COMMAND ${FASTDDSGEN} -cs -typeobject -replace -d ${RDESIGN_IDL_OUT} ${RDESIGN_IDL}
          > ${CMAKE_CURRENT_BINARY_DIR}/fastddsgen.log
  # fastddsgen 2.3 makes every constructor (of every ValueNode, every leg...) re-register all
  # ~130 type objects: milliseconds per sample, and concurrent writes into Fast DDS's type
  # factory. rdesign::dds::Participant registers them once instead (call_once).
  COMMAND ${CMAKE_COMMAND} -DFILE=${RDESIGN_IDL_OUT}/rdesign.cxx
          -P ${CMAKE_CURRENT_SOURCE_DIR}/register_types_once.cmake
  DEPENDS ${RDESIGN_IDL} ${CMAKE_CURRENT_SOURCE_DIR}/register_types_once.cmake
  COMMENT "fastddsgen: generating the rdesign wire types"
  VERBATIM)

add_library(rdesign_idl STATIC
  ${RDESIGN_IDL_OUT}/rdesign.cxx
  ${RDESIGN_IDL_OUT}/rdesignPubSubTypes.cxx
  ${RDESIGN_IDL_OUT}/rdesignTypeObject.cxx)
add_library(rdesign::idl ALIAS rdesign_idl)
# Generated code is not ours to warn about.
target_compile_options(rdesign_idl PRIVATE -w)
target_include_directories(rdesign_idl SYSTEM PUBLIC ${RDESIGN_IDL_OUT})
target_link_libraries(rdesign_idl PUBLIC fastrtps fastcdr)
set_target_properties(rdesign_idl PROPERTIES POSITION_INDEPENDENT_CODE ON)

# JSON <-> IDL mapping (format only, no rules) shared by rdesignd and the clients.
rdesign_add_library(NAME idl_codec
  SOURCES codec/value_tree.cc codec/codec.cc
  PUBLIC rdesign::idl rdesign::core rdesign::io nlohmann_json::nlohmann_json)
target_include_directories(rdesign_idl_codec PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
