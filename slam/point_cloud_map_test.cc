#include "slam/point_cloud_map.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>
#include <sstream>

namespace rfs::slam {
namespace {

// A frame of a fronto-parallel wall at `z_m`, coloured by column.
RgbdFrame Wall(double z_m, int width = 64, int height = 48) {
  RgbdFrame f;
  f.camera = PinholeCamera{
      width, height, 50.0, 50.0, width / 2.0 - 0.5, height / 2.0 - 0.5, {}};
  f.rgb.width_px = width;
  f.rgb.height_px = height;
  f.rgb.bgr.resize(static_cast<size_t>(width) * height * 3);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      uint8_t* p = f.rgb.at(x, y);
      p[0] = 10;                           // blue
      p[1] = static_cast<uint8_t>(x * 4);  // green
      p[2] = 200;                          // red
    }
  }
  f.depth_m.assign(static_cast<size_t>(width) * height,
                   static_cast<float>(z_m));
  f.valid_depth_pixels = width * height;
  return f;
}

// Every point lies on the fused surface, with the mean colour of its voxel,
// and the same frames give the same points.
TEST(PointCloudMapTest, FusesFramesOnAVoxelGrid) {
  PointCloudMapOptions options;
  options.voxel_size_m = 0.05;
  options.pixel_stride = 1;
  auto map = PointCloudMap::Create(options);
  ASSERT_TRUE(map.ok()) << map.status();
  const RgbdFrame wall = Wall(2.0);
  // The same wall seen from two poses 10 cm apart along x: one surface.
  const Rigid3d a = Rigid3d::Identity();
  const Rigid3d b(Eigen::Vector3d(0.1, 0, 0), Eigen::Quaterniond::Identity());
  ASSERT_TRUE(map->AddFrame(wall, a).ok());
  const size_t after_one = map->voxel_count();
  ASSERT_TRUE(map->AddFrame(wall, b).ok());
  EXPECT_EQ(map->frames_added(), 2);
  EXPECT_EQ(map->points_added(), 2 * 64 * 48);
  // The wall spans 2.56 m x 1.92 m at 2 m: 52 x 39 voxels, a few more once
  // shifted by 10 cm, all of it on one voxel layer (or two, z = 2.0 on an
  // edge).
  EXPECT_GT(map->voxel_count(), after_one);
  EXPECT_LT(map->voxel_count(), after_one + 2 * 3 * 48);
  const std::vector<ColoredPoint> points = map->Points();
  ASSERT_EQ(points.size(), map->voxel_count());
  for (const ColoredPoint& p : points) {
    EXPECT_NEAR(p.position_m.z(), 2.0, 1e-4);
    EXPECT_EQ(p.r, 200);
    EXPECT_EQ(p.b, 10);
  }
  auto again = PointCloudMap::Create(options);
  ASSERT_TRUE(again->AddFrame(wall, a).ok());
  ASSERT_TRUE(again->AddFrame(wall, b).ok());
  EXPECT_EQ(again->Points(), points);
  // Points beyond max_depth_m stay out.
  options.max_depth_m = 1.5;
  auto near = PointCloudMap::Create(options);
  ASSERT_TRUE(near->AddFrame(wall, a).ok());
  EXPECT_EQ(near->voxel_count(), 0u);
}

// The memory bound: past max_voxels the voxel edge doubles and every voxel
// merges into its parent; the surface stays where it was, and the mean of a
// merged voxel is the mean of all its points (sums add).
TEST(PointCloudMapTest, CoarsensToStayWithinTheVoxelBound) {
  PointCloudMapOptions options;
  options.voxel_size_m = 0.01;
  options.max_voxels = 3000;
  options.pixel_stride = 1;
  auto map = PointCloudMap::Create(options);
  ASSERT_TRUE(map.ok());
  // A long drive past a wall: 40 frames, each 20 cm further.
  for (int i = 0; i < 40; ++i) {
    const Rigid3d pose(Eigen::Vector3d(0.2 * i, 0, 0),
                       Eigen::Quaterniond::Identity());
    ASSERT_TRUE(map->AddFrame(Wall(1.5), pose).ok());
    EXPECT_LE(map->voxel_count(), options.max_voxels) << "frame " << i;
  }
  EXPECT_GE(map->coarsenings(), 2);
  EXPECT_DOUBLE_EQ(map->voxel_size_m(),
                   0.01 * std::pow(2.0, map->coarsenings()));
  EXPECT_LE(map->memory_bytes(), options.max_voxels * 128);
  double min_x = 1e9, max_x = -1e9;
  for (const ColoredPoint& p : map->Points()) {
    EXPECT_NEAR(p.position_m.z(), 1.5, 1e-4);
    min_x = std::min(min_x, static_cast<double>(p.position_m.x()));
    max_x = std::max(max_x, static_cast<double>(p.position_m.x()));
  }
  // The wall from x = -0.96 m (the first frame's left edge) to 7.8 + 0.96 m.
  EXPECT_NEAR(min_x, -0.96, 0.1);
  EXPECT_NEAR(max_x, 8.76, 0.1);
}

TEST(PointCloudMapTest, RefusesBadInput) {
  PointCloudMapOptions options;
  options.voxel_size_m = 0;
  EXPECT_EQ(PointCloudMap::Create(options).status().context(),
            "PointCloudMapOptions.voxel_size_m");
  auto map = PointCloudMap::Create({});
  ASSERT_TRUE(map.ok());
  RgbdFrame broken = Wall(1.0);
  broken.depth_m.resize(10);
  EXPECT_FALSE(map->AddFrame(broken, Rigid3d::Identity()).ok());
  const Rigid3d nan(Eigen::Vector3d(NAN, 0, 0), Eigen::Quaterniond::Identity());
  EXPECT_FALSE(map->AddFrame(Wall(1.0), nan).ok());
}

TEST(PlyTest, BinaryAndAsciiEncodings) {
  const std::vector<ColoredPoint> points = {
      {Eigen::Vector3f(1.5f, -2.25f, 3.0f), 255, 128, 0},
      {Eigen::Vector3f(0.0f, 0.125f, -1.0f), 1, 2, 3}};
  const std::string ascii =
      EncodePly(points, PlyFormat::kAscii, "rfsurvey\nrun 7");
  EXPECT_EQ(ascii,
            "ply\nformat ascii 1.0\ncomment rfsurvey run 7\n"
            "element vertex 2\n"
            "property float x\nproperty float y\nproperty float z\n"
            "property uchar red\nproperty uchar green\nproperty uchar blue\n"
            "end_header\n"
            "1.5 -2.25 3 255 128 0\n"
            "0 0.125 -1 1 2 3\n");
  const std::string binary = EncodePly(points);
  const std::string header_end = "end_header\n";
  const size_t body = binary.find(header_end) + header_end.size();
  ASSERT_NE(binary.find("format binary_little_endian 1.0\n"),
            std::string::npos);
  ASSERT_EQ(binary.size() - body, 2u * 15);
  float x = 0, y = 0, z = 0;
  std::memcpy(&x, binary.data() + body, 4);
  std::memcpy(&y, binary.data() + body + 4, 4);
  std::memcpy(&z, binary.data() + body + 8, 4);
  EXPECT_EQ(x, 1.5f);
  EXPECT_EQ(y, -2.25f);
  EXPECT_EQ(z, 3.0f);
  EXPECT_EQ(static_cast<uint8_t>(binary[body + 12]), 255);
  EXPECT_EQ(static_cast<uint8_t>(binary[body + 13]), 128);
  EXPECT_EQ(static_cast<uint8_t>(binary[body + 29]), 3);
  EXPECT_NE(EncodePly({}).find("element vertex 0\n"), std::string::npos);
}

}  // namespace
}  // namespace rfs::slam
