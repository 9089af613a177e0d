#include "slam/image_io.h"

#include <cstring>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "slam/internal/cv_image.h"

namespace rfs::slam {
namespace {

cv::Mat WrapBytes(std::span<const uint8_t> bytes) {
  // imdecode only reads its input; the const_cast never writes.
  return cv::Mat(1,
                 static_cast<int>(bytes.size()),
                 CV_8UC1,
                 const_cast<uint8_t*>(bytes.data()));
}

StatusOr<std::vector<uint8_t>> EncodeMat(const cv::Mat& mat,
                                         const char* ext = ".png",
                                         const std::vector<int>& params = {}) {
  std::vector<uint8_t> bytes;
  try {
    if (!cv::imencode(ext, mat, bytes, params)) {
      return InternalError(
          std::string("OpenCV could not encode the image as ") + ext);
    }
  } catch (const cv::Exception& e) {
    return InternalError(std::string("OpenCV: ") + e.what());
  }
  return bytes;
}

}  // namespace

StatusOr<RgbImage> DecodeRgb(std::span<const uint8_t> bytes) {
  if (bytes.empty()) return InvalidArgumentError("empty image bytes");
  cv::Mat decoded;
  try {
    decoded = cv::imdecode(WrapBytes(bytes), cv::IMREAD_COLOR);
  } catch (const cv::Exception& e) {
    return InternalError(std::string("OpenCV: ") + e.what());
  }
  if (decoded.empty()) {
    return InvalidArgumentError("the bytes do not decode as an image (" +
                                std::to_string(bytes.size()) + " bytes)");
  }
  RgbImage image;
  image.width_px = decoded.cols;
  image.height_px = decoded.rows;
  image.bgr.resize(static_cast<size_t>(decoded.total()) * 3);
  cv::Mat wrapped(decoded.rows, decoded.cols, CV_8UC3, image.bgr.data());
  decoded.copyTo(wrapped);
  return image;
}

StatusOr<DepthImage> DecodeDepth(std::span<const uint8_t> bytes,
                                 double scale_m_per_unit) {
  if (!(scale_m_per_unit > 0)) {
    return InvalidArgumentError("scale_m_per_unit must be positive, not " +
                                std::to_string(scale_m_per_unit));
  }
  if (bytes.empty()) return InvalidArgumentError("empty depth image bytes");
  cv::Mat decoded;
  try {
    decoded = cv::imdecode(WrapBytes(bytes), cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    return InternalError(std::string("OpenCV: ") + e.what());
  }
  if (decoded.empty()) {
    return InvalidArgumentError("the bytes do not decode as an image (" +
                                std::to_string(bytes.size()) + " bytes)");
  }
  if (decoded.type() != CV_16UC1) {
    return InvalidArgumentError(
        "a depth image must be 16-bit with one channel; this one has " +
        std::to_string(decoded.channels()) + " channel(s) of " +
        std::to_string(8 * decoded.elemSize1()) + " bits");
  }
  DepthImage image;
  image.width_px = decoded.cols;
  image.height_px = decoded.rows;
  image.scale_m_per_unit = scale_m_per_unit;
  image.units.resize(static_cast<size_t>(decoded.total()));
  cv::Mat wrapped(decoded.rows, decoded.cols, CV_16UC1, image.units.data());
  decoded.copyTo(wrapped);
  return image;
}

StatusOr<std::vector<uint8_t>> EncodePng(const RgbImage& image) {
  if (image.width_px <= 0 || image.height_px <= 0 ||
      image.bgr.size() != static_cast<size_t>(image.width_px) *
                              static_cast<size_t>(image.height_px) * 3) {
    return InvalidArgumentError("the colour buffer does not match the size");
  }
  return EncodeMat(internal::BgrView(image));
}

StatusOr<std::vector<uint8_t>> EncodeJpeg(const RgbImage& image, int quality) {
  if (image.width_px <= 0 || image.height_px <= 0 ||
      image.bgr.size() != static_cast<size_t>(image.width_px) *
                              static_cast<size_t>(image.height_px) * 3) {
    return InvalidArgumentError("the colour buffer does not match the size");
  }
  if (quality < 1 || quality > 100) {
    return InvalidArgumentError("JPEG quality must be within [1, 100]");
  }
  return EncodeMat(
      internal::BgrView(image), ".jpg", {cv::IMWRITE_JPEG_QUALITY, quality});
}

StatusOr<std::vector<uint8_t>> EncodePng(const DepthImage& image) {
  if (image.width_px <= 0 || image.height_px <= 0 ||
      image.units.size() != static_cast<size_t>(image.width_px) *
                                static_cast<size_t>(image.height_px)) {
    return InvalidArgumentError("the depth buffer does not match the size");
  }
  const cv::Mat mat(image.height_px,
                    image.width_px,
                    CV_16UC1,
                    const_cast<uint16_t*>(image.units.data()));
  return EncodeMat(mat);
}

}  // namespace rfs::slam
