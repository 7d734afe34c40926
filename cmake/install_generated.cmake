# Run by `cmake --install` (and CPack) through install(CODE) in cmake/KudakuInstall.cmake: writes
# the files that name the install prefix, for the prefix this install uses, and installs them.
#   runtime: <sysconfdir>/kudaku/server.yaml (absolute paths to the installed scenes), the
#            Cyclone configurations, <prefix>/lib/systemd/system/kudaku-server.service
#   dev:     <libdir>/pkgconfig/kudaku.pc
# The sysconfdir rule is the programs' own (server/common/install_dirs.cpp, sysconf_dir_of).
get_filename_component(prefix "${CMAKE_INSTALL_PREFIX}" ABSOLUTE)
string(REGEX REPLACE "/+$" "" prefix "${prefix}")
if(prefix STREQUAL "/usr")
  set(etc "/etc")
elseif(prefix MATCHES "^/opt/(.+)$")
  set(etc "/etc/opt/${CMAKE_MATCH_1}")
else()
  set(etc "${prefix}/etc")
endif()
set(data "${prefix}/${KUDAKU_DATADIR}")
string(MD5 tag "$ENV{DESTDIR}|${prefix}")
set(work "${KUDAKU_BINARY_DIR}/install-generated/${tag}")
file(MAKE_DIRECTORY "${work}")

if(KUDAKU_GENERATE STREQUAL "runtime")
  # server.yaml: the repository's, with its scene and scenes directory pointing at the installed
  # scenes; dds.config stays relative (the cyclonedds.xml beside it).
  file(READ "${KUDAKU_SOURCE_DIR}/config/server.yaml" yaml)
  string(REGEX REPLACE "\nscene: scenes/([^ \n]+) +#[^\n]*"
         "\nscene: ${data}/scenes/\\1  # the installed scenes" yaml "${yaml}")
  string(REGEX REPLACE "\n  dir: scenes +#[^\n]*"
         "\n  dir: ${data}/scenes  # what LOAD_SCENE may load: the installed scenes" yaml "${yaml}")
  string(FIND "${yaml}" "scene: ${data}/scenes/" has_scene)
  string(FIND "${yaml}" "dir: ${data}/scenes" has_dir)
  if(has_scene EQUAL -1 OR has_dir EQUAL -1)
    message(FATAL_ERROR "config/server.yaml: its 'scene: scenes/...' or 'scenes: dir: scenes' "
                        "line changed form; cmake/install_generated.cmake cannot point them at "
                        "${data}/scenes")
  endif()
  string(REPLACE "# kudaku-server's configuration (docs/server.md, \"Configuration\")."
         "# kudaku-server's configuration, installed (docs/deploy.md; docs/server.md, \"Configuration\")."
         yaml "${yaml}")
  file(WRITE "${work}/server.yaml" "${yaml}")
  file(INSTALL DESTINATION "${etc}/kudaku" TYPE FILE FILES
       "${work}/server.yaml"
       "${KUDAKU_SOURCE_DIR}/config/cyclonedds.xml"
       "${KUDAKU_SOURCE_DIR}/config/cyclonedds-secure.xml"
       "${KUDAKU_SOURCE_DIR}/config/cyclonedds-lan.xml"
       "${KUDAKU_SOURCE_DIR}/config/cyclonedds-security.xml")

  set(KUDAKU_SERVER_BIN "${prefix}/${KUDAKU_BINDIR}/kudaku-server")
  set(KUDAKU_ETC "${etc}/kudaku")
  set(KUDAKU_DOC "${prefix}/${KUDAKU_DOCDIR}")
  configure_file("${KUDAKU_SOURCE_DIR}/config/systemd/kudaku-server.service.in"
                 "${work}/kudaku-server.service" @ONLY)
  file(INSTALL DESTINATION "${prefix}/lib/systemd/system" TYPE FILE FILES
       "${work}/kudaku-server.service")
  configure_file("${KUDAKU_SOURCE_DIR}/config/systemd/kudaku.sysusers.in"
                 "${work}/kudaku.conf" @ONLY)
  file(INSTALL DESTINATION "${prefix}/lib/sysusers.d" TYPE FILE FILES "${work}/kudaku.conf")
elseif(KUDAKU_GENERATE STREQUAL "dev")
  set(KUDAKU_PREFIX "${prefix}")
  configure_file("${KUDAKU_SOURCE_DIR}/cmake/kudaku.pc.in" "${work}/kudaku.pc" @ONLY)
  file(INSTALL DESTINATION "${prefix}/${KUDAKU_LIBDIR}/pkgconfig" TYPE FILE FILES
       "${work}/kudaku.pc")
endif()
