# kudaku_foxglove: the derived scene channels in Foxglove's well-known schemas (docs/foxglove.md),
# shared by kudaku-record and kudaku-bridge: the messages and their CDR encoding, the OMG IDL
# text of their schemas (foxglove_scene.idl, embedded at build time), and the builder that turns
# kudaku's native samples into them.
set(FOXGLOVE_IDL_FILE ${CMAKE_CURRENT_SOURCE_DIR}/foxglove_scene.idl)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${FOXGLOVE_IDL_FILE})
file(READ ${FOXGLOVE_IDL_FILE} FOXGLOVE_IDL_TEXT)
string(FIND "${FOXGLOVE_IDL_TEXT}" ")foxglove_idl\"" FOXGLOVE_IDL_DELIM_POS)
if(NOT FOXGLOVE_IDL_DELIM_POS EQUAL -1)
  message(FATAL_ERROR "foxglove_scene.idl contains the raw-string delimiter )foxglove_idl\"")
endif()
configure_file(foxglove_idl_text.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/foxglove_idl_text.hpp
               @ONLY)

add_library(kudaku_foxglove STATIC
  cdr_stream.cpp
  messages.cpp
  scene_builder.cpp
  scene_options_cli.cpp)
# Headers as "foxglove/<name>.hpp".
target_include_directories(kudaku_foxglove PUBLIC ${PROJECT_SOURCE_DIR}/client_examples
                           PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(kudaku_foxglove PUBLIC kudaku_dds kudaku_idl kudaku_client_common)
target_compile_features(kudaku_foxglove PUBLIC cxx_std_20)

# Pictures of the derived channels from a recording, drawn by kudaku_render (docs/foxglove.md).
add_library(kudaku_foxglove_picture STATIC scene_picture.cpp)
target_link_libraries(kudaku_foxglove_picture PUBLIC kudaku_foxglove kudaku_render kudaku_mcap)
add_executable(kudaku-scene-png scene_png.cpp)
target_link_libraries(kudaku-scene-png PRIVATE kudaku_foxglove_picture CLI11::CLI11)
