# Cross-module tests: the CLI binary, the repository checks.

# Running the binary, and a simulated survey ingested with it.
add_library(rfs_cli_testing STATIC testing/run_command.cc testing/sim_ingest.cc)
target_link_libraries(rfs_cli_testing PUBLIC rfs::sim rfs::core rfs_testing
  PRIVATE rfs_warnings)
target_include_directories(rfs_cli_testing PUBLIC ${PROJECT_SOURCE_DIR})

rfs_add_tests(cli_test
  SOURCES cli_test.cc
  DEPS rfs_cli_testing rfs::core)
add_dependencies(cli_test rfsurvey)

rfs_add_tests(run_cli_test
  SOURCES run_cli_test.cc
  DEPS rfs_cli_testing rfs::ingest rfs_ingest_testing)
add_dependencies(run_cli_test rfsurvey)

rfs_add_tests(fingerprint_cli_test
  SOURCES fingerprint_cli_test.cc
  DEPS rfs_cli_testing rfs::server)
add_dependencies(fingerprint_cli_test rfsurvey)

# The *+qr variants, export graph and export geojson on simulated surveys.
# One ctest for the binary, not one per TEST: its tests share two simulated
# surveys and their runs, made once per process.
if(RFS_BUILD_TESTS)
  add_executable(qr_variants_test qr_variants_test.cc)
  target_link_libraries(qr_variants_test PRIVATE rfs_cli_testing rfs::sim rfs::slam
    rfs::storage rfs_testing GTest::gtest GTest::gmock GTest::gtest_main
    rfs_warnings)
  add_test(NAME qr_variants_test COMMAND qr_variants_test)
  set_tests_properties(qr_variants_test PROPERTIES LABELS long)
  add_dependencies(qr_variants_test rfsurvey)
endif()

# The rgbd variant through the run job on a simulated survey.
rfs_add_tests(run_rgbd_test
  SOURCES run_rgbd_test.cc
  DEPS rfs_cli_testing rfs::sim rfs::storage)
add_dependencies(run_rgbd_test rfsurvey)

rfs_add_tests(demo_test
  SOURCES demo_test.cc
  DEPS rfs_cli_testing rfs::core
  LABEL long TIMEOUT 900)
add_dependencies(demo_test rfsurvey)

rfs_add_tests(ingest_crash_test
  SOURCES ingest_crash_test.cc
  DEPS rfs_cli_testing rfs::ingest rfs_ingest_testing)
add_dependencies(ingest_crash_test rfsurvey)

rfs_add_tests(manifest_schema_test
  SOURCES manifest_schema_test.cc
  DEPS rfs_cli_testing rfs::ingest rfs_ingest_testing)

# The server: the API and the tus protocol in this process, uploads
# through a cutting proxy, a killed and restarted server, and the stock
# tus-js-client. Helpers in testing/ start servers and proxies.
add_library(rfs_server_testing STATIC
  testing/cutting_proxy.cc
  testing/server_fixture.cc
  testing/server_process.cc)
target_link_libraries(rfs_server_testing
  PUBLIC rfs::server rfs_testing rfs_ingest_testing rfs_cli_testing
  PRIVATE rfs_warnings)

rfs_add_tests(server_api_test
  SOURCES server_api_test.cc tus_protocol_test.cc
  DEPS rfs_server_testing OpenSSL::Crypto)

rfs_add_tests(fingerprint_api_test
  SOURCES fingerprint_api_test.cc
  DEPS rfs_server_testing rfs_fingerprint_testing)

rfs_add_tests(upload_test
  SOURCES upload_test.cc
  DEPS rfs_server_testing)
add_dependencies(upload_test rfsurvey)

# Hostile clients against a real `rfsurvey serve`, and a minute's soak of
# /locate load mixed with them.
rfs_add_tests(hostile_requests_test
  SOURCES hostile_requests_test.cc
  DEPS rfs_server_testing rfs_server_seed rfs_http_testing)
add_dependencies(hostile_requests_test rfsurvey)

rfs_add_tests(locate_soak_test
  SOURCES locate_soak_test.cc
  DEPS rfs_server_testing rfs_server_seed rfs_http_testing
  LABEL long TIMEOUT 300)
add_dependencies(locate_soak_test rfsurvey)

# The CLI and the server on PostgreSQL and S3 (Swift), real servers started
# once per process by the test: one ctest for the binary.
if(RFS_BUILD_TESTS)
  add_executable(shared_stores_test shared_stores_test.cc)
  target_link_libraries(shared_stores_test PRIVATE rfs_server_testing
    rfs_storage_testing rfs_ingest_testing rfs_testing GTest::gtest GTest::gmock GTest::gtest_main
    rfs_warnings)
  add_dependencies(shared_stores_test rfsurvey)
  add_test(NAME shared_stores_test COMMAND shared_stores_test)
  set_tests_properties(shared_stores_test PROPERTIES TIMEOUT 900)
endif()

rfs_add_tests(server_process_test
  SOURCES server_process_test.cc
  DEPS rfs_server_testing)
add_dependencies(server_process_test rfsurvey)

# `cmake --install` into a temporary prefix and the Debian package (CPack) extracted with dpkg-deb,
# each run from another directory.
rfs_add_tests(install_test
  SOURCES install_test.cc
  DEPS rfs_server_testing)
add_dependencies(install_test rfsurvey rfsurvey_example_config web_assets)
target_compile_definitions(install_test PRIVATE
  RFS_CMAKE_COMMAND="${CMAKE_COMMAND}" RFS_CPACK_COMMAND="${CMAKE_CPACK_COMMAND}"
  RFS_BUILD_DIR="${PROJECT_BINARY_DIR}" RFS_VERSION="${PROJECT_VERSION}")

# serve as systemd runs it: a config file, sd_notify, SIGHUP, SIGTERM; the example config.
rfs_add_tests(service_test
  SOURCES service_test.cc
  DEPS rfs_server_testing)
add_dependencies(service_test rfsurvey rfsurvey_example_config)

# rfsurvey backup / restore, taken while an ingest writes; schema upgrades and refusals.
rfs_add_tests(backup_test
  SOURCES backup_test.cc
  DEPS rfs_server_testing)
add_dependencies(backup_test rfsurvey)

# tus-js-client from npm (tests/tus-js/package-lock.json); scripts/test runs
# `npm ci` there when node_modules is missing, and the test skips without it.
rfs_add_tests(tus_js_test
  SOURCES tus_js_test.cc
  DEPS rfs_server_testing)

# The web viewer's routes: tiles, GeoJSON, frames, fingerprint
# and locate routes, the viewer's files.
rfs_add_tests(viewer_api_test
  SOURCES viewer_api_test.cc
  DEPS rfs_server_testing rfs::sim)
add_dependencies(viewer_api_test web_assets)

# The viewer in Debian's headless chromium through playwright-core
# (tests/browser/package-lock.json; scripts/test runs `npm ci` there, and the
# test skips without it). Leaflet comes from the build (web/CMakeLists.txt).
rfs_add_tests(browser_test
  SOURCES browser_test.cc
  DEPS rfs_server_testing rfs_tiles_testing)
add_dependencies(browser_test rfsurvey web_assets)
target_compile_definitions(browser_test PRIVATE
  RFS_TEST_BINARY_DIR="${CMAKE_CURRENT_BINARY_DIR}")

find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME check_includes_test
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_includes_test.py
                 ${PROJECT_SOURCE_DIR}/scripts/check-includes)

# The fuzz targets: the bundle parsers, and the server's request handling from raw bytes. GCC
# builds replay each over its seeds plus deterministic mutations in every test run; scripts/fuzz
# builds them with clang's libFuzzer (RFS_FUZZ=ON).
if(RFS_FUZZ)
  add_executable(bundle_fuzz fuzz/bundle_fuzz.cc)
  target_link_libraries(bundle_fuzz PRIVATE rfs::ingest rfs_ingest_testing)
  target_link_options(bundle_fuzz PRIVATE -fsanitize=fuzzer)
  add_executable(http_fuzz fuzz/http_fuzz.cc)
  target_link_libraries(http_fuzz PRIVATE rfs::server rfs_server_seed)
  target_link_options(http_fuzz PRIVATE -fsanitize=fuzzer)
else()
  add_executable(bundle_fuzz_replay fuzz/bundle_fuzz.cc fuzz/replay_main.cc)
  target_link_libraries(bundle_fuzz_replay PRIVATE rfs::ingest rfs_ingest_testing rfs_warnings)
  add_test(NAME bundle_fuzz_replay
           COMMAND bundle_fuzz_replay ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/seeds 1000)
  add_executable(http_fuzz_replay fuzz/http_fuzz.cc fuzz/replay_main.cc)
  target_link_libraries(http_fuzz_replay PRIVATE rfs::server rfs_server_seed rfs_warnings)
  add_test(NAME http_fuzz_replay
           COMMAND http_fuzz_replay ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/http_seeds 1000)
endif()

# Variant dpslam through the binary on a short simulated survey.
rfs_add_tests(dpslam_cli_test
  SOURCES dpslam_cli_test.cc
  DEPS rfs_cli_testing rfs::sim)
add_dependencies(dpslam_cli_test rfsurvey)

# Every variant's digests and metrics on one simulated survey (tests/golden/).
rfs_add_tests(golden_test
  SOURCES golden_test.cc
  DEPS rfs_cli_testing rfs::storage
  TIMEOUT 1200)
add_dependencies(golden_test rfsurvey)
