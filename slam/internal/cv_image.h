#ifndef RFS_SLAM_INTERNAL_CV_IMAGE_H_
#define RFS_SLAM_INTERNAL_CV_IMAGE_H_

#include <cstdint>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "core/image.h"

namespace rfs::slam::internal {

// The image's BGR bytes as a CV_8UC3 Mat without a copy, for OpenCV calls
// that only read it (the Mat must not outlive the image). The caller has
// checked that the buffer matches the size.
inline cv::Mat BgrView(const RgbImage& image) {
  return cv::Mat(image.height_px,
                 image.width_px,
                 CV_8UC3,
                 const_cast<uint8_t*>(image.bgr.data()));
}

// The image in 8-bit grey (cv::COLOR_BGR2GRAY). OpenCV may throw.
inline cv::Mat GreyOf(const RgbImage& image) {
  cv::Mat grey;
  cv::cvtColor(BgrView(image), grey, cv::COLOR_BGR2GRAY);
  return grey;
}

}  // namespace rfs::slam::internal

#endif  // RFS_SLAM_INTERNAL_CV_IMAGE_H_
