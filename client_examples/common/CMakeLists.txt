# kudaku_client_common: what every client program needs and nothing more: the monotonic clock and
# absolute-deadline sleeping, small vector/quaternion math, statistics for summaries, stop-signal
# handling, the --domain / --dds-config options that open the DDS participant, the control
# request/reply client (kudaku-record --reset), the device's side of tool ownership and its phase
# lock (the server's tick grid and the adaptive lead, kudaku_client/phase_lock.hpp). The MCAP
# reader is kudaku_mcap (server/mcap), linked through this library.
# Headers are included as "kudaku_client/<name>.hpp" (distinct from server/'s "common/...").
add_library(kudaku_client_common STATIC
  clock.cpp
  control.cpp
  dds_options.cpp
  lead_controller.cpp
  output.cpp
  ownership.cpp
  phase_lock.cpp
  signals.cpp
  stats.cpp
  surface.cpp
  threads.cpp
  tick_grid.cpp)
# Installed as include/kudaku/kudaku_client/ (cmake/KudakuInstall.cmake).
target_include_directories(kudaku_client_common PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(kudaku_client_common PUBLIC kudaku_dds kudaku_idl kudaku_mcap CLI11::CLI11
                      PRIVATE spdlog::spdlog)
target_compile_features(kudaku_client_common PUBLIC cxx_std_20)
