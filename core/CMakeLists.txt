set(RFS_VERSION_CC "${CMAKE_CURRENT_BINARY_DIR}/version.cc")
add_custom_target(rfs_version_info
  BYPRODUCTS "${RFS_VERSION_CC}"
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${RFS_VERSION_CC}
          -DVERSION=${PROJECT_VERSION} -P ${PROJECT_SOURCE_DIR}/cmake/Version.cmake
  COMMENT "Checking the git commit for --version")

rfs_add_module(core
  SOURCES
    camera.cc
    encoding.cc
    ids.cc
    options.cc
    qr_landmark.cc
    records.cc
    streams.cc
    status.cc
    time.cc
    text.cc
    ${RFS_VERSION_CC}
  PUBLIC_DEPS Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE_DEPS OpenSSL::Crypto)
add_dependencies(rfs_core rfs_version_info)

# Helpers shared by every module's tests (dataset location, temporary directories).
if(RFS_BUILD_TESTS)
add_library(rfs_testing STATIC testing/test_env.cc)
target_link_libraries(rfs_testing PUBLIC rfs::core GTest::gtest PRIVATE rfs_warnings)
target_compile_definitions(rfs_testing PRIVATE
  RFS_CONFIGURED_DATA_DIR="${RFS_DATA_DIR}"
  RFS_CONFIGURED_BINARY_DIR="${PROJECT_BINARY_DIR}"
  RFS_CONFIGURED_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

rfs_add_tests(core_test
  SOURCES
    camera_test.cc
    encoding_test.cc
    ids_test.cc
    options_test.cc
    qr_landmark_test.cc
    rigid_test.cc
    status_test.cc
    time_test.cc
    text_test.cc
  DEPS rfs::core opencv_core opencv_calib3d)
