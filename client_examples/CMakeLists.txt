# Client programs: one folder per program, each small, each using the DDS contract (kudaku_idl),
# the RAII layer (kudaku_dds) and the thin shared helpers in common/. Clients never link the
# physics core (ARCHITECTURE.md, "Dependencies point inward").
find_package(spdlog REQUIRED)

add_subdirectory(common)
add_subdirectory(tool)
add_subdirectory(recorder)
