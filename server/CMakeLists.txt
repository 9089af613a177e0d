rfs_add_module(server
  SOURCES
    cli/app.cc
    cli/commands.cc
    cli/core_commands.cc
    cli/fingerprint_commands.cc
    cli/fingerprint_io.cc
    cli/import_commands.cc
    cli/ingest_commands.cc
    cli/sim_commands.cc
    cli/slam_commands.cc
  PUBLIC_DEPS rfs::core rfs::storage rfs::ingest rfs::sim rfs::slam rfs::fingerprint
  PRIVATE_DEPS CLI11::CLI11 spdlog::spdlog fmt::fmt)

add_executable(rfsurvey cli/main.cc)
target_link_libraries(rfsurvey PRIVATE rfs::server rfs_warnings)
# The binary sits at build/rfsurvey, where the README and scripts expect it.
set_target_properties(rfsurvey PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}")
