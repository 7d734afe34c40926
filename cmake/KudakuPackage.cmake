# The Debian packages (docs/deploy.md, "The Debian packages"), built from a configured and built
# tree with one command:
#   cpack --config build/CPackConfig.cmake -B build/packages
# kudaku      the programs, server.yaml and the Cyclone configurations in /etc/kudaku
#             (conffiles), the scenes, the IDL, the systemd unit and its user
# kudaku-dev  the libraries for clients and device drivers: headers, CMake package, pkg-config,
#             the driver template
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME kudaku)
set(CPACK_PACKAGE_VENDOR "kudaku")
set(CPACK_PACKAGE_CONTACT "kudaku maintainers <kudaku@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "haptic-rate real-time simulation of elasto-visco-plastic bodies that dent, crack and break")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
# Install with DESTDIR into the prefix /usr, so that the install code sees /usr and puts the
# configuration in /etc (cmake/install_generated.cmake), whatever CMAKE_INSTALL_PREFIX the build
# was configured with.
set(CPACK_SET_DESTDIR ON)
set(CPACK_INSTALL_PREFIX /usr)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
# Programs without their debug information (the build tree keeps it).
set(CPACK_STRIP_FILES ON)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL runtime dev)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
# dpkg-shlibdeps works out the shared libraries the programs need (Cyclone DDS, yaml-cpp, ...).
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)

set(CPACK_DEBIAN_RUNTIME_PACKAGE_NAME kudaku)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_DEPENDS "passwd")
set(CPACK_DEBIAN_RUNTIME_DESCRIPTION
    "haptic-rate real-time simulation server and its tools
 kudaku-server steps lattice bodies that dent, crack, crush or shatter at 1 kHz under a haptic
 tool, over Cyclone DDS; with the offline runner, the tool client, the recorder, replay,
 latency probe, snapshot renderer, Foxglove bridge and viewer, and a systemd unit.")
set(CPACK_DEBIAN_RUNTIME_PACKAGE_CONTROL_EXTRA
    ${PROJECT_SOURCE_DIR}/cmake/debian/conffiles
    ${PROJECT_SOURCE_DIR}/cmake/debian/postinst
    ${PROJECT_SOURCE_DIR}/cmake/debian/prerm
    ${PROJECT_SOURCE_DIR}/cmake/debian/postrm)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_CONTROL_STRICT_PERMISSION ON)

set(CPACK_DEBIAN_DEV_PACKAGE_NAME kudaku-dev)
set(CPACK_DEBIAN_DEV_PACKAGE_SECTION libdevel)
set(CPACK_DEBIAN_DEV_PACKAGE_DEPENDS
    "kudaku (= ${PROJECT_VERSION}), cyclonedds-dev, libspdlog-dev, libcli11-dev, libzstd-dev, liblz4-dev")
set(CPACK_DEBIAN_DEV_PACKAGE_RECOMMENDS "cmake, pkg-config, g++")
set(CPACK_DEBIAN_DEV_DESCRIPTION
    "kudaku's DDS contract and client libraries, for device drivers
 The generated IDL types (kudaku::idl), the Cyclone DDS RAII layer (kudaku::dds) and the client
 helpers (kudaku::client) as static libraries with headers, a CMake package
 (find_package(kudaku)), a pkg-config file and a 1 kHz device driver template.")

include(CPack)
