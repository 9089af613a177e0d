# Online-stage algorithms (paper sections III-A, III-B) and trajectory evaluation. Pure functions on
# core types: no SQLite, HTTP or file I/O; images are decoded from bytes here, inside slam/.
rfs_add_module(slam
  SOURCES
    camera_calibration.cc
    evaluation.cc
    horizon_scan.cc
    image_io.cc
    internal/gaussian.cc
    internal/pcl_backend.cc
    occupancy.cc
    point_cloud_map.cc
    rgbd_frame.cc
    rgbd_odometry.cc
    rgbd_tracking.cc
    tinyslam.cc
    visual_rotation.cc
    wheel_odometry.cc
  PUBLIC_DEPS rfs::core
  PRIVATE_DEPS opencv_core opencv_imgproc opencv_imgcodecs opencv_video opencv_features2d
               opencv_calib3d pcl_common pcl_kdtree pcl_search pcl_filters pcl_features
               pcl_registration)
# All PCL code sits in this one file (its headers are slow); GCC 12 gives a false -Warray-bounds in
# Eigen's Umeyama as PCL's registration instantiates it (TOOLCHAIN.md section 6).
set_source_files_properties(internal/pcl_backend.cc PROPERTIES COMPILE_OPTIONS -Wno-array-bounds)

# Test and benchmark helpers: synthetic scans, and the real datasets read through the importers
# (testing/datasets.cc is the one place slam/ code touches ingest/; the library above never links
# it).
add_library(rfs_slam_testing STATIC testing/datasets.cc testing/synthetic_scans.cc)
target_link_libraries(rfs_slam_testing PUBLIC rfs::slam rfs::core PRIVATE rfs::ingest rfs_warnings)

rfs_add_tests(slam_test
  SOURCES
    camera_calibration_test.cc
    evaluation_test.cc
    horizon_scan_test.cc
    image_io_test.cc
    occupancy_test.cc
    point_cloud_map_test.cc
    rgbd_frame_test.cc
    rgbd_odometry_test.cc
    rgbd_tracking_test.cc
    tinyslam_test.cc
    visual_rotation_test.cc
    wheel_odometry_test.cc
  DEPS rfs::slam rfs_slam_testing rfs::sim opencv_core opencv_imgproc opencv_imgcodecs)
