#include "slam/qr_detection.h"

#include <gtest/gtest.h>

#define ZX_USE_UTF8
#include <ZXing/BarcodeFormat.h>
#include <ZXing/BitMatrix.h>
#include <ZXing/MultiFormatWriter.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "core/testing/test_env.h"
#include "slam/image_io.h"
#include "slam/testing/files.h"

namespace rfs::slam {
namespace {

RgbImage FromMat(const cv::Mat& bgr) {
  RgbImage image;
  image.width_px = bgr.cols;
  image.height_px = bgr.rows;
  image.bgr.resize(static_cast<size_t>(bgr.cols) * bgr.rows * 3);
  cv::Mat out(bgr.rows, bgr.cols, CV_8UC3, image.bgr.data());
  bgr.copyTo(out);
  return image;
}

cv::Mat ToMat(const RgbImage& image) {
  return cv::Mat(image.height_px,
                 image.width_px,
                 CV_8UC3,
                 const_cast<uint8_t*>(image.bgr.data()))
      .clone();
}

// A QR code drawn on a grey background: `module_px` pixels per module, the
// code's top-left outer corner at (x, y); its size in modules goes to
// `modules`.
RgbImage CodeImage(const std::string& text,
                   double module_px,
                   int width,
                   int height,
                   double x,
                   double y,
                   int* modules = nullptr) {
  ZXing::MultiFormatWriter writer(ZXing::BarcodeFormat::QRCode);
  writer.setMargin(0);
  writer.setEccLevel(1);  // M, as the simulator prints them.
  const ZXing::BitMatrix bits = writer.encode(text, 0, 0);
  const int n = bits.width();
  if (modules != nullptr) *modules = n;
  cv::Mat code(n, n, CV_8UC1);
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < n; ++c)
      code.at<uint8_t>(r, c) = bits.get(c, r) ? 20 : 235;
  }
  cv::Mat canvas(height, width, CV_8UC1, cv::Scalar(200));
  // Paper around the code (the quiet zone), then the code by an affine warp
  // that maps module (c, r) to pixel (x + c m, y + r m) with area sampling.
  const double m = module_px;
  cv::rectangle(canvas,
                cv::Point2d(x - 4 * m, y - 4 * m),
                cv::Point2d(x + (n + 4) * m, y + (n + 4) * m),
                cv::Scalar(235),
                cv::FILLED);
  cv::Mat big;
  cv::resize(code, big, cv::Size(n * 16, n * 16), 0, 0, cv::INTER_NEAREST);
  const cv::Mat affine = (cv::Mat_<double>(2, 3) << m / 16, 0, x, 0, m / 16, y);
  cv::warpAffine(big,
                 canvas,
                 affine,
                 canvas.size(),
                 cv::INTER_AREA,
                 cv::BORDER_TRANSPARENT);
  cv::Mat bgr;
  cv::cvtColor(canvas, bgr, cv::COLOR_GRAY2BGR);
  return FromMat(bgr);
}

TEST(QrDetectionTest, DecodesALandmarkWithItsCorners) {
  int modules = 0;
  const RgbImage image =
      CodeImage("i007 x40 y0 t90", 6.0, 640, 480, 200, 120, &modules);
  auto result = DetectQrCodes(image);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_EQ(result->sightings.size(), 1u) << result->Summary();
  const QrSighting& s = result->sightings[0];
  EXPECT_EQ(s.text, "i007 x40 y0 t90");
  ASSERT_TRUE(s.landmark.has_value());
  EXPECT_EQ(s.landmark->id.value(), 7);
  EXPECT_TRUE(s.warning.empty());
  // Modules of 6 px from (200, 120): outer corners within a pixel and a half
  // (zxing's corners are whole pixels).
  const double side = modules * 6.0;
  const Eigen::Vector2d expected[4] = {{200, 120},
                                       {200 + side, 120},
                                       {200 + side, 120 + side},
                                       {200, 120 + side}};
  for (int i = 0; i < 4; ++i) {
    EXPECT_LT((s.corners_px[static_cast<size_t>(i)] - expected[i]).norm(), 1.5)
        << "corner " << i << " "
        << s.corners_px[static_cast<size_t>(i)].transpose();
  }
  EXPECT_NEAR(s.Center().x(), 200 + side / 2, 1.0);
  EXPECT_GT(s.quality, 0.9);
  EXPECT_EQ(s.scale, 1.0);
}

TEST(QrDetectionTest, TextThatIsNotALandmarkIsAWarning) {
  const RgbImage image =
      CodeImage("https://example.org/room/42", 5.0, 640, 480, 100, 100);
  auto result = DetectQrCodes(image);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_EQ(result->sightings.size(), 1u);
  EXPECT_FALSE(result->sightings[0].landmark.has_value());
  EXPECT_NE(result->sightings[0].warning.find("QR landmark text"),
            std::string::npos)
      << result->sightings[0].warning;
}

TEST(QrDetectionTest, BlankImageAndBadInput) {
  RgbImage blank;
  blank.width_px = 64;
  blank.height_px = 48;
  blank.bgr.assign(64 * 48 * 3, 128);
  auto none = DetectQrCodes(blank);
  ASSERT_TRUE(none.ok());
  EXPECT_TRUE(none->sightings.empty());
  EXPECT_EQ(none->variants_run, 4);  // 2 binarisers x (native + 2x).

  blank.bgr.pop_back();
  EXPECT_EQ(DetectQrCodes(blank).status().code(), StatusCode::kInvalidArgument);
  QrDetectionOptions bad;
  bad.upscale_factors = {2.0, 1.5};
  blank.bgr.push_back(0);
  const Status s = DetectQrCodes(blank, bad).status();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.context(), "QrDetectionOptions.upscale_factors[1]");
  bad = QrDetectionOptions();
  bad.merge_distance_fraction = 0;
  EXPECT_EQ(DetectQrCodes(blank, bad).status().context(),
            "QrDetectionOptions.merge_distance_fraction");
  QrScheduleOptions schedule;
  EXPECT_TRUE(schedule.Validate().ok());
  schedule.every_k_frames = 0;
  EXPECT_EQ(schedule.Validate().context(), "QrScheduleOptions.every_k_frames");
}

// zxing's blackbox photos (../shared/data/qrcode-photos): per folder and
// rotation, at least as many images decode to their .txt as zxing's own
// QRCodeBlackBox{1,3,5}TestCase require (its PROVENANCE.md).
TEST(QrDetectionTest, RealPhotosMeetZxingsThresholds) {
  RFS_REQUIRE_DATASET(dir, "qrcode-photos");
  struct Folder {
    const char* name;
    int must_pass[4];  // At 0, 90, 180, 270 degrees.
  };
  const Folder folders[] = {{"qrcode-1", {17, 14, 17, 14}},
                            {"qrcode-3", {38, 39, 36, 39}},
                            {"qrcode-5", {19, 19, 19, 19}}};
  for (const Folder& folder : folders) {
    std::vector<std::filesystem::path> images;
    for (const auto& entry :
         std::filesystem::directory_iterator(dir / folder.name)) {
      if (entry.path().extension() == ".png") images.push_back(entry.path());
    }
    std::sort(images.begin(), images.end());
    ASSERT_FALSE(images.empty()) << folder.name;
    for (int rotation = 0; rotation < 4; ++rotation) {
      int passed = 0;
      std::vector<std::string> failed;
      for (const auto& path : images) {
        auto bytes = testing::ReadBytes(path);
        ASSERT_TRUE(bytes.ok()) << bytes.status();
        auto text = testing::ReadFileMaybeGz(
            std::filesystem::path(path).replace_extension(".txt"));
        ASSERT_TRUE(text.ok()) << text.status();
        auto image = DecodeRgb(*bytes);
        ASSERT_TRUE(image.ok()) << image.status();
        RgbImage rotated = *image;
        if (rotation > 0) {
          cv::Mat m;
          cv::rotate(ToMat(*image),
                     m,
                     rotation == 1   ? cv::ROTATE_90_CLOCKWISE
                     : rotation == 2 ? cv::ROTATE_180
                                     : cv::ROTATE_90_COUNTERCLOCKWISE);
          rotated = FromMat(m);
        }
        auto result = DetectQrCodes(rotated);
        ASSERT_TRUE(result.ok()) << result.status();
        bool ok = false;
        for (const QrSighting& s : result->sightings)
          ok = ok || s.text == *text;
        if (ok) {
          ++passed;
        } else {
          failed.push_back(path.filename().string());
        }
      }
      std::string list;
      for (const auto& f : failed) list += " " + f;
      std::printf(
          "%s at %d deg: %d of %zu decode (zxing requires %d); missed:%s\n",
          folder.name,
          90 * rotation,
          passed,
          images.size(),
          folder.must_pass[rotation],
          list.c_str());
      EXPECT_GE(passed, folder.must_pass[rotation])
          << folder.name << " at " << 90 * rotation << " deg";
    }
  }
}

TEST(QrScheduleTest, SparseFramesThenDenseAroundHits) {
  // Codes are legible in frames 40-47, 101-103 and 132-133; frame 130 has a
  // symbol that does not decode (a candidate).
  std::vector<size_t> examined;
  auto detect = [&](size_t f) -> StatusOr<QrFrameDetections> {
    examined.push_back(f);
    QrFrameDetections d;
    if ((f >= 40 && f <= 47) || (f >= 101 && f <= 103) ||
        (f >= 132 && f <= 133)) {
      d.sightings.push_back(QrSighting{});
    }
    if (f == 130) d.candidates = 1;
    return d;
  };
  QrScheduleOptions options;
  options.every_k_frames = 5;
  options.dense_radius_frames = 2;
  auto scan = ScanFramesForQr(200, {}, detect, options);
  ASSERT_TRUE(scan.ok()) << scan.status();
  std::vector<size_t> hits;
  for (const QrFrameSightings& f : scan->frames) hits.push_back(f.frame);
  // The first pass is followed from the grid's hits at 40 and 45, the last
  // from the candidate at 130; 101-103 lie between grid frames and are
  // missed.
  EXPECT_EQ(hits,
            (std::vector<size_t>{40, 41, 42, 43, 44, 45, 46, 47, 132, 133}));
  // 40 grid frames, 38-49 around the first pass (10 more), 128-134 around
  // the candidate and the last pass (6 more).
  EXPECT_EQ(scan->frames_examined, 56);
  EXPECT_EQ(scan->sightings, 10);
  std::vector<size_t> sorted = examined;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(std::adjacent_find(sorted.begin(), sorted.end()), sorted.end())
      << "a frame was examined twice";

  // A likely frame (a registry landmark predicted in view) seeds density.
  examined.clear();
  auto seeded = ScanFramesForQr(200, {102}, detect, options);
  ASSERT_TRUE(seeded.ok());
  EXPECT_EQ(seeded->sightings, 13);
  EXPECT_EQ(seeded->frames_examined, 56 + 5);  // 99 and 101-104.

  EXPECT_EQ(ScanFramesForQr(10, {10}, detect, options).status().code(),
            StatusCode::kInvalidArgument);
  auto failing = [](size_t f) -> StatusOr<QrFrameDetections> {
    if (f == 15) return DataLossError("corrupt JPEG");
    return QrFrameDetections{};
  };
  const Status s = ScanFramesForQr(100, {}, failing, options).status();
  EXPECT_EQ(s.code(), StatusCode::kDataLoss);
  EXPECT_EQ(s.context(), "frame 15");
}

}  // namespace
}  // namespace rfs::slam
