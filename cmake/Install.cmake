# What `cmake --install build --prefix P` installs, and what the Debian package holds:
#   P/bin/rfsurvey
#   P/share/rfsurvey/web/{app,vendor}      the viewer, found by the binary relative to itself
#   P/share/doc/rfsurvey/                  README, docs/, examples/serve.toml, Leaflet's licence
#   SYSCONFDIR/rfsurvey/serve.toml         the config the service starts from (kept when present)
#   P/lib/systemd/system/rfsurvey.service, rfsurvey@.service
# SYSCONFDIR is /etc for the prefix /usr (the package) and P/etc otherwise, decided at install time
# because --prefix can change then.
include(GNUInstallDirs)
set(CMAKE_SKIP_INSTALL_ALL_DEPENDENCY TRUE)  # cpack and --install need only what is listed here.

install(TARGETS rfsurvey RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY "${PROJECT_SOURCE_DIR}/web/app/"
        DESTINATION "${CMAKE_INSTALL_DATADIR}/rfsurvey/web/app")
# Leaflet as the viewer loads it (no sources, no source maps).
install(DIRECTORY "${PROJECT_BINARY_DIR}/web/vendor/"
        DESTINATION "${CMAKE_INSTALL_DATADIR}/rfsurvey/web/vendor"
        PATTERN ".leaflet-*" EXCLUDE PATTERN "*.map" EXCLUDE PATTERN "leaflet-src*" EXCLUDE
        PATTERN "LICENSE" EXCLUDE)
install(FILES "${PROJECT_BINARY_DIR}/web/vendor/leaflet/LICENSE"
        DESTINATION "${CMAKE_INSTALL_DOCDIR}" RENAME leaflet.LICENSE)
file(GLOB doc_pages "${PROJECT_SOURCE_DIR}/docs/*.md")
install(FILES "${PROJECT_SOURCE_DIR}/README.md" ${doc_pages} "${PROJECT_SOURCE_DIR}/docs/openapi.yaml"
              "${PROJECT_SOURCE_DIR}/docs/manifest.schema.json" "${PROJECT_SOURCE_DIR}/docs/viewer.png"
        DESTINATION "${CMAKE_INSTALL_DOCDIR}")

# The example config, written by the binary just built from serve's own flags (one list of keys):
# every key with its default, the data directory set for the service.
set(RFS_EXAMPLE_CONFIG "${PROJECT_BINARY_DIR}/packaging/serve.toml")
add_custom_command(
  OUTPUT "${RFS_EXAMPLE_CONFIG}"
  COMMAND "${CMAKE_COMMAND}" -E make_directory "${PROJECT_BINARY_DIR}/packaging"
  COMMAND "${CMAKE_COMMAND}" -DBIN=$<TARGET_FILE:rfsurvey> -DOUT=${RFS_EXAMPLE_CONFIG}
          -P "${PROJECT_SOURCE_DIR}/cmake/ExampleConfig.cmake"
  DEPENDS rfsurvey "${PROJECT_SOURCE_DIR}/cmake/ExampleConfig.cmake"
  COMMENT "serve.toml: the example config from rfsurvey config example")
add_custom_target(rfsurvey_example_config ALL DEPENDS "${RFS_EXAMPLE_CONFIG}")
install(FILES "${RFS_EXAMPLE_CONFIG}" DESTINATION "${CMAKE_INSTALL_DOCDIR}/examples")

install(CODE "set(RFS_SOURCE_DIR \"${PROJECT_SOURCE_DIR}\")
set(RFS_BINARY_DIR \"${PROJECT_BINARY_DIR}\")
set(RFS_INSTALL_BINDIR \"${CMAKE_INSTALL_BINDIR}\")
set(RFS_INSTALL_DOCDIR \"${CMAKE_INSTALL_DOCDIR}\")")
install(SCRIPT "${PROJECT_SOURCE_DIR}/cmake/InstallService.cmake")
