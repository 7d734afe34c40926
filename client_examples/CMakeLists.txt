# Client programs: one folder per program, each small, each using the DDS contract (kudaku_idl),
# the RAII layer (kudaku_dds) and the thin shared helpers in common/. Clients never link the
# physics core (ARCHITECTURE.md, "Dependencies point inward").
find_package(spdlog REQUIRED)

add_subdirectory(common)
# The derived scene channels in Foxglove's schemas (kudaku-record, kudaku-bridge).
add_subdirectory(foxglove)
# The closed-loop hand and device model (kudaku-tool --hand, tools/haptics).
add_subdirectory(hand)
add_subdirectory(tool)
add_subdirectory(recorder)
# Live topics and the derived scene channels for Foxglove (websocketpp + asio).
add_subdirectory(bridge)
add_subdirectory(replay)
# Headless PNG snapshots (cairo via kudaku_render; no display needed).
add_subdirectory(snapshot)
# Pose-to-force latency and loop figures against a live server (docs/latency.md).
add_subdirectory(latency)

# The live viewer needs GLFW and OpenGL (scripts/packages.txt: libglfw3-dev, libgl-dev); without
# them the other clients still build.
find_package(glfw3 3.3 QUIET)
set(OpenGL_GL_PREFERENCE GLVND)
find_package(OpenGL QUIET)
if(glfw3_FOUND AND OpenGL_FOUND)
  add_subdirectory(viewer)
else()
  message(STATUS "kudaku-view skipped: GLFW 3.3 or OpenGL not found (install libglfw3-dev libgl-dev)")
endif()
