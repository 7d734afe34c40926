# kudaku-bridge: kudaku's topics and the derived scene channels over the Foxglove WebSocket
# protocol (docs/foxglove.md). websocketpp on standalone asio (Debian: libwebsocketpp-dev,
# libasio-dev, both header-only). The protocol and the bridge are a library so tests/bridge can
# test them without the program.
find_package(websocketpp REQUIRED)
find_package(Threads REQUIRED)
find_path(KUDAKU_ASIO_INCLUDE asio.hpp REQUIRED)

# websocketpp 0.8 does not compile as C++20: its one user, ws_server.cpp, is a C++17 library
# with a plain-types interface.
add_library(kudaku_ws_server STATIC ws_server.cpp)
target_include_directories(kudaku_ws_server PUBLIC ${PROJECT_SOURCE_DIR}/client_examples
                           PRIVATE ${WEBSOCKETPP_INCLUDE_DIR} ${KUDAKU_ASIO_INCLUDE})
target_link_libraries(kudaku_ws_server PRIVATE Threads::Threads)
set_target_properties(kudaku_ws_server PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON)

add_library(kudaku_bridge_lib STATIC bridge.cpp ws_protocol.cpp)
# Headers as "bridge/<name>.hpp".
target_include_directories(kudaku_bridge_lib PUBLIC ${PROJECT_SOURCE_DIR}/client_examples)
target_link_libraries(kudaku_bridge_lib PUBLIC kudaku_foxglove kudaku_recorder_lib kudaku_dds
                      PRIVATE kudaku_ws_server nlohmann_json::nlohmann_json Threads::Threads)
target_compile_features(kudaku_bridge_lib PUBLIC cxx_std_20)

add_executable(kudaku-bridge main.cpp)
target_link_libraries(kudaku-bridge PRIVATE kudaku_bridge_lib kudaku_client_common CLI11::CLI11
                      nlohmann_json::nlohmann_json)
