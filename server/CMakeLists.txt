# libpng: the tiles' PNG codec (its simplified API).
find_package(PNG REQUIRED)

rfs_add_module(server
  SOURCES
    api/api.cc
    api/render.cc
    api/viewer_api.cc
    auth/auth.cc
    backup/backup.cc
    db_pool.cc
    http/connection.cc
    http/errors.cc
    http/front.cc
    http/http_server.cc
    http/json_text.cc
    http/metrics.cc
    http/params.cc
    http/ranges.cc
    http/request_head.cc
    http/transport.cc
    jobs/ingest_job.cc
    jobs/job_runner.cc
    fingerprints/fingerprint_api.cc
    fingerprints/fingerprint_job.cc
    fingerprints/fingerprint_routes.cc
    fingerprints/fingerprint_service.cc
    fingerprints/map_codec.cc
    periodic_task.cc
    runs/export.cc
    runs/geojson.cc
    runs/run_job.cc
    runs/survey_inputs.cc
    server.cc
    tiles/heatmap_options.cc
    tiles/heatmap_tiles.cc
    tiles/occupancy_tiles.cc
    tiles/png.cc
    tiles/tile_cache.cc
    tiles/tile_grid.cc
    tiles/tile_http.cc
    tus/internal/tus_internal.cc
    tus/tus_routes.cc
    tus/tus_service.cc
    upload/upload_client.cc
  PUBLIC_DEPS rfs::core rfs::storage rfs::ingest rfs::slam rfs::fingerprint
              httplib::httplib nlohmann_json::nlohmann_json spdlog::spdlog
  PRIVATE_DEPS fmt::fmt OpenSSL::SSL OpenSSL::Crypto PNG::PNG simdjson::simdjson
               LibArchive::LibArchive)

# Where `rfsurvey serve` finds the web viewer unless --web-dir says otherwise: beside an installed
# binary (bin/../share/rfsurvey/web), else the build tree's build/web (web/CMakeLists.txt).
include(GNUInstallDirs)
file(RELATIVE_PATH web_from_bin "/prefix/${CMAKE_INSTALL_BINDIR}"
     "/prefix/${CMAKE_INSTALL_DATADIR}/rfsurvey/web")
set_source_files_properties(server.cc PROPERTIES COMPILE_DEFINITIONS
  "RFS_WEB_DIR_FROM_BIN=\"${web_from_bin}\";RFS_BUILD_WEB_DIR=\"${PROJECT_BINARY_DIR}/web\"")

# Raw HTTP for tests that send what no client would (slow, broken, hostile).
add_library(rfs_http_testing STATIC http/testing/raw_http.cc)
target_include_directories(rfs_http_testing PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rfs_http_testing PRIVATE rfs_warnings)

# A data directory with tokens, a survey and fingerprint maps, for the locate
# benchmark, the HTTP fuzz target and the hostile-request tests.
add_library(rfs_server_seed STATIC testing/seeded_data_dir.cc)
target_link_libraries(rfs_server_seed
  PUBLIC rfs::server rfs_fingerprint_testing
  PRIVATE rfs_ingest_testing rfs_warnings)

# Helpers for tests and benchmarks that need a realistic occupancy grid.
add_library(rfs_tiles_testing STATIC tiles/testing/floor_plan.cc)
target_link_libraries(rfs_tiles_testing PUBLIC rfs::server rfs::sim PRIVATE rfs_warnings)

rfs_add_tests(server_test
  SOURCES
    api/api_test.cc
    auth/auth_test.cc
    fingerprints/locate_query_test.cc
    http/http_server_test.cc
    http/json_text_test.cc
    http/metrics_test.cc
    http/ranges_test.cc
    http/request_head_test.cc
    jobs/job_runner_test.cc
    runs/run_metrics_test.cc
    tus/tus_metadata_test.cc
    tiles/tiles_test.cc
  DEPS rfs::server rfs_http_testing)

