# `scripts/package`: the Debian package rfsurvey_<version>_amd64.deb (CPack's DEB generator), with
# its runtime dependencies from dpkg-shlibdeps and the maintainer scripts in packaging/debian/.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME rfsurvey)
set(CPACK_PACKAGE_VERSION "${PROJECT_VERSION}")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "workbench and map server for robots that survey the WiFi of buildings")
set(CPACK_PACKAGE_DESCRIPTION
    "Ingests survey bundles, reconstructs the robot's path (wheel odometry, RGB-D odometry, DP-SLAM, QR
landmark pose graphs), builds WiFi fingerprint maps and serves them over HTTP with a web viewer.")
set(CPACK_PACKAGE_CONTACT "rfsurvey maintainers <rfsurvey@localhost>")
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# Besides the shared libraries: the postinst makes the service's user with adduser.
set(CPACK_DEBIAN_PACKAGE_DEPENDS "adduser")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    "${PROJECT_SOURCE_DIR}/packaging/debian/postinst" "${PROJECT_SOURCE_DIR}/packaging/debian/prerm"
    "${PROJECT_SOURCE_DIR}/packaging/debian/postrm" "${PROJECT_SOURCE_DIR}/packaging/debian/conffiles")
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION TRUE)
# Installed with DESTDIR under the prefix /usr, so that the config lands in /etc (InstallService.cmake).
set(CPACK_SET_DESTDIR ON)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES ON)
set(CPACK_PACKAGE_DIRECTORY "${PROJECT_BINARY_DIR}")
include(CPack)
