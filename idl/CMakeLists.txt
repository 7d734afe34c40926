# The DDS contract: kudaku.idl -> C types and CDR topic descriptors in one static library,
# kudaku_idl, that the server and every client link (docs/protocol.md).
#
# GLOBAL: the imported CycloneDDS targets are then visible to every directory (server/dds,
# tests, client_examples) without each repeating the lookup.
find_package(CycloneDDS REQUIRED GLOBAL)

# idlc_generate (0.10) makes an INTERFACE target whose generated .c would be compiled into every
# consumer, so a program linking two of them would hold the descriptors twice. Use it for the
# generation rule only and compile the output once, here.
idlc_generate(TARGET kudaku_idl_generated
  FILES ${CMAKE_CURRENT_SOURCE_DIR}/kudaku.idl)

add_library(kudaku_idl STATIC ${CMAKE_CURRENT_BINARY_DIR}/kudaku.c)
add_dependencies(kudaku_idl kudaku_idl_generated_generate)
# Installed as include/kudaku/kudaku.h (cmake/KudakuInstall.cmake).
target_include_directories(kudaku_idl PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}>)
target_link_libraries(kudaku_idl PUBLIC CycloneDDS::ddsc)
# Position independent so that a client may link it into a shared library (bindings, plugins).
set_target_properties(kudaku_idl PROPERTIES POSITION_INDEPENDENT_CODE ON)
