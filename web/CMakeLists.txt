# The web viewer as the server serves it, in the build tree:
#   build/web/app/              the viewer's own files (a link to web/app/, so edits show at once)
#   build/web/vendor/leaflet/   Leaflet's dist/ files, from npm at the version package-lock.json pins
# Building rfsurvey builds this, so the first build already serves a whole viewer; `cmake --install`
# copies the same layout to share/rfsurvey/web.

option(RFS_WEB_ASSETS "Fetch the viewer's third-party files (Leaflet) with npm at build time" ON)

set(web_build "${PROJECT_BINARY_DIR}/web")
file(MAKE_DIRECTORY "${web_build}")
file(CREATE_LINK "${CMAKE_CURRENT_SOURCE_DIR}/app" "${web_build}/app" SYMBOLIC)

if(NOT RFS_WEB_ASSETS)
  message(STATUS "web: RFS_WEB_ASSETS is OFF: the viewer's /web/vendor/ files answer 404")
  add_custom_target(web_assets)
  return()
endif()

find_program(NPM_PROGRAM npm)
if(NOT NPM_PROGRAM)
  message(FATAL_ERROR "web: npm is needed to fetch Leaflet for the web viewer (scripts/install-deps "
                      "installs it); configure with -DRFS_WEB_ASSETS=OFF to build without the viewer's "
                      "third-party files")
endif()

# npm ci in a folder of the build tree (the source tree stays clean), then Leaflet's dist/ copied
# under vendor/. The stamp names the lock file's hash so that a new pin refetches.
set(npm_dir "${web_build}/npm")
file(SHA256 "${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json" lock_sha256)
set(stamp "${web_build}/vendor/.leaflet-${lock_sha256}")
add_custom_command(
  OUTPUT "${stamp}"
  COMMAND "${CMAKE_COMMAND}" -E rm -rf "${npm_dir}" "${web_build}/vendor"
  COMMAND "${CMAKE_COMMAND}" -E make_directory "${npm_dir}"
  COMMAND "${CMAKE_COMMAND}" -E copy "${CMAKE_CURRENT_SOURCE_DIR}/package.json"
          "${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json" "${npm_dir}/"
  COMMAND "${NPM_PROGRAM}" ci --prefix "${npm_dir}" --no-audit --no-fund --ignore-scripts
          --prefer-offline --loglevel=error
  COMMAND "${CMAKE_COMMAND}" -E copy_directory "${npm_dir}/node_modules/leaflet/dist"
          "${web_build}/vendor/leaflet"
  COMMAND "${CMAKE_COMMAND}" -E copy "${npm_dir}/node_modules/leaflet/LICENSE"
          "${web_build}/vendor/leaflet/LICENSE"
  COMMAND "${CMAKE_COMMAND}" -E touch "${stamp}"
  DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/package.json" "${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json"
  COMMENT "web: npm ci (Leaflet for the viewer)"
  VERBATIM)
add_custom_target(web_assets ALL DEPENDS "${stamp}")
