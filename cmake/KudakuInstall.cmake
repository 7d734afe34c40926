# What `cmake --install` and the Debian packages install (docs/deploy.md, "Installed layout").
#
#   <prefix>/bin/                       the server, the offline runner and the clients
#   <prefix>/share/kudaku/scenes/       the scenes (the installed server's scenes.dir)
#   <prefix>/share/kudaku/idl/          kudaku.idl, the DDS contract
#   <prefix>/share/kudaku/security/     make-identities.sh and the governance for DDS Security
#   <prefix>/share/kudaku/foxglove/     the Foxglove layout
#   <sysconfdir>/kudaku/                server.yaml (absolute paths into the prefix), the Cyclone
#                                       configurations (loopback, secure, LAN)
#   <prefix>/lib/systemd/system/        kudaku-server.service
#   <prefix>/share/doc/kudaku/          the documentation
#   dev: <libdir>/libkudaku_{idl,dds,client_common,mcap}.a, <includedir>/kudaku/,
#        <libdir>/cmake/kudaku/ (find_package(kudaku): kudaku::idl, kudaku::dds,
#        kudaku::client, kudaku::mcap), <libdir>/pkgconfig/kudaku.pc
#
# <sysconfdir> is /etc for the prefix /usr, /etc/opt/NAME for /opt/NAME and <prefix>/etc
# otherwise; the programs compute it the same way from their own path
# (server/common/install_dirs.cpp), so the tree works from any prefix. The files that name the
# prefix (server.yaml, the unit, kudaku.pc) are written at install time, for the prefix that
# install uses (cmake --install --prefix DIR, or /usr when CPack builds the .deb).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(KUDAKU_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/kudaku)
set(KUDAKU_INSTALL_DATADIR ${CMAKE_INSTALL_DATADIR}/kudaku)
set(KUDAKU_INSTALL_INCLUDEDIR ${CMAKE_INSTALL_INCLUDEDIR}/kudaku)

# ---- Programs (component runtime: package kudaku) -------------------------------------------
set(kudaku_programs kudaku-server kudaku-sim kudaku-tool kudaku-record kudaku-replay
    kudaku-latency kudaku-snapshot kudaku-bridge kudaku-scene-png kudaku-view)
foreach(program ${kudaku_programs})
  if(TARGET ${program})
    install(TARGETS ${program} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)
  endif()
endforeach()

install(DIRECTORY ${PROJECT_SOURCE_DIR}/config/scenes DESTINATION ${KUDAKU_INSTALL_DATADIR}
        COMPONENT runtime FILES_MATCHING PATTERN "*.yaml")
install(FILES ${PROJECT_SOURCE_DIR}/idl/kudaku.idl DESTINATION ${KUDAKU_INSTALL_DATADIR}/idl
        COMPONENT runtime)
install(PROGRAMS ${PROJECT_SOURCE_DIR}/scripts/security/make-identities.sh
        DESTINATION ${KUDAKU_INSTALL_DATADIR}/security COMPONENT runtime)
install(FILES ${PROJECT_SOURCE_DIR}/scripts/security/governance.xml
        DESTINATION ${KUDAKU_INSTALL_DATADIR}/security COMPONENT runtime)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/config/foxglove DESTINATION ${KUDAKU_INSTALL_DATADIR}
        COMPONENT runtime)
install(FILES ${PROJECT_SOURCE_DIR}/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT runtime)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR}/docs
        COMPONENT runtime FILES_MATCHING PATTERN "*.md")

# ---- Libraries for clients and device drivers (component dev: package kudaku-dev) -----------
# (Without the clients, KUDAKU_BUILD_CLIENTS=OFF, there is no client library: no dev part.)
if(TARGET kudaku_client_common)
set(kudaku_exported kudaku_idl kudaku_dds kudaku_client_common kudaku_mcap)
set_target_properties(kudaku_idl PROPERTIES EXPORT_NAME idl)
set_target_properties(kudaku_dds PROPERTIES EXPORT_NAME dds)
set_target_properties(kudaku_client_common PROPERTIES EXPORT_NAME client)
set_target_properties(kudaku_mcap PROPERTIES EXPORT_NAME mcap)
install(TARGETS ${kudaku_exported} EXPORT kudakuTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev
        INCLUDES DESTINATION ${KUDAKU_INSTALL_INCLUDEDIR})
install(FILES ${PROJECT_BINARY_DIR}/idl/kudaku.h DESTINATION ${KUDAKU_INSTALL_INCLUDEDIR}
        COMPONENT dev)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/server/dds/ DESTINATION ${KUDAKU_INSTALL_INCLUDEDIR}/dds
        COMPONENT dev FILES_MATCHING PATTERN "*.hpp")
install(DIRECTORY ${PROJECT_SOURCE_DIR}/client_examples/common/include/kudaku_client
        DESTINATION ${KUDAKU_INSTALL_INCLUDEDIR} COMPONENT dev FILES_MATCHING PATTERN "*.hpp")
install(DIRECTORY ${PROJECT_SOURCE_DIR}/server/mcap/include/mcap
        DESTINATION ${KUDAKU_INSTALL_INCLUDEDIR} COMPONENT dev FILES_MATCHING PATTERN "*.hpp")
install(EXPORT kudakuTargets NAMESPACE kudaku:: DESTINATION ${KUDAKU_INSTALL_CMAKEDIR}
        COMPONENT dev)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/kudakuConfig.cmake.in
  ${PROJECT_BINARY_DIR}/cmake/kudakuConfig.cmake
  INSTALL_DESTINATION ${KUDAKU_INSTALL_CMAKEDIR}
  PATH_VARS KUDAKU_INSTALL_DATADIR KUDAKU_INSTALL_INCLUDEDIR)
# 0.x: a driver built against 0.1 works with 0.1.y, not with 0.2 (the contract may change).
write_basic_package_version_file(${PROJECT_BINARY_DIR}/cmake/kudakuConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/cmake/kudakuConfig.cmake
        ${PROJECT_BINARY_DIR}/cmake/kudakuConfigVersion.cmake
        DESTINATION ${KUDAKU_INSTALL_CMAKEDIR} COMPONENT dev)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/client_examples/driver_template
        DESTINATION ${KUDAKU_INSTALL_DATADIR}/examples COMPONENT dev)
else()
  message(STATUS "KUDAKU_BUILD_CLIENTS=OFF: the libraries for clients (kudaku-dev) are not installed")
endif()

# ---- Files that name the install prefix, written at install time -----------------------------
foreach(component runtime dev)
  install(CODE "
    set(KUDAKU_GENERATE ${component})
    set(KUDAKU_SOURCE_DIR \"${PROJECT_SOURCE_DIR}\")
    set(KUDAKU_BINARY_DIR \"${PROJECT_BINARY_DIR}\")
    set(KUDAKU_VERSION \"${PROJECT_VERSION}\")
    set(KUDAKU_BINDIR \"${CMAKE_INSTALL_BINDIR}\")
    set(KUDAKU_LIBDIR \"${CMAKE_INSTALL_LIBDIR}\")
    set(KUDAKU_INCLUDEDIR \"${KUDAKU_INSTALL_INCLUDEDIR}\")
    set(KUDAKU_DATADIR \"${KUDAKU_INSTALL_DATADIR}\")
    set(KUDAKU_DOCDIR \"${CMAKE_INSTALL_DOCDIR}\")
    include(\"${PROJECT_SOURCE_DIR}/cmake/install_generated.cmake\")"
    COMPONENT ${component})
endforeach()

include(${PROJECT_SOURCE_DIR}/cmake/KudakuPackage.cmake)
