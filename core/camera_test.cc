#include "core/camera.h"

#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>
#include <random>
#include <vector>

namespace rfs {
namespace {

// TUM freiburg1 RGB intrinsics and distortion (the dataset's documentation).
PinholeCamera Freiburg1() {
  PinholeCamera c;
  c.fx = 517.3;
  c.fy = 516.5;
  c.cx = 318.6;
  c.cy = 255.3;
  c.distortion = {0.2624, -0.9531, -0.0054, 0.0026, 1.1633};
  return c;
}

// The camera as OpenCV's projectPoints / undistortPoints take it: the matrix
// K and the coefficients (k1, k2, p1, p2, k3).
cv::Matx33d CvIntrinsics(const PinholeCamera& cam) {
  return cv::Matx33d(cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
}
std::vector<double> CvDistortion(const PinholeCamera& cam) {
  return {cam.distortion.k1,
          cam.distortion.k2,
          cam.distortion.p1,
          cam.distortion.p2,
          cam.distortion.k3};
}

TEST(CameraTest, ProjectMatchesOpenCv) {
  const PinholeCamera cam = Freiburg1();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> xy(-0.5, 0.5), z(0.6, 5.0);
  std::vector<cv::Point3d> points;
  for (int i = 0; i < 200; ++i) {
    const double d = z(rng);
    points.emplace_back(xy(rng) * d, xy(rng) * d * 0.75, d);
  }
  const cv::Matx33d k = CvIntrinsics(cam);
  const std::vector<double> dist = CvDistortion(cam);
  std::vector<cv::Point2d> expected;
  cv::projectPoints(
      points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k, dist, expected);
  for (size_t i = 0; i < points.size(); ++i) {
    auto px = cam.Project({points[i].x, points[i].y, points[i].z});
    ASSERT_TRUE(px.has_value());
    EXPECT_NEAR(px->x(), expected[i].x, 1e-9);
    EXPECT_NEAR(px->y(), expected[i].y, 1e-9);
  }
}

TEST(CameraTest, UnprojectInvertsProjectAndMatchesOpenCv) {
  const PinholeCamera cam = Freiburg1();
  const cv::Matx33d k = CvIntrinsics(cam);
  const std::vector<double> dist = CvDistortion(cam);
  std::vector<cv::Point2d> pixels, normalized;
  for (int v = 20; v < 480; v += 60) {
    for (int u = 20; u < 640; u += 60) pixels.emplace_back(u, v);
  }
  cv::undistortPoints(pixels, normalized, k, dist);
  for (size_t i = 0; i < pixels.size(); ++i) {
    const Eigen::Vector2d px(pixels[i].x, pixels[i].y);
    const Eigen::Vector3d ray = cam.Unproject(px);
    // OpenCV's undistortPoints stops after 5 iterations; ours converges
    // further.
    EXPECT_NEAR(ray.x(), normalized[i].x, 2e-3);
    EXPECT_NEAR(ray.y(), normalized[i].y, 2e-3);
    const auto back = cam.Project(ray * 2.0);
    ASSERT_TRUE(back.has_value());
    EXPECT_NEAR((*back - px).norm(), 0, 1e-6) << "pixel " << px.transpose();
  }
}

TEST(CameraTest, DepthPixelToPointWithoutDistortion) {
  PinholeCamera cam;  // fx=fy=525, c=(319.5, 239.5)
  const Eigen::Vector3d p =
      cam.DepthPixelToPoint({319.5 + 52.5, 239.5 - 105.0}, 2.0);
  EXPECT_NEAR(p.x(), 0.2, 1e-12);
  EXPECT_NEAR(p.y(), -0.4, 1e-12);
  EXPECT_NEAR(p.z(), 2.0, 1e-12);
  EXPECT_FALSE(cam.Project({0, 0, -1}).has_value());
  EXPECT_FALSE(cam.Project({0, 0, 0}).has_value());
}

TEST(CameraTest, ValidateNamesTheField) {
  PinholeCamera cam;
  cam.fy = 0;
  Status s = cam.Validate();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.context(), "fy");
  EXPECT_TRUE(PinholeCamera().Validate().ok());
}

}  // namespace
}  // namespace rfs
