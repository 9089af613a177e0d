# zlib: tests and benchmarks read w10000.graph.gz (testing/files.h).
find_package(ZLIB REQUIRED)

# Online-stage algorithms (paper sections III-A, III-B) and trajectory evaluation. Pure functions on
# core types: no SQLite, HTTP or file I/O; images are decoded from bytes here, inside slam/.
rfs_add_module(slam
  SOURCES
    camera_calibration.cc
    camera_calibration_options.cc
    dpslam.cc
    dpslam_map.cc
    dpslam_options.cc
    dpslam_proposal.cc
    dpslam_run.cc
    dpslam_scoring.cc
    evaluation.cc
    georeference.cc
    graph_slam.cc
    graph_slam_options.cc
    horizon_scan.cc
    image_io.cc
    internal/ancestry_map.cc
    internal/ceres_scan_matcher.cc
    internal/correlative_matcher.cc
    internal/gaussian.cc
    internal/pcl_backend.cc
    internal/probability_grid.cc
    internal/text_fields.cc
    occupancy.cc
    occupancy_grid.cc
    occupancy_options.cc
    online_options.cc
    online_stage.cc
    point_cloud_map.cc
    pose_graph/chordal.cc
    pose_graph/graph_io.cc
    pose_graph/internal/graph_index.cc
    pose_graph/internal/tree_sgd.cc
    pose_graph/optimizer.cc
    pose_graph/optimizer_options.cc
    pose_graph/pose_graph.cc
    pose_graph/qr_registration.cc
    pose_graph/qr_registration_options.cc
    qr_detection.cc
    qr_options.cc
    qr_pose.cc
    rgbd_frame.cc
    rgbd_features.cc
    rgbd_motion_features.cc
    rgbd_motion_icp.cc
    rgbd_odometry.cc
    rgbd_options.cc
    rgbd_ransac.cc
    rgbd_tracking.cc
    relations.cc
    relations_options.cc
    tinyslam.cc
    tinyslam_options.cc
    variant.cc
    variants/dpslam_variant.cc
    variants/graph_variant.cc
    variants/online_variants.cc
    variants/qr_variants.cc
    variants/rgbd_variant.cc
    variants/scan_inputs.cc
    visual_rotation.cc
    visual_rotation_options.cc
    wheel_odometry.cc
    wheel_odometry_options.cc
  PUBLIC_DEPS rfs::core
  PRIVATE_DEPS opencv_core opencv_imgproc opencv_imgcodecs opencv_video opencv_features2d
               opencv_calib3d pcl_common pcl_kdtree pcl_search pcl_filters pcl_features
               pcl_registration Ceres::ceres ZXing::ZXing GeographicLib::GeographicLib)
# All PCL code sits in this one file (its headers are slow); GCC 12 gives a false -Warray-bounds in
# Eigen's Umeyama as PCL's registration instantiates it (TOOLCHAIN.md section 6).
set_source_files_properties(internal/pcl_backend.cc PROPERTIES COMPILE_OPTIONS -Wno-array-bounds)

# Test and benchmark helpers: synthetic scans, the real datasets read through the importers
# (testing/datasets.cc is the one place slam/ code touches ingest/; the library above never links
# it), files (gzip included) and simulated surveys with QR sightings (testing/qr_survey.cc, on sim/).
add_library(rfs_slam_testing STATIC
  testing/datasets.cc testing/files.cc testing/map_checks.cc testing/qr_survey.cc
  testing/synthetic_scans.cc)
target_link_libraries(rfs_slam_testing PUBLIC rfs::slam rfs::core rfs::sim
                                       PRIVATE rfs::ingest ZLIB::ZLIB rfs_warnings)

# Simulated surveys for the online stage's end-to-end tests and benchmark: sim/ writes the bundle,
# ingest/ reads it back (rfs_sim is defined after slam/; CMake resolves the name at generate time).
add_library(rfs_slam_sim_testing STATIC testing/sim_survey.cc testing/simulated_survey.cc)
target_link_libraries(rfs_slam_sim_testing PUBLIC rfs::slam rfs_sim PRIVATE rfs::ingest rfs_warnings)

rfs_add_tests(slam_test
  SOURCES
    camera_calibration_test.cc
    evaluation_test.cc
    georeference_test.cc
    horizon_scan_test.cc
    image_io_test.cc
    occupancy_test.cc
    online_stage_test.cc
    point_cloud_map_test.cc
    pose_graph/graph_io_test.cc
    pose_graph/internal/cost_functions_test.cc
    pose_graph/optimizer_test.cc
    pose_graph/qr_registration_test.cc
    qr_detection_test.cc
    qr_pose_test.cc
    rgbd_frame_test.cc
    rgbd_odometry_test.cc
    rgbd_tracking_test.cc
    tinyslam_test.cc
    visual_rotation_test.cc
    wheel_odometry_test.cc
  DEPS rfs::slam rfs_slam_testing rfs_slam_sim_testing rfs::sim opencv_core opencv_imgproc
       opencv_imgcodecs ZXing::ZXing GeographicLib::GeographicLib Ceres::ceres)

# The online stage end to end on the simulated 6-minute office survey: its own executable and
# label, since simulating the survey takes most of its 30 s.
rfs_add_tests(slam_office_test SOURCES online_stage_office_test.cc
  DEPS rfs::slam rfs_slam_sim_testing LABEL long TIMEOUT 300)

# DP-SLAM's tests run whole real logs (loop5, Intel, the Mines runs) and a simulated survey: their
# own executables, so that each binary stays within the unit-test time budget; those over 30 s of
# CPU are labelled long (scripts/test --quick leaves them out).
rfs_add_tests(dpslam_test
  SOURCES
    dpslam_test.cc
    internal/ancestry_map_test.cc
    occupancy_grid_test.cc
    relations_test.cc
  DEPS rfs::slam rfs_slam_testing)
# The submap graph SLAM and its matchers on synthetic scans.
rfs_add_tests(graph_slam_test SOURCES graph_slam_test.cc DEPS rfs::slam rfs_slam_testing Ceres::ceres)
# ... and on the Intel and Freiburg 079 logs (about 95 s of CPU): label long.
rfs_add_tests(graph_slam_logs_test SOURCES graph_slam_logs_test.cc
  DEPS rfs::slam rfs_slam_testing LABEL long TIMEOUT 900)
rfs_add_tests(dpslam_loop5_test SOURCES dpslam_loop5_test.cc DEPS rfs::slam rfs_slam_testing
  LABEL long TIMEOUT 600)
rfs_add_tests(dpslam_sim_test SOURCES dpslam_sim_test.cc DEPS rfs::slam rfs_slam_sim_testing
  LABEL long TIMEOUT 600)
rfs_add_tests(dpslam_mines_test SOURCES dpslam_mines_test.cc DEPS rfs::slam rfs_slam_testing
  LABEL long TIMEOUT 600)
# Intel needs 100 particles over 910 scans (about 40 s of CPU): label long.
rfs_add_tests(dpslam_intel_test SOURCES dpslam_intel_test.cc
  DEPS rfs::slam rfs_slam_testing LABEL long TIMEOUT 900)
# DP-SLAM with the online stage's odometry+bearing on a rendered office survey through the hall:
# rendering and the online stage take most of its time, label long.
rfs_add_tests(dpslam_office_test SOURCES dpslam_office_test.cc
  DEPS rfs::slam rfs_slam_sim_testing LABEL long TIMEOUT 600)
