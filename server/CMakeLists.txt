# zlib: rfsurvey graph reads .gz pose graphs (w10000.graph.gz).
find_package(ZLIB REQUIRED)

rfs_add_module(server
  SOURCES
    cli/app.cc
    cli/calibrate_commands.cc
    cli/commands.cc
    cli/core_commands.cc
    cli/demo_commands.cc
    cli/graph_commands.cc
    cli/fingerprint_commands.cc
    cli/fingerprint_io.cc
    cli/import_commands.cc
    cli/ingest_commands.cc
    cli/sim_commands.cc
    cli/run_commands.cc
    cli/slam_commands.cc
    cli/server_commands.cc
    api/api.cc
    api/render.cc
    api/run_variants.cc
    api/viewer_api.cc
    auth/auth.cc
    db_pool.cc
    http/encoding.cc
    http/errors.cc
    http/http_server.cc
    http/json_text.cc
    http/metrics.cc
    http/params.cc
    jobs/ingest_job.cc
    jobs/job_runner.cc
    fingerprints/fingerprint_api.cc
    fingerprints/fingerprint_job.cc
    fingerprints/fingerprint_service.cc
    fingerprints/map_codec.cc
    runs/dpslam_variant.cc
    runs/export.cc
    runs/geojson.cc
    runs/graph_variant.cc
    runs/online_variants.cc
    runs/scan_inputs.cc
    runs/options.cc
    runs/qr_variants.cc
    runs/rgbd_variant.cc
    runs/run_job.cc
    runs/survey_inputs.cc
    server.cc
    tiles/heatmap_tiles.cc
    tiles/occupancy_tiles.cc
    tiles/png.cc
    tiles/tile_cache.cc
    tiles/tile_grid.cc
    tus/tus_service.cc
    upload/upload_client.cc
  PUBLIC_DEPS rfs::core rfs::storage rfs::ingest rfs::sim rfs::slam rfs::fingerprint
              httplib::httplib nlohmann_json::nlohmann_json spdlog::spdlog
  PRIVATE_DEPS CLI11::CLI11 fmt::fmt OpenSSL::Crypto ZLIB::ZLIB simdjson::simdjson)

# Where `rfsurvey serve` finds the web viewer unless --web-dir says otherwise.
set(RFS_WEB_DIR "${PROJECT_SOURCE_DIR}/web" CACHE PATH "The web viewer's folder (web/)")
set_source_files_properties(server.cc PROPERTIES COMPILE_DEFINITIONS "RFS_WEB_DIR=\"${RFS_WEB_DIR}\"")

# Helpers for tests and benchmarks that need a realistic occupancy grid.
add_library(rfs_tiles_testing STATIC tiles/testing/floor_plan.cc)
target_link_libraries(rfs_tiles_testing PUBLIC rfs::server PRIVATE rfs_warnings)

rfs_add_tests(server_test
  SOURCES
    api/api_test.cc
    auth/auth_test.cc
    fingerprints/locate_query_test.cc
    http/encoding_test.cc
    http/json_text_test.cc
    http/metrics_test.cc
    jobs/job_runner_test.cc
    runs/run_metrics_test.cc
    tus/tus_metadata_test.cc
    tiles/tiles_test.cc
  DEPS rfs::server)

add_executable(rfsurvey cli/main.cc)
target_link_libraries(rfsurvey PRIVATE rfs::server rfs_warnings)
# The binary sits at build/rfsurvey, where the README and scripts expect it.
set_target_properties(rfsurvey PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}")
