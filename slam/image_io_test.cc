#include "slam/image_io.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/testing/test_env.h"

namespace rfs::slam {
namespace {

std::vector<uint8_t> ReadBytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), {});
}

TEST(ImageIoTest, RoundTripsColourAndDepth) {
  RgbImage rgb;
  rgb.width_px = 4;
  rgb.height_px = 3;
  for (int i = 0; i < 36; ++i) rgb.bgr.push_back(static_cast<uint8_t>(7 * i));
  auto png = EncodePng(rgb);
  ASSERT_TRUE(png.ok()) << png.status();
  auto back = DecodeRgb(*png);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->width_px, 4);
  EXPECT_EQ(back->height_px, 3);
  EXPECT_EQ(back->bgr, rgb.bgr);

  DepthImage depth;
  depth.width_px = 5;
  depth.height_px = 2;
  depth.units = {0, 1, 500, 1000, 65535, 5000, 2, 3, 4, 9999};
  auto dpng = EncodePng(depth);
  ASSERT_TRUE(dpng.ok());
  auto dback = DecodeDepth(*dpng, 0.0002);
  ASSERT_TRUE(dback.ok()) << dback.status();
  EXPECT_EQ(dback->units, depth.units);
  EXPECT_DOUBLE_EQ(dback->meters_at(0, 1), 1.0);
}

TEST(ImageIoTest, JpegKeepsASmoothImageWithinAFewLevels) {
  RgbImage rgb;
  rgb.width_px = 32;
  rgb.height_px = 16;
  for (int y = 0; y < 16; ++y) {
    for (int x = 0; x < 32; ++x) {
      for (int c = 0; c < 3; ++c)
        rgb.bgr.push_back(static_cast<uint8_t>(3 * x + 4 * y + 20 * c));
    }
  }
  auto jpg = EncodeJpeg(rgb, 90);
  ASSERT_TRUE(jpg.ok()) << jpg.status();
  ASSERT_GE(jpg->size(), 3u);
  EXPECT_EQ((*jpg)[0], 0xff);
  EXPECT_EQ((*jpg)[1], 0xd8);  // SOI
  auto back = DecodeRgb(*jpg);
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->bgr.size(), rgb.bgr.size());
  int worst = 0;
  for (size_t i = 0; i < rgb.bgr.size(); ++i) {
    worst = std::max(worst, std::abs(back->bgr[i] - rgb.bgr[i]));
  }
  EXPECT_LE(worst, 3);  // Measured 2 at quality 90.
  EXPECT_LT(EncodeJpeg(rgb, 10)->size(), jpg->size());
  EXPECT_EQ(EncodeJpeg(rgb, 0).status().code(), StatusCode::kInvalidArgument);
  rgb.bgr.pop_back();
  EXPECT_EQ(EncodeJpeg(rgb, 90).status().code(), StatusCode::kInvalidArgument);
}

TEST(ImageIoTest, RefusesWhatIsNotAnImageOrNotDepth) {
  const std::vector<uint8_t> junk = {1, 2, 3, 4, 5};
  EXPECT_EQ(DecodeRgb(junk).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(DecodeRgb({}).status().code(), StatusCode::kInvalidArgument);
  // An 8-bit PNG is not a depth image: it would silently lose depth.
  RgbImage rgb{2, 2, std::vector<uint8_t>(12, 100)};
  auto png = EncodePng(rgb);
  ASSERT_TRUE(png.ok());
  auto depth = DecodeDepth(*png, 0.001);
  EXPECT_EQ(depth.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(depth.status().message().find("16-bit"), std::string::npos);
  EXPECT_FALSE(DecodeDepth(*png, 0).ok());
}

TEST(ImageIoTest, DecodesTumFrames) {
  RFS_REQUIRE_DATASET(dir, "tum-fr1-xyz");
  auto rgb = DecodeRgb(ReadBytes(dir / "rgb" / "1305031102.175304.png"));
  ASSERT_TRUE(rgb.ok()) << rgb.status();
  EXPECT_EQ(rgb->width_px, 640);
  EXPECT_EQ(rgb->height_px, 480);
  auto depth = DecodeDepth(ReadBytes(dir / "depth" / "1305031102.160407.png"),
                           1 / 5000.0);
  ASSERT_TRUE(depth.ok()) << depth.status();
  EXPECT_EQ(depth->width_px, 640);
  // A desk scene 0.5-3 m away: the median valid depth is in that range.
  std::vector<uint16_t> valid;
  for (uint16_t u : depth->units) {
    if (u > 0) valid.push_back(u);
  }
  ASSERT_GT(valid.size(), depth->units.size() / 2);
  std::nth_element(
      valid.begin(), valid.begin() + valid.size() / 2, valid.end());
  const double median_m = valid[valid.size() / 2] / 5000.0;
  EXPECT_GT(median_m, 0.5);
  EXPECT_LT(median_m, 3.0);
}

}  // namespace
}  // namespace rfs::slam
