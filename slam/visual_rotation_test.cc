#include "slam/visual_rotation.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <numbers>
#include <numeric>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "core/angle.h"
#include "core/testing/test_env.h"
#include "slam/evaluation.h"
#include "slam/image_io.h"
#include "slam/testing/datasets.h"

namespace rfs::slam {
namespace {

std::string ReadText(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

RgbImage FromMat(const cv::Mat& bgr) {
  RgbImage image;
  image.width_px = bgr.cols;
  image.height_px = bgr.rows;
  image.bgr.assign(bgr.data, bgr.data + bgr.total() * 3);
  return image;
}

// A textured scene: smoothed random noise plus random rectangles, so that
// Shi-Tomasi finds corners everywhere.
cv::Mat Texture(int width, int height, uint64_t seed) {
  cv::RNG rng(seed);
  cv::Mat noise(height, width, CV_8UC3);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(noise, noise, cv::Size(0, 0), 2.0);
  for (int k = 0; k < 300; ++k) {
    const cv::Point a(rng.uniform(0, width), rng.uniform(0, height));
    const cv::Point b = a + cv::Point(rng.uniform(5, 40), rng.uniform(5, 40));
    cv::rectangle(
        noise,
        a,
        b,
        cv::Scalar(
            rng.uniform(0, 255), rng.uniform(0, 255), rng.uniform(0, 255)),
        cv::FILLED);
  }
  return noise;
}

// The image a camera sees after turning left by yaw about its vertical axis
// in a scene at infinity (any scene, for a pure rotation): x1 = K R K^-1 x0
// with R = R_y(yaw), the camera-1-from-camera-0 rotation.
cv::Mat WarpByYaw(const cv::Mat& image,
                  const PinholeCamera& camera,
                  double yaw) {
  cv::Matx33d k(camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
  const double c = std::cos(yaw), s = std::sin(yaw);
  cv::Matx33d r(c, 0, s, 0, 1, 0, -s, 0, c);
  const cv::Matx33d h = k * r * k.inv();
  cv::Mat out;
  cv::warpPerspective(image, out, cv::Mat(h), image.size(), cv::INTER_LINEAR);
  return out;
}

// Pure yaws from 0 to 8 degrees (3 frames of the robot's 0.46 rad/s turn at
// 10 Hz) are recovered within 0.3 degree; measured errors are below 0.02
// degree (bilinear resampling of the warp is the only error source).
TEST(VisualRotationTest, RecoversSyntheticYaw) {
  PinholeCamera camera;  // 640x480, f 525, no distortion.
  const cv::Mat scene = Texture(640, 480, 11);
  auto estimator = VisualRotationEstimator::Create(camera);
  ASSERT_TRUE(estimator.ok());
  for (const double deg : {-5.0, -2.6, -0.4, 0.0, 0.7, 1.5, 3.0, 8.0}) {
    const double yaw = DegToRad(deg);
    auto result = estimator->Estimate(FromMat(scene),
                                      FromMat(WarpByYaw(scene, camera, yaw)));
    ASSERT_TRUE(result.ok()) << result.status();
    ASSERT_TRUE(result->yaw_rad.has_value())
        << deg << ": " << result->Summary();
    EXPECT_NEAR(RadToDeg(*result->yaw_rad), deg, 0.3) << result->Summary();
    // A pure rotation: every track agrees, except those of corners that the
    // turn moves out of the image or onto the warp's black border (at 8
    // degrees, 74 px: 0.57 of the tracks agree).
    EXPECT_GT(result->confidence, std::abs(deg) <= 5 ? 0.8 : 0.5)
        << deg << ": " << result->Summary();
  }
  // Streaming through a slow turn gives the same per-frame yaws.
  estimator->Reset();
  for (int k = 0; k < 4; ++k) {
    auto result = estimator->AddFrame(
        FromMat(WarpByYaw(scene, camera, DegToRad(1.5 * k))));
    ASSERT_TRUE(result.ok());
    if (k == 0) {
      EXPECT_FALSE(result->yaw_rad.has_value());
      continue;
    }
    ASSERT_TRUE(result->yaw_rad.has_value()) << result->Summary();
    EXPECT_NEAR(RadToDeg(*result->yaw_rad), 1.5, 0.3);
  }
}

TEST(VisualRotationTest, RefusesBlankAndUnrelatedImages) {
  PinholeCamera camera;
  const cv::Mat blank(480, 640, CV_8UC3, cv::Scalar(128, 128, 128));
  auto result = EstimateVisualRotation(FromMat(blank), FromMat(blank), camera);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_FALSE(result->yaw_rad.has_value());
  EXPECT_EQ(result->features_detected, 0);
  EXPECT_FALSE(result->refusal.empty());
  // Two unrelated textures: tracks scatter, no peak wins.
  auto unrelated = EstimateVisualRotation(
      FromMat(Texture(640, 480, 1)), FromMat(Texture(640, 480, 2)), camera);
  ASSERT_TRUE(unrelated.ok());
  EXPECT_FALSE(unrelated->yaw_rad.has_value()) << unrelated->Summary();
  // Wrong size for the camera.
  const cv::Mat small(240, 320, CV_8UC3, cv::Scalar(0, 0, 0));
  EXPECT_EQ(EstimateVisualRotation(FromMat(small), FromMat(small), camera)
                .status()
                .code(),
            StatusCode::kInvalidArgument);
}

struct TumFrame {
  Time t;
  std::filesystem::path image;
};

// A TUM folder's image list (`rgb.txt` or `depth.txt`: time and file a line).
std::vector<TumFrame> ReadTumList(const std::filesystem::path& dir,
                                  const std::string& list) {
  std::vector<TumFrame> frames;
  std::istringstream in(ReadText(dir / list));
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::string stamp, file;
    fields >> stamp >> file;
    auto t = ParseSeconds(stamp);
    if (t.ok()) frames.push_back({*t, dir / file});
  }
  return frames;
}

std::optional<Rigid3d> GroundTruthAt(const Trajectory& gt, Time t) {
  const auto it = std::lower_bound(
      gt.begin(), gt.end(), t, [](const StampedPose& p, Time v) {
        return p.t < v;
      });
  if (it == gt.begin() || it == gt.end()) return std::nullopt;
  const StampedPose& b = *it;
  const StampedPose& a = *(it - 1);
  return Interpolate(a.frame_T_body,
                     b.frame_T_body,
                     (t - a.t).seconds() / (b.t - a.t).seconds());
}

std::vector<uint8_t> ReadBytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), {});
}

// The yaw the votes would show if tracking were perfect, given the camera's
// whole motion (rotation and translation, from the ground truth) and the
// depth at the corners: each corner's 3D point is moved into the second
// camera and its azimuth change taken, as a vote; the median vote is the
// prediction. Translation (fr1_xyz moves the camera 1-2 cm per frame towards
// the desk) makes it differ from the rotation-only ground-truth yaw.
double PredictedYawDeg(const RgbImage& image,
                       const DepthImage& depth,
                       const PinholeCamera& camera,
                       const Rigid3d& camera0_T_camera1) {
  const cv::Mat bgr(image.height_px,
                    image.width_px,
                    CV_8UC3,
                    const_cast<uint8_t*>(image.bgr.data()));
  cv::Mat grey;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  const VisualRotationOptions options;
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(grey,
                          corners,
                          options.max_features,
                          options.feature_quality,
                          options.min_feature_distance_px);
  std::vector<double> votes;
  for (const cv::Point2f& c : corners) {
    const int u = static_cast<int>(std::lround(c.x));
    const int v = static_cast<int>(std::lround(c.y));
    const double z = depth.meters_at(u, v);
    if (z <= 0) continue;
    const Eigen::Vector3d ray = camera.Unproject(Eigen::Vector2d(c.x, c.y));
    const Eigen::Vector3d p1 = camera0_T_camera1.inverse() * (ray * z);
    votes.push_back(std::atan(p1.x() / p1.z()) - std::atan(ray.x()));
  }
  std::nth_element(
      votes.begin(), votes.begin() + votes.size() / 2, votes.end());
  return RadToDeg(votes[votes.size() / 2]);
}

// On the 37 TUM fr1_xyz frames (30 Hz, hand-held Kinect moving towards a
// desk), each consecutive pair's estimate is compared with the ground-truth
// yaw about the camera's vertical axis (CameraYawChange of the motion-capture
// poses interpolated at the image times). Measured with the default options:
// no refusal, |error| median 0.12 deg and at most 0.22 deg, mean error -0.10
// deg. The bias is the translation's: the prediction from the full motion
// (PredictedYawDeg) is within 0.055 deg of the estimates on average, against
// 0.11 deg for the rotation-only truth. The bounds below leave 30-40 %
// headroom on these figures.
TEST(VisualRotationTest, TumFr1XyzConsecutiveFrames) {
  RFS_REQUIRE_DATASET(dir, "tum-fr1-xyz");
  auto gt =
      ParseTumTrajectory(ReadText(dir / "groundtruth.txt"), "groundtruth.txt");
  ASSERT_TRUE(gt.ok()) << gt.status();
  const std::vector<TumFrame> frames = ReadTumList(dir, "rgb.txt");
  ASSERT_EQ(frames.size(), 37u);
  const std::vector<TumFrame> depth_frames = ReadTumList(dir, "depth.txt");
  ASSERT_FALSE(depth_frames.empty());
  const PinholeCamera camera = testing::TumFreiburg1Camera();
  auto estimator = VisualRotationEstimator::Create(camera);
  ASSERT_TRUE(estimator.ok()) << estimator.status();
  std::vector<double> abs_errors, abs_vs_predicted;
  double sum_error = 0;
  std::optional<RgbImage> previous;
  for (size_t i = 0; i < frames.size(); ++i) {
    auto image = DecodeRgb(ReadBytes(frames[i].image));
    ASSERT_TRUE(image.ok()) << image.status();
    auto result = estimator->AddFrame(*image);
    ASSERT_TRUE(result.ok()) << result.status();
    if (i == 0) {
      EXPECT_FALSE(result->yaw_rad.has_value());
      previous = std::move(*image);
      continue;
    }
    ASSERT_TRUE(result->yaw_rad.has_value()) << i << ": " << result->Summary();
    const auto g0 = GroundTruthAt(*gt, frames[i - 1].t);
    const auto g1 = GroundTruthAt(*gt, frames[i].t);
    ASSERT_TRUE(g0 && g1);
    const double truth = RadToDeg(CameraYawChange(*g0, *g1));
    const double estimate = RadToDeg(*result->yaw_rad);
    // The depth image nearest in time to the earlier frame.
    const TumFrame* nearest = &depth_frames[0];
    for (const TumFrame& d : depth_frames) {
      if (std::llabs((d.t - frames[i - 1].t).ns()) <
          std::llabs((nearest->t - frames[i - 1].t).ns())) {
        nearest = &d;
      }
    }
    auto depth = DecodeDepth(ReadBytes(nearest->image), 1 / 5000.0);
    ASSERT_TRUE(depth.ok()) << depth.status();
    const double predicted =
        PredictedYawDeg(*previous, *depth, camera, g0->inverse() * *g1);
    abs_errors.push_back(std::abs(estimate - truth));
    abs_vs_predicted.push_back(std::abs(estimate - predicted));
    sum_error += estimate - truth;
    previous = std::move(*image);
  }
  ASSERT_EQ(abs_errors.size(), 36u);
  const double mean_abs =
      std::accumulate(abs_errors.begin(), abs_errors.end(), 0.0) / 36;
  const double mean_abs_predicted =
      std::accumulate(abs_vs_predicted.begin(), abs_vs_predicted.end(), 0.0) /
      36;
  std::sort(abs_errors.begin(), abs_errors.end());
  const double median = 0.5 * (abs_errors[17] + abs_errors[18]);
  std::printf(
      "TUM fr1_xyz visual rotation: |error| median %.3f deg, max %.3f "
      "deg, mean error %+.3f deg, mean |est - predicted from full "
      "motion| %.3f deg\n",
      median,
      abs_errors.back(),
      sum_error / 36,
      mean_abs_predicted);
  EXPECT_LT(median, 0.16);
  EXPECT_LT(abs_errors.back(), 0.3);
  // The translation explains the error: the estimates follow the full motion
  // more closely than the rotation alone.
  EXPECT_LT(mean_abs_predicted, 0.08);
  EXPECT_LT(mean_abs_predicted, 0.7 * mean_abs);
}

}  // namespace
}  // namespace rfs::slam
