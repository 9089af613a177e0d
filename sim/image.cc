#include "sim/image.h"

#include <exception>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

namespace rfs::sim {
namespace {

Status CheckSize(int width, int height, size_t have, size_t per_pixel) {
  if (width <= 0 || height <= 0 ||
      have != static_cast<size_t>(width) * height * per_pixel) {
    return InvalidArgumentError("image buffer does not match its " +
                                std::to_string(width) + "x" +
                                std::to_string(height) + " size");
  }
  return Status::Ok();
}

StatusOr<std::string> Encode(const char* ext,
                             const cv::Mat& mat,
                             const std::vector<int>& params) {
  std::vector<uint8_t> buf;
  try {
    if (!cv::imencode(ext, mat, buf, params))
      return InternalError(std::string("OpenCV could not encode a ") + ext);
  } catch (const std::exception& e) {
    return InternalError(std::string("OpenCV: ") + e.what());
  }
  return std::string(buf.begin(), buf.end());
}

// Decodes with cv::imdecode's `flags`; an empty Mat when OpenCV cannot read
// the bytes.
StatusOr<cv::Mat> Decode(std::string_view bytes, int flags) {
  try {
    const cv::Mat buf(1,
                      static_cast<int>(bytes.size()),
                      CV_8UC1,
                      const_cast<char*>(bytes.data()));
    return cv::imdecode(buf, flags);
  } catch (const std::exception& e) {
    return InvalidArgumentError(std::string("OpenCV: ") + e.what());
  }
}

// The values of `mat` row after row, without its rows' padding.
template <typename T>
std::vector<T> Pixels(const cv::Mat& mat) {
  const size_t row_values = static_cast<size_t>(mat.cols) * mat.channels();
  std::vector<T> out(row_values * mat.rows);
  for (int y = 0; y < mat.rows; ++y) {
    const T* row = mat.ptr<T>(y);
    std::copy(row, row + row_values, out.data() + y * row_values);
  }
  return out;
}

// A view of the image's pixels for cv::imencode, which does not write them.
cv::Mat BgrMat(const RgbImage& image) {
  return cv::Mat(image.height_px,
                 image.width_px,
                 CV_8UC3,
                 const_cast<uint8_t*>(image.bgr.data()));
}

}  // namespace

StatusOr<std::string> EncodeJpeg(const RgbImage& image, int quality) {
  RFS_RETURN_IF_ERROR(
      CheckSize(image.width_px, image.height_px, image.bgr.size(), 3));
  if (quality < 1 || quality > 100)
    return InvalidArgumentError("JPEG quality must be within [1, 100]");
  return Encode(".jpg", BgrMat(image), {cv::IMWRITE_JPEG_QUALITY, quality});
}

StatusOr<std::string> EncodePng(const RgbImage& image) {
  RFS_RETURN_IF_ERROR(
      CheckSize(image.width_px, image.height_px, image.bgr.size(), 3));
  return Encode(".png", BgrMat(image), {cv::IMWRITE_PNG_COMPRESSION, 6});
}

StatusOr<std::string> EncodeDepthPng(const DepthImage& image,
                                     int compression_level) {
  RFS_RETURN_IF_ERROR(
      CheckSize(image.width_px, image.height_px, image.units.size(), 1));
  if (compression_level < 0 || compression_level > 9)
    return InvalidArgumentError("PNG compression level must be within [0, 9]");
  const cv::Mat mat(image.height_px,
                    image.width_px,
                    CV_16UC1,
                    const_cast<uint16_t*>(image.units.data()));
  return Encode(".png", mat, {cv::IMWRITE_PNG_COMPRESSION, compression_level});
}

StatusOr<RgbImage> DecodeRgb(std::string_view bytes) {
  RFS_ASSIGN_OR_RETURN(const cv::Mat mat, Decode(bytes, cv::IMREAD_COLOR));
  if (mat.empty() || mat.type() != CV_8UC3)
    return InvalidArgumentError("not a JPEG or PNG colour image");
  RgbImage out;
  out.width_px = mat.cols;
  out.height_px = mat.rows;
  out.bgr = Pixels<uint8_t>(mat);
  return out;
}

StatusOr<DepthImage> DecodeDepthPng(std::string_view bytes,
                                    double scale_m_per_unit) {
  RFS_ASSIGN_OR_RETURN(const cv::Mat mat, Decode(bytes, cv::IMREAD_ANYDEPTH));
  if (mat.empty() || mat.type() != CV_16UC1)
    return InvalidArgumentError("not a 16-bit single-channel PNG");
  DepthImage out;
  out.width_px = mat.cols;
  out.height_px = mat.rows;
  out.scale_m_per_unit = scale_m_per_unit;
  out.units = Pixels<uint16_t>(mat);
  return out;
}

}  // namespace rfs::sim
