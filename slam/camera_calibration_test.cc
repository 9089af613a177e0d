#include "slam/camera_calibration.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "core/testing/test_env.h"
#include "slam/image_io.h"

namespace rfs::slam {
namespace {

RgbImage Load(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), {});
  auto image = DecodeRgb(std::span<const uint8_t>(
      reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()));
  EXPECT_TRUE(image.ok()) << path << ": " << image.status();
  return image.ok() ? std::move(*image) : RgbImage{};
}

std::vector<RgbImage> ChessboardPhotos(const std::filesystem::path& dir) {
  std::vector<RgbImage> images;
  for (int i : {1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14}) {
    char name[32];
    std::snprintf(name, sizeof(name), "left%02d.jpg", i);
    images.push_back(Load(dir / name));
  }
  return images;
}

// A view that no single camera model explains: the photo bent by a strong
// pincushion about an off-centre point, so its corners still form a board
// but disagree with the other views' lens.
RgbImage Bent(const RgbImage& image, double kBend) {
  const int w = image.width_px, h = image.height_px;
  cv::Mat map_x(h, w, CV_32F), map_y(h, w, CV_32F);
  const double cx = 0.3 * w, cy = 0.4 * h, scale = 1.0 / (0.5 * w);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const double dx = (x - cx) * scale, dy = (y - cy) * scale;
      const double f = 1 - kBend * (dx * dx + dy * dy);
      map_x.at<float>(y, x) = static_cast<float>(cx + (x - cx) * f);
      map_y.at<float>(y, x) = static_cast<float>(cy + (y - cy) * f);
    }
  }
  RgbImage out = image;
  const cv::Mat in(h, w, CV_8UC3, const_cast<uint8_t*>(image.bgr.data()));
  cv::Mat dst(h, w, CV_8UC3, out.bgr.data());
  cv::remap(in, dst, map_x, map_y, cv::INTER_LINEAR);
  return out;
}

// Zhang's calibration on OpenCV's 13 sample photos (9x6 inner corners, 25
// mm squares): every view's corners are found and the mean reprojection
// error is below half a pixel (OpenCV's sample reports about 0.39 px with a
// fixed aspect ratio).
TEST(CameraCalibrationTest, OpenCvChessboardPhotos) {
  RFS_REQUIRE_DATASET(dir, "calib-chessboard-opencv");
  const std::vector<RgbImage> images = ChessboardPhotos(dir);
  CameraCalibrationOptions options;
  auto result = CalibrateCamera(images, options);
  ASSERT_TRUE(result.ok()) << result.status();
  std::printf("%s\n", result->Summary().c_str());
  ASSERT_EQ(result->views.size(), 13u);
  for (const CalibrationView& v : result->views) {
    EXPECT_TRUE(v.corners_found) << "view " << v.index;
    EXPECT_TRUE(v.used) << "view " << v.index << ": " << v.rejection;
    EXPECT_EQ(v.corners_px.size(), 54u);
    // left02.jpg, a steeply tilted board, is the worst at 1.2 px.
    EXPECT_LT(v.rms_error_px, 1.5) << "view " << v.index;
  }
  EXPECT_EQ(result->views_used, 13);
  EXPECT_LT(result->mean_view_error_px, 0.5);
  EXPECT_LT(result->rms_error_px, 0.5);
  // OpenCV's own calibration of these photos (its tutorial's output):
  // fx 536.07, fy 536.02, cx 342.37, cy 235.54.
  EXPECT_NEAR(result->camera.fx, 536.07, 0.5);
  EXPECT_NEAR(result->camera.cy, 235.54, 0.5);
  // A 640x480 lens with a 60-degree class field of view, principal point
  // near the centre; fx and fy agree (square pixels).
  const PinholeCamera& c = result->camera;
  EXPECT_EQ(c.width_px, 640);
  EXPECT_EQ(c.height_px, 480);
  EXPECT_GT(c.fx, 480);
  EXPECT_LT(c.fx, 600);
  EXPECT_NEAR(c.fx / c.fy, 1.0, 0.01);
  EXPECT_NEAR(c.cx, 320, 40);
  EXPECT_NEAR(c.cy, 240, 40);
  // The boards stand 0.2-1 m from the camera.
  for (const CalibrationView& v : result->views) {
    EXPECT_GT(v.camera_T_board.translation().z(), 0.1);
    EXPECT_LT(v.camera_T_board.translation().z(), 1.5);
  }

  options.fix_aspect_ratio = true;
  auto fixed = CalibrateCamera(images, options);
  ASSERT_TRUE(fixed.ok()) << fixed.status();
  std::printf("fixed aspect ratio: %s\n", fixed->Summary().c_str());
  EXPECT_DOUBLE_EQ(fixed->camera.fx, fixed->camera.fy);
  EXPECT_LT(fixed->mean_view_error_px, 0.5);
}

// Bad views are reported and left out: an image of another size, an image
// without the board, and a view bent so that no lens explains it (its
// corners are found, its reprojection error is far above the others').
TEST(CameraCalibrationTest, RejectsBadViews) {
  RFS_REQUIRE_DATASET(dir, "calib-chessboard-opencv");
  std::vector<RgbImage> images = ChessboardPhotos(dir);
  const RgbImage good = images[0];
  images.push_back(Load(dir / "left.jpg"));  // 612x459.
  RgbImage blank = good;
  std::fill(blank.bgr.begin(), blank.bgr.end(), uint8_t{128});
  images.push_back(blank);
  images.push_back(Bent(images[4], 0.05));
  auto result = CalibrateCamera(images, CameraCalibrationOptions{});
  ASSERT_TRUE(result.ok()) << result.status();
  std::printf("%s\n", result->Summary().c_str());
  ASSERT_EQ(result->views.size(), 16u);
  const CalibrationView& other_size = result->views[13];
  EXPECT_FALSE(other_size.used);
  EXPECT_NE(other_size.rejection.find("612x459"), std::string::npos)
      << other_size.rejection;
  const CalibrationView& no_board = result->views[14];
  EXPECT_FALSE(no_board.corners_found);
  EXPECT_FALSE(no_board.used);
  const CalibrationView& bent = result->views[15];
  EXPECT_TRUE(bent.corners_found);
  EXPECT_FALSE(bent.used);
  EXPECT_NE(bent.rejection.find("reprojection error"), std::string::npos)
      << bent.rejection << " (" << bent.rms_error_px << " px)";
  EXPECT_EQ(result->views_used, 13);
  EXPECT_LT(result->mean_view_error_px, 0.5);
  EXPECT_GE(result->rounds, 2);
}

TEST(CameraCalibrationTest, RefusesTooFewViewsAndBadOptions) {
  RFS_REQUIRE_DATASET(dir, "calib-chessboard-opencv");
  std::vector<RgbImage> images = ChessboardPhotos(dir);
  images.resize(2);
  auto few = CalibrateCamera(images, CameraCalibrationOptions{});
  ASSERT_FALSE(few.ok());
  EXPECT_EQ(few.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(few.status().message().find("2 usable views"), std::string::npos)
      << few.status();
  // The wrong board size finds nothing.
  CameraCalibrationOptions wrong;
  wrong.board.inner_corners_x = 7;
  wrong.board.inner_corners_y = 5;
  images = ChessboardPhotos(dir);
  images.resize(4);
  auto none = CalibrateCamera(images, wrong);
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.status().message().find("found in 0 of 4"), std::string::npos)
      << none.status();

  EXPECT_FALSE(CalibrateCamera({}, CameraCalibrationOptions{}).ok());
  CameraCalibrationOptions bad;
  bad.board.square_size_m = -1;
  EXPECT_EQ(CalibrateCamera(images, bad).status().context(),
            "ChessboardSpec.square_size_m");
}

TEST(CameraCalibrationTest, ParsesBoardSizes) {
  auto b = ParseBoardSize("9x6", 0.025);
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_EQ(b->inner_corners_x, 9);
  EXPECT_EQ(b->inner_corners_y, 6);
  EXPECT_DOUBLE_EQ(b->square_size_m, 0.025);
  EXPECT_TRUE(ParseBoardSize("11X8", 0.03).ok());
  for (const char* bad : {"9", "9x", "x6", "9x6x2", "nine", "6x6", "1x6"})
    EXPECT_FALSE(ParseBoardSize(bad, 0.025).ok()) << bad;
  EXPECT_FALSE(ParseBoardSize("9x6", 0).ok());
}

TEST(CameraCalibrationTest, OptionsNameTheFieldAndTheBadValue) {
  EXPECT_TRUE(CameraCalibrationOptions().Validate().ok());
  CameraCalibrationOptions o;
  o.board.inner_corners_y = 1;
  Status s = o.Validate();
  EXPECT_EQ(s.context(), "ChessboardSpec.inner_corners_y");
  EXPECT_NE(s.message().find("[2.0, 100.0]: 1"), std::string::npos) << s;
  o = CameraCalibrationOptions();
  o.board.inner_corners_y = o.board.inner_corners_x;
  EXPECT_EQ(o.Validate().context(), "ChessboardSpec");
  o = CameraCalibrationOptions();
  o.min_views = 2;
  EXPECT_EQ(o.Validate().context(), "CameraCalibrationOptions.min_views");
  auto read = CameraCalibrationOptions::Schema().Read(nlohmann::json::parse(
      R"({"board": {"inner_corners_x": 7, "inner_corners_y": 5},
          "fix_k3": true})"));
  ASSERT_TRUE(read.ok()) << read.status();
  EXPECT_EQ(read->board.inner_corners_x, 7);
  EXPECT_TRUE(read->fix_k3);
}

}  // namespace
}  // namespace rfs::slam
