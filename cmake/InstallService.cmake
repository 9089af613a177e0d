# Run at install time (install(SCRIPT)): the config under SYSCONFDIR and the systemd units, with the
# paths of this install. CMAKE_INSTALL_PREFIX is the install-time prefix; file(INSTALL) adds DESTDIR.
if(CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  set(RFS_SYSCONFDIR "/etc")
else()
  set(RFS_SYSCONFDIR "${CMAKE_INSTALL_PREFIX}/etc")
endif()
set(RFS_BINDIR "${CMAKE_INSTALL_PREFIX}/${RFS_INSTALL_BINDIR}")
set(RFS_DOCDIR "${CMAKE_INSTALL_PREFIX}/${RFS_INSTALL_DOCDIR}")

# An operator's serve.toml stays (dpkg keeps the package's as a conffile).
if(NOT EXISTS "$ENV{DESTDIR}${RFS_SYSCONFDIR}/rfsurvey/serve.toml")
  file(INSTALL "${RFS_BINARY_DIR}/packaging/serve.toml" DESTINATION "${RFS_SYSCONFDIR}/rfsurvey")
endif()
foreach(unit rfsurvey.service rfsurvey@.service)
  configure_file("${RFS_SOURCE_DIR}/packaging/${unit}.in" "${RFS_BINARY_DIR}/packaging/${unit}" @ONLY)
  file(INSTALL "${RFS_BINARY_DIR}/packaging/${unit}"
       DESTINATION "${CMAKE_INSTALL_PREFIX}/lib/systemd/system")
endforeach()
