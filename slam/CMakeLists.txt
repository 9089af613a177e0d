# Online-stage algorithms (paper sections III-A, III-B) and trajectory evaluation. Pure functions on
# core types: no SQLite, HTTP or file I/O; images are decoded from bytes here, inside slam/.
rfs_add_module(slam
  SOURCES
    dpslam.cc
    evaluation.cc
    horizon_scan.cc
    image_io.cc
    internal/ancestry_map.cc
    internal/gaussian.cc
    occupancy.cc
    occupancy_grid.cc
    relations.cc
    tinyslam.cc
    visual_rotation.cc
    wheel_odometry.cc
  PUBLIC_DEPS rfs::core
  PRIVATE_DEPS opencv_core opencv_imgproc opencv_imgcodecs opencv_video)

# Test and benchmark helpers: synthetic scans, and the real datasets read through the importers
# (testing/datasets.cc is the one place slam/ code touches ingest/; the library above never links
# it).
add_library(rfs_slam_testing STATIC testing/datasets.cc testing/map_checks.cc
                                    testing/synthetic_scans.cc)
target_link_libraries(rfs_slam_testing PUBLIC rfs::slam rfs::core PRIVATE rfs::ingest rfs_warnings)

rfs_add_tests(slam_test
  SOURCES
    evaluation_test.cc
    horizon_scan_test.cc
    image_io_test.cc
    occupancy_test.cc
    tinyslam_test.cc
    visual_rotation_test.cc
    wheel_odometry_test.cc
  DEPS rfs::slam rfs_slam_testing opencv_core opencv_imgproc opencv_imgcodecs)

# DP-SLAM's tests run whole real logs (loop5, Intel, the Mines runs) and a simulated survey: their
# own executable, so that each binary stays within the unit-test time budget.
# The simulated depth survey of the DP-SLAM tests (sim/ parts, no bundle).
add_library(rfs_slam_sim_testing STATIC testing/sim_survey.cc)
target_link_libraries(rfs_slam_sim_testing PUBLIC rfs::slam rfs::core PRIVATE rfs::sim rfs_warnings)

rfs_add_tests(dpslam_test
  SOURCES
    dpslam_test.cc
    internal/ancestry_map_test.cc
    occupancy_grid_test.cc
    relations_test.cc
  DEPS rfs::slam rfs_slam_testing)
rfs_add_tests(dpslam_loop5_test SOURCES dpslam_loop5_test.cc DEPS rfs::slam rfs_slam_testing)
rfs_add_tests(dpslam_sim_test SOURCES dpslam_sim_test.cc DEPS rfs::slam rfs_slam_sim_testing)
