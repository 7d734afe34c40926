# kudaku-record: records kudaku's topics into MCAP (docs/recording.md). The MCAP writer and the
# recording loop are a library so tests/recording can test them without the program.

# idl/kudaku.idl embedded as a string: the data of every Schema record (encoding omgidl).
set(KUDAKU_IDL_FILE ${PROJECT_SOURCE_DIR}/idl/kudaku.idl)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${KUDAKU_IDL_FILE})
file(READ ${KUDAKU_IDL_FILE} KUDAKU_IDL_TEXT)
string(FIND "${KUDAKU_IDL_TEXT}" ")kudaku_idl\"" KUDAKU_IDL_DELIM_POS)
if(NOT KUDAKU_IDL_DELIM_POS EQUAL -1)
  message(FATAL_ERROR "idl/kudaku.idl contains the raw-string delimiter )kudaku_idl\"")
endif()
configure_file(kudaku_idl_text.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/kudaku_idl_text.hpp
               @ONLY)

add_library(kudaku_recorder_lib STATIC
  foxglove_scene.cpp
  mcap_writer.cpp
  recorder.cpp
  tick_gaps.cpp)
# Headers as "recorder/<name>.hpp".
target_include_directories(kudaku_recorder_lib PUBLIC ${PROJECT_SOURCE_DIR}/client_examples
                           PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(kudaku_recorder_lib PUBLIC kudaku_dds kudaku_idl kudaku_client_common
                      kudaku_foxglove)
target_compile_features(kudaku_recorder_lib PUBLIC cxx_std_20)

add_executable(kudaku-record main.cpp)
target_link_libraries(kudaku-record PRIVATE kudaku_recorder_lib kudaku_client_common
                      CLI11::CLI11)
