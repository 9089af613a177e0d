rfs_add_module(server
  SOURCES
    cli/app.cc
    cli/calibrate_commands.cc
    cli/commands.cc
    cli/core_commands.cc
    cli/import_commands.cc
    cli/ingest_commands.cc
    cli/sim_commands.cc
    cli/slam_commands.cc
    cli/server_commands.cc
    api/api.cc
    api/render.cc
    api/run_variants.cc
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
    server.cc
    tus/tus_service.cc
    upload/upload_client.cc
  PUBLIC_DEPS rfs::core rfs::storage rfs::ingest rfs::sim rfs::slam
              httplib::httplib nlohmann_json::nlohmann_json spdlog::spdlog
  PRIVATE_DEPS CLI11::CLI11 fmt::fmt OpenSSL::Crypto)

rfs_add_tests(server_test
  SOURCES
    api/api_test.cc
    auth/auth_test.cc
    http/encoding_test.cc
    http/json_text_test.cc
    http/metrics_test.cc
    jobs/job_runner_test.cc
    tus/tus_metadata_test.cc
  DEPS rfs::server)

add_executable(rfsurvey cli/main.cc)
target_link_libraries(rfsurvey PRIVATE rfs::server rfs_warnings)
# The binary sits at build/rfsurvey, where the README and scripts expect it.
set_target_properties(rfsurvey PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}")
