# The commands of the rfsurvey binary, each a thin layer over the libraries, and the demo.
rfs_add_module(cli
  SOURCES
    app.cc
    calibrate_commands.cc
    backup_commands.cc
    commands.cc
    config_commands.cc
    config_file.cc
    core_commands.cc
    demo_commands.cc
    graph_commands.cc
    fingerprint_commands.cc
    fingerprint_io.cc
    import_commands.cc
    ingest_commands.cc
    sim_commands.cc
    run_commands.cc
    export_commands.cc
    slam_commands.cc
    store_commands.cc
    serve_options.cc
    server_commands.cc
    service.cc
  PUBLIC_DEPS rfs::server rfs::sim rfs::slam rfs::fingerprint rfs::ingest rfs::storage rfs::core
  PRIVATE_DEPS CLI11::CLI11 fmt::fmt ZLIB::ZLIB PkgConfig::SYSTEMD)
target_include_directories(rfs_cli SYSTEM PRIVATE "${TOMLPLUSPLUS_INCLUDE_DIR}")

add_executable(rfsurvey main.cc)
target_link_libraries(rfsurvey PRIVATE rfs::cli rfs_warnings)
add_dependencies(rfsurvey web_assets)
# The binary sits at build/rfsurvey, where the README and scripts expect it.
set_target_properties(rfsurvey PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}")
