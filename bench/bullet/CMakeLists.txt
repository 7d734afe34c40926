# bench_bullet: kudaku against Bullet's soft body on the identical lattice (docs/performance.md,
# "Against Bullet's soft body"). Optional: built only when Bullet (Debian libbullet-dev) is found.
# bench_bullet links Bullet as Debian ships it (single precision); bench_bullet_f64 the same
# program against Bullet's double-precision libraries, when those are present too.
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(BULLET QUIET IMPORTED_TARGET bullet)
  pkg_check_modules(BULLET_F64 QUIET IMPORTED_TARGET bullet-float64)
endif()
if(NOT BULLET_FOUND)
  message(STATUS "Bullet not found (libbullet-dev): bench_bullet is not built")
  return()
endif()
message(STATUS "Bullet ${BULLET_VERSION} found: building bench_bullet")

add_executable(bench_bullet bench_bullet.cpp)
target_link_libraries(bench_bullet PRIVATE kudaku_core benchmark::benchmark PkgConfig::BULLET)
# Bullet's headers (inlined templates) warn under the project's warnings; those are not ours.
target_compile_options(bench_bullet PRIVATE -Wno-unused-parameter -Wno-unused-variable
                       -Wno-maybe-uninitialized)

if(BULLET_F64_FOUND)
  add_executable(bench_bullet_f64 bench_bullet.cpp)
  target_link_libraries(bench_bullet_f64 PRIVATE kudaku_core benchmark::benchmark
                        PkgConfig::BULLET_F64)
  target_compile_options(bench_bullet_f64 PRIVATE -Wno-unused-parameter -Wno-unused-variable
                       -Wno-maybe-uninitialized)
endif()
