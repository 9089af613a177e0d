# Benchmarks: each program prints JSON rows; scripts/bench runs them all and prints one table.
add_library(rfs_bench_util STATIC bench_util.cc)
target_link_libraries(rfs_bench_util PUBLIC nlohmann_json::nlohmann_json PRIVATE rfs_warnings)
target_include_directories(rfs_bench_util PUBLIC ${PROJECT_SOURCE_DIR})

add_executable(rfs_ingest_bench ingest_bench.cc)
target_link_libraries(rfs_ingest_bench PRIVATE rfs_bench_util rfs_ingest_testing rfs_warnings)
add_dependencies(rfs_ingest_bench rfsurvey)

# Times the default 6-minute office survey at 5 Hz and 15 Hz (docs/simulator.md has the figures).
add_executable(rfs_sim_bench sim_bench.cc)
target_link_libraries(rfs_sim_bench PRIVATE rfs_bench_util rfs::sim rfs_warnings)

# Frame store comparison (file system vs SQLite blobs) and bulk-insert timing; docs/storage.md
# records its figures.
add_executable(rfs_frame_store_bench frame_store_bench.cc)
target_link_libraries(rfs_frame_store_bench PRIVATE rfs_bench_util rfs::storage rfs_warnings)

# Online stage (issue 6): ms per step of visual rotation (TUM fr1 frames) and tinySLAM (one scan of
# the Mines exp1 log); docs/algorithms.md records its figures.
add_executable(rfs_online_bench online_bench.cc)
target_link_libraries(rfs_online_bench PRIVATE rfs_bench_util rfs::slam rfs_slam_testing opencv_core
                                               rfs_warnings)
target_compile_definitions(rfs_online_bench PRIVATE RFS_CONFIGURED_DATA_DIR="${RFS_DATA_DIR}")

# DP-SLAM (issue 8): loop5 and Intel at 100, 300 and 1000 particles, each in a child process (peak
# RSS); docs/algorithms.md records its figures.
add_executable(rfs_dpslam_bench dpslam_bench.cc)
target_link_libraries(rfs_dpslam_bench PRIVATE rfs_bench_util rfs::slam rfs_slam_testing rfs_warnings)
target_compile_definitions(rfs_dpslam_bench PRIVATE RFS_CONFIGURED_DATA_DIR="${RFS_DATA_DIR}")
