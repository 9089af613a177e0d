# Benchmarks: each program prints JSON rows; scripts/bench runs them all and prints one table.
add_library(rfs_bench_util STATIC bench_util.cc wrk.cc)
target_link_libraries(rfs_bench_util PUBLIC nlohmann_json::nlohmann_json PRIVATE rfs_warnings)
target_include_directories(rfs_bench_util PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(rfs_bench_util PRIVATE RFS_CONFIGURED_DATA_DIR="${RFS_DATA_DIR}")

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

# Online stage: ms per step of visual rotation (TUM fr1 frames), tinySLAM (one scan of
# the Mines exp1 log) and the combined stage (a simulated office minute); docs/algorithms.md records
# its figures.
add_executable(rfs_online_bench online_bench.cc)
target_link_libraries(rfs_online_bench PRIVATE rfs_bench_util rfs::slam rfs_slam_testing
                                               rfs_slam_sim_testing opencv_core rfs_warnings)

# The server: upload throughput on loopback and request rate and
# latency under wrk.
add_executable(rfs_upload_bench upload_bench.cc)
target_link_libraries(rfs_upload_bench PRIVATE rfs_bench_util rfs::server rfs_warnings)

add_executable(rfs_http_bench http_bench.cc)
target_link_libraries(rfs_http_bench PRIVATE rfs_bench_util rfs::server rfs_ingest_testing
                                             rfs_warnings)

# Pose graphs and QR landmarks: solve times and costs on intel, manhattan, w10000 (Ceres,
# chordal vs given starts, SGD), QR detection ms per frame and decode rates; docs/algorithms.md
# records its figures.
add_executable(rfs_pose_graph_bench pose_graph_bench.cc)
target_link_libraries(rfs_pose_graph_bench PRIVATE rfs_bench_util rfs::slam rfs_slam_testing rfs::sim
                                                   opencv_core rfs_warnings)

# Tiles: render ms of occupancy and heatmap tiles, cold tiles over
# HTTP and cached tiles under wrk.
add_executable(rfs_tiles_bench tiles_bench.cc)
target_link_libraries(rfs_tiles_bench PRIVATE rfs_bench_util rfs::server rfs_tiles_testing
                                              rfs_warnings)

# Fingerprint localisation: library latency per query for 50 / 500 / 5000 sites and
# the UJI protocol figures; docs/algorithms.md records them.
add_executable(rfs_fingerprint_bench fingerprint_bench.cc)
target_link_libraries(rfs_fingerprint_bench PRIVATE rfs_bench_util rfs::fingerprint
                                                    rfs_fingerprint_testing rfs_testing GTest::gtest
                                                    rfs_warnings)

# Localisation over HTTP: /locate latency for 50 / 500 / 5,000
# sites beside the library's, and requests/s under wrk with 50 connections.
add_executable(rfs_locate_bench locate_bench.cc)
target_link_libraries(rfs_locate_bench PRIVATE rfs_bench_util rfs::server rfs_server_seed
                                               rfs_warnings)

# RGB-D odometry: ATE, RPE and ms per frame (SIFT and ORB, one and two threads) on TUM
# fr1_xyz and 7-Scenes, beside Open3D's RGB-D odometry (open3d_rgbd_odometry.py); docs/algorithms.md
# records its figures.
add_executable(rfs_rgbd_bench rgbd_bench.cc)
target_link_libraries(rfs_rgbd_bench PRIVATE rfs_bench_util rfs::slam rfs_slam_testing rfs_warnings)
target_compile_definitions(rfs_rgbd_bench PRIVATE RFS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# DP-SLAM: loop5 and Intel at 100, 300 and 1000 particles, each in a child process (peak
# RSS); docs/algorithms.md records its figures.
add_executable(rfs_dpslam_bench dpslam_bench.cc)
target_link_libraries(rfs_dpslam_bench PRIVATE rfs_bench_util rfs::slam rfs_slam_testing rfs_warnings)

# 2D SLAM on the laser logs: every variant on Intel and Freiburg 079, one table beside the published
# figures (docs/algorithms.md, "2D SLAM on laser logs"); `scripts/bench slam2d`.
add_executable(rfs_slam2d_bench slam2d_bench.cc)
target_link_libraries(rfs_slam2d_bench PRIVATE rfs_bench_util rfs::slam rfs_slam_testing rfs_warnings)


# The embedded stores against PostgreSQL and S3 (Swift), servers started by the bench: ingest and a
# run's input loading side by side; docs/storage.md records its figures.
if(RFS_BUILD_TESTS)
  add_executable(rfs_storage_bench storage_bench.cc)
  target_link_libraries(rfs_storage_bench PRIVATE rfs_bench_util rfs::server rfs::ingest
    rfs_ingest_testing rfs_storage_testing rfs_warnings)
endif()
