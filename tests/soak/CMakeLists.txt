# tests/soak: scripts/soak.sh MINUTES as a ctest test (60 s in CI), and kudaku-server-probed: the
# server with a count of its tick thread's heap calls (tick_probe.cpp + tests/dds/alloc_probe.cpp),
# which the soak runs so that "zero heap calls in the tick" is a measurement, not a claim. The
# 60 s run is strict (--heap strict): one heap call of the tick thread after the warm-up fails it.
# The tick writes nothing through Cyclone itself (the output thread does, docs/safety.md, "Heap
# calls in the tick"), so nothing on its path can run short by chance; the output, publisher and
# control plane threads' heap calls are reported.
add_executable(kudaku-server-probed ${PROJECT_SOURCE_DIR}/server/app/kudaku_server.cpp tick_probe.cpp
               ${PROJECT_SOURCE_DIR}/tests/dds/alloc_probe.cpp)
target_include_directories(kudaku-server-probed PRIVATE ${PROJECT_SOURCE_DIR}/tests/dds)
target_link_libraries(kudaku-server-probed PRIVATE kudaku_server_loop CLI11::CLI11)
# Every function name in backtraces (KUDAKU_ALLOC_PROBE_TRACE=1).
target_link_options(kudaku-server-probed PRIVATE -rdynamic)

add_test(NAME Soak.SixtySecondsOfTheDemoWithBodyStateEveryTick
         COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/soak.sh 1 --heap strict
                 --out ${CMAKE_CURRENT_BINARY_DIR}/soak60)
set_tests_properties(Soak.SixtySecondsOfTheDemoWithBodyStateEveryTick PROPERTIES
  RUN_SERIAL TRUE TIMEOUT 300
  ENVIRONMENT "KUDAKU_BUILD_DIR=${CMAKE_BINARY_DIR};KUDAKU_DOMAIN=167")
