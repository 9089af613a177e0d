#include "slam/rgbd_frame.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "sim/rgbd_renderer.h"
#include "sim/world.h"

namespace rfs::slam {
namespace {

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(q * (v.size() - 1))];
}

// The simulator's Kinect: depth from an IR camera 2.5 cm to the left of the
// RGB camera, with other intrinsics. Registered into the RGB camera, it must
// equal what a depth camera sitting exactly at the RGB camera sees (a second
// renderer whose depth camera is the RGB camera), pixel for pixel away from
// depth edges; and no RGB pixel inside a surface may be left without depth.
TEST(RgbdRegistrarTest, UnregisteredDepthMatchesTheRgbViewpoint) {
  auto world = sim::MakeWorld("corridor");
  ASSERT_TRUE(world.ok()) << world.status();
  sim::RgbdOptions kinect;
  kinect.depth_noise.disparity_noise_px = 0;
  kinect.depth_noise.disparity_step_px = 0;
  kinect.depth_noise.edge_dropout_probability = 0;
  sim::RgbdOptions at_rgb = kinect;
  at_rgb.depth = kinect.rgb;
  at_rgb.depth_origin_in_camera_m = Eigen::Vector3d::Zero();
  auto renderer = sim::RgbdRenderer::Create(*world, kinect);
  auto reference = sim::RgbdRenderer::Create(*world, at_rgb);
  ASSERT_TRUE(renderer.ok() && reference.ok());

  RgbdCalibration calibration;
  calibration.rgb = kinect.rgb;
  calibration.depth = kinect.depth;
  calibration.depth_registered = false;
  calibration.camera_T_depth = (*renderer)->camera_T_depth();
  auto registrar = RgbdRegistrar::Create(calibration);
  ASSERT_TRUE(registrar.ok()) << registrar.status();
  // Looking along the corridor (side walls at grazing angles) and at a
  // side wall 1 m away at 30 degrees.
  for (const Rigid2d& pose :
       {Rigid2d(4, 1.2, 0.0), Rigid2d(10, 1.0, 1.0), Rigid2d(20, 1.5, -2.0)}) {
    const RgbImage rgb = (*renderer)->RenderRgb(pose, 1);
    const DepthImage depth = (*renderer)->RenderDepth(pose, 2);
    const DepthImage truth = (*reference)->RenderDepth(pose, 2);
    auto frame = registrar->Register(Time::FromNs(0), rgb, depth);
    ASSERT_TRUE(frame.ok()) << frame.status();
    std::vector<double> errors;
    int holes = 0, inside = 0;
    const int w = truth.width_px, h = truth.height_px;
    for (int y = 2; y < h - 2; ++y) {
      for (int x = 2; x < w - 2; ++x) {
        // Away from depth edges of the truth.
        double lo = 1e9, hi = 0;
        for (int dy = -2; dy <= 2; ++dy) {
          for (int dx = -2; dx <= 2; ++dx) {
            const double z = truth.meters_at(x + dx, y + dy);
            lo = std::min(lo, z);
            hi = std::max(hi, z);
          }
        }
        if (lo <= 0 || hi - lo > 0.03 * lo) continue;
        // The depth camera sees this part too (its field is narrower).
        const double z_true = truth.meters_at(x, y);
        if (z_true < 0.5 || z_true > 5.0) continue;
        ++inside;
        const float z = frame->depth_at(x, y);
        if (z <= 0) {
          ++holes;
          continue;
        }
        errors.push_back(std::abs(z - z_true));
      }
    }
    const double p50 = Percentile(errors, 0.5);
    const double p99 = Percentile(errors, 0.99);
    std::printf(
        "pose %s: %d pixels compared, %d holes, |error| median %.2f mm, 99%% "
        "%.1f mm\n",
        pose.DebugString().c_str(),
        inside,
        holes,
        1000 * p50,
        1000 * p99);
    ASSERT_GT(inside, 50000);
    // Holes only where the narrower depth field of view does not reach
    // (the image's left and right margins).
    EXPECT_LT(holes, inside / 20);
    // Depth is resampled by nearest footprint, rounded to millimetres: a
    // wall seen at a grazing angle changes by several millimetres a pixel.
    EXPECT_LT(p50, 0.004);
    EXPECT_LT(p99, 0.02);
  }
}

// Registered, distorted depth (TUM's): remapped with the colour image's
// undistortion, nearest-neighbour, values unchanged.
TEST(RgbdRegistrarTest, RegisteredDepthIsUndistortedWithTheColour) {
  RgbdCalibration calibration;
  calibration.rgb = PinholeCamera{640,
                                  480,
                                  517.3,
                                  516.5,
                                  318.6,
                                  255.3,
                                  {0.2624, -0.9531, -0.0054, 0.0026, 1.1633}};
  calibration.depth_registered = true;
  auto registrar = RgbdRegistrar::Create(calibration);
  ASSERT_TRUE(registrar.ok()) << registrar.status();
  // A fronto-parallel plane at 1.5 m, and a colour image whose pixel holds
  // its own coordinates, both as the distorted camera sees them.
  DepthImage depth{640, 480, 0.001, std::vector<uint16_t>(640 * 480, 1500)};
  RgbImage rgb{640, 480, std::vector<uint8_t>(640 * 480 * 3)};
  for (int y = 0; y < 480; ++y) {
    for (int x = 0; x < 640; ++x) {
      uint8_t* p = rgb.at(x, y);
      p[0] = static_cast<uint8_t>(x % 256);
      p[1] = static_cast<uint8_t>(y % 256);
      p[2] = 0;
    }
  }
  auto frame = registrar->Register(Time::FromNs(5), rgb, depth);
  ASSERT_TRUE(frame.ok()) << frame.status();
  EXPECT_TRUE(frame->camera.distortion.IsZero());
  EXPECT_EQ(frame->t, Time::FromNs(5));
  // An ideal pixel's colour comes from where the lens put that ray.
  for (const auto& [u, v] : {std::pair{100, 100}, {320, 240}, {560, 400}}) {
    const Eigen::Vector2d n((u - 318.6) / 517.3, (v - 255.3) / 516.5);
    const Eigen::Vector2d d = calibration.rgb.Distort(n);
    const double sx = 517.3 * d.x() + 318.6;
    const uint8_t* p = frame->rgb.at(u, v);
    EXPECT_NEAR(p[0], std::fmod(sx, 256.0), 1.5) << u << "," << v;
    EXPECT_FLOAT_EQ(frame->depth_at(u, v), 1.5f);
  }
  // Out of range depth is dropped.
  RgbdRegistrationOptions near;
  near.max_depth_m = 1.0;
  auto clipped = RgbdRegistrar::Create(calibration, near);
  ASSERT_TRUE(clipped.ok());
  auto far = clipped->Register(Time::FromNs(0), rgb, depth);
  ASSERT_TRUE(far.ok());
  EXPECT_EQ(far->valid_depth_pixels, 0);
}

TEST(RgbdRegistrarTest, RefusesBadInput) {
  RgbdCalibration calibration;
  calibration.rgb.fx = -1;
  EXPECT_EQ(RgbdRegistrar::Create(calibration).status().code(),
            StatusCode::kInvalidArgument);
  calibration = {};
  RgbdRegistrationOptions options;
  options.max_depth_m = 0.1;
  EXPECT_EQ(RgbdRegistrar::Create(calibration, options).status().context(),
            "RgbdRegistrationOptions.max_depth_m");
  options = {.min_depth_m = 3, .max_depth_m = 2};
  EXPECT_EQ(RgbdRegistrar::Create(calibration, options).status().context(),
            "RgbdRegistrationOptions.max_depth_m");
  auto registrar = RgbdRegistrar::Create(calibration);
  ASSERT_TRUE(registrar.ok());
  RgbImage small{320, 240, std::vector<uint8_t>(320 * 240 * 3)};
  DepthImage depth{640, 480, 0.001, std::vector<uint16_t>(640 * 480)};
  auto bad = registrar->Register(Time::FromNs(0), small, depth);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("320x240"), std::string::npos);
  RgbImage rgb{640, 480, std::vector<uint8_t>(640 * 480 * 3)};
  depth.scale_m_per_unit = 0;
  EXPECT_FALSE(registrar->Register(Time::FromNs(0), rgb, depth).ok());
  depth.scale_m_per_unit = 0.001;
  depth.units.resize(10);
  EXPECT_FALSE(registrar->Register(Time::FromNs(0), rgb, depth).ok());
}

}  // namespace
}  // namespace rfs::slam
