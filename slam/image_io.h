#ifndef RFS_SLAM_IMAGE_IO_H_
#define RFS_SLAM_IMAGE_IO_H_

#include <cstdint>
#include <span>
#include <vector>

#include "core/image.h"
#include "core/status.h"

namespace rfs::slam {

// Decodes a colour image (JPEG, PNG, anything OpenCV's imdecode reads) into
// BGR bytes. Grey images are expanded to three channels, alpha is dropped and
// 16-bit colour is scaled to 8 bits. Errors: InvalidArgument for empty input
// or bytes that do not decode; Internal for an OpenCV exception.
StatusOr<RgbImage> DecodeRgb(std::span<const uint8_t> bytes);

// Decodes a 16-bit single-channel depth PNG (Kinect/OpenNI millimetres, TUM's
// 1/5000 m units) without any conversion; `scale_m_per_unit` is stored with
// it (from the manifest's depth_scale_m_per_unit). Errors: InvalidArgument for
// bytes that do not decode, for an image that is not 16-bit with one channel
// (an 8-bit image would silently lose depth), or for a scale that is not
// positive; Internal for an OpenCV exception.
StatusOr<DepthImage> DecodeDepth(std::span<const uint8_t> bytes,
                                 double scale_m_per_unit);

// Encodes a BGR image / 16-bit depth image as PNG bytes (for tests, plots and
// exports; the caller writes them). Errors: InvalidArgument for an image whose
// buffer does not match its size; Internal when OpenCV fails.
StatusOr<std::vector<uint8_t>> EncodePng(const RgbImage& image);
StatusOr<std::vector<uint8_t>> EncodePng(const DepthImage& image);
// A baseline JPEG at `quality` (1-100; raising it gives larger, sharper
// files), for thumbnails. InvalidArgument for a bad buffer or quality.
StatusOr<std::vector<uint8_t>> EncodeJpeg(const RgbImage& image, int quality);

}  // namespace rfs::slam

#endif  // RFS_SLAM_IMAGE_IO_H_
