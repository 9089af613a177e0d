rfs_add_module(sim
  SOURCES
    campus.cc
    encoder.cc
    image.cc
    internal/gaussian_field.cc
    internal/texture.cc
    plot.cc
    radio.cc
    rgbd_renderer.cc
    robot.cc
    simulator.cc
    walk.cc
    world.cc
  PUBLIC_DEPS rfs::core rfs::ingest
  PRIVATE_DEPS opencv_core opencv_imgproc opencv_imgcodecs ZXing::ZXing Threads::Threads)

rfs_add_tests(sim_test
  SOURCES
    campus_test.cc
    encoder_test.cc
    plot_test.cc
    radio_test.cc
    rgbd_renderer_test.cc
    robot_test.cc
    simulator_test.cc
    world_test.cc
  DEPS rfs::sim rfs::ingest ZXing::ZXing)

