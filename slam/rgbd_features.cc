// Sparse visual features of an RGB-D frame (SIFT, or ORB as a faster
// option) with a valid 3D point each, and their brute-force matching with
// Lowe's ratio test and mutual consistency.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <utility>
#include <vector>

#include "slam/internal/cv_image.h"
#include "slam/internal/rgbd_motion.h"
#include "slam/rgbd_odometry.h"

namespace rfs::slam {

using internal::Clock;
using internal::kOrbDescriptorBytes;
using internal::kSiftDescriptorFloats;
using internal::MsSince;

struct FeatureExtractor::Impl {
  FeatureOptions options;
  cv::Ptr<cv::Feature2D> detector;
  cv::Mat grey;
  cv::Mat half;
};

FeatureExtractor::FeatureExtractor(std::unique_ptr<Impl> impl)
    : impl_(std::move(impl)) {}
FeatureExtractor::FeatureExtractor(FeatureExtractor&&) noexcept = default;
FeatureExtractor& FeatureExtractor::operator=(FeatureExtractor&&) noexcept =
    default;
FeatureExtractor::~FeatureExtractor() = default;

const FeatureOptions& FeatureExtractor::options() const {
  return impl_->options;
}

StatusOr<FeatureExtractor> FeatureExtractor::Create(
    const FeatureOptions& options) {
  RFS_RETURN_IF_ERROR(options.Validate());
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  try {
    if (options.type == FeatureType::kSift) {
      impl->detector = cv::SIFT::create(options.max_features,
                                        options.sift_octave_layers,
                                        options.sift_contrast_threshold,
                                        options.sift_edge_threshold,
                                        options.sift_sigma);
    } else {
      impl->detector =
          cv::ORB::create(options.max_features,
                          static_cast<float>(options.orb_scale_factor),
                          options.orb_levels,
                          31,
                          0,
                          2,
                          cv::ORB::HARRIS_SCORE,
                          31,
                          options.orb_fast_threshold);
    }
  } catch (const cv::Exception& e) {
    return InternalError(std::string("OpenCV: ") + e.what(), "features");
  }
  return FeatureExtractor(std::move(impl));
}

StatusOr<FrameFeatures> FeatureExtractor::Extract(const RgbdFrame& frame) {
  const auto start = Clock::now();
  Impl& m = *impl_;
  const int w = frame.camera.width_px;
  const int h = frame.camera.height_px;
  RFS_RETURN_IF_ERROR(frame.CheckSizes("features"));
  FrameFeatures out;
  out.type = m.options.type;
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  try {
    cv::cvtColor(internal::BgrView(frame.rgb), m.grey, cv::COLOR_BGR2GRAY);
    if (m.options.type == FeatureType::kSift && !m.options.sift_double_image) {
      cv::resize(m.grey, m.half, cv::Size(w / 2, h / 2), 0, 0, cv::INTER_AREA);
      m.detector->detectAndCompute(
          m.half, cv::noArray(), keypoints, descriptors);
      // Half-image pixel i averages full pixels 2i and 2i + 1.
      for (cv::KeyPoint& k : keypoints) {
        k.pt.x = 2 * k.pt.x + 0.5f;
        k.pt.y = 2 * k.pt.y + 0.5f;
        k.size *= 2;
      }
    } else {
      m.detector->detectAndCompute(
          m.grey, cv::noArray(), keypoints, descriptors);
    }
  } catch (const cv::Exception& e) {
    return InternalError(std::string("OpenCV: ") + e.what(), "features");
  }
  out.detected = static_cast<int>(keypoints.size());
  // A canonical order (by position), so that the result does not depend on
  // how OpenCV's parallel loops happened to split the work.
  std::vector<int> order(keypoints.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    const cv::KeyPoint& ka = keypoints[a];
    const cv::KeyPoint& kb = keypoints[b];
    if (ka.pt.y != kb.pt.y) return ka.pt.y < kb.pt.y;
    if (ka.pt.x != kb.pt.x) return ka.pt.x < kb.pt.x;
    if (ka.size != kb.size) return ka.size < kb.size;
    if (ka.angle != kb.angle) return ka.angle < kb.angle;
    return ka.response > kb.response;
  });
  const float spread = static_cast<float>(m.options.max_depth_spread_fraction);
  for (int i : order) {
    const cv::KeyPoint& k = keypoints[i];
    const int x = static_cast<int>(std::lround(k.pt.x));
    const int y = static_cast<int>(std::lround(k.pt.y));
    if (x < 1 || y < 1 || x >= w - 1 || y >= h - 1) {
      ++out.without_depth;
      continue;
    }
    const float z = frame.depth_at(x, y);
    if (z <= 0) {
      ++out.without_depth;
      continue;
    }
    float lo = z, hi = z;
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        const float d = frame.depth_at(x + dx, y + dy);
        if (d <= 0) continue;
        lo = std::min(lo, d);
        hi = std::max(hi, d);
      }
    }
    if (hi - lo > spread * z) {
      ++out.on_depth_edge;
      continue;
    }
    Keypoint3d kp;
    kp.pixel = Eigen::Vector2f(k.pt.x, k.pt.y);
    kp.point_m = frame.PointAt(k.pt.x, k.pt.y, z);
    kp.size_px = k.size;
    out.keypoints.push_back(kp);
    if (m.options.type == FeatureType::kSift) {
      const float* row = descriptors.ptr<float>(i);
      out.sift_descriptors.insert(
          out.sift_descriptors.end(), row, row + kSiftDescriptorFloats);
    } else {
      const uint8_t* row = descriptors.ptr<uint8_t>(i);
      out.orb_descriptors.insert(
          out.orb_descriptors.end(), row, row + kOrbDescriptorBytes);
    }
  }
  out.elapsed_ms = MsSince(start);
  return out;
}

namespace internal {

StatusOr<std::vector<Match>> MatchFeatures(const FrameFeatures& reference,
                                           const FrameFeatures& current,
                                           const MatchingOptions& options) {
  const int nr = static_cast<int>(reference.keypoints.size());
  const int nc = static_cast<int>(current.keypoints.size());
  std::vector<Match> matches;
  if (nr < 2 || nc < 1) return matches;
  cv::Mat dist;
  try {
    if (reference.type == FeatureType::kSift) {
      const cv::Mat r(nr,
                      kSiftDescriptorFloats,
                      CV_32F,
                      const_cast<float*>(reference.sift_descriptors.data()));
      const cv::Mat c(nc,
                      kSiftDescriptorFloats,
                      CV_32F,
                      const_cast<float*>(current.sift_descriptors.data()));
      cv::batchDistance(c, r, dist, CV_32F, cv::noArray(), cv::NORM_L2SQR);
    } else {
      const cv::Mat r(nr,
                      kOrbDescriptorBytes,
                      CV_8U,
                      const_cast<uint8_t*>(reference.orb_descriptors.data()));
      const cv::Mat c(nc,
                      kOrbDescriptorBytes,
                      CV_8U,
                      const_cast<uint8_t*>(current.orb_descriptors.data()));
      cv::Mat hamming;
      cv::batchDistance(c, r, hamming, CV_32S, cv::noArray(), cv::NORM_HAMMING);
      hamming.convertTo(dist, CV_32F);
    }
  } catch (const cv::Exception& e) {
    return InternalError(std::string("OpenCV: ") + e.what(), "matching");
  }
  // The ratio test on squared L2 compares squares; Hamming counts compare
  // as they are.
  const double ratio = reference.type == FeatureType::kSift
                           ? options.ratio * options.ratio
                           : options.ratio;
  std::vector<int> best_of_column(static_cast<size_t>(nr), -1);
  if (options.mutual) {
    std::vector<float> best(static_cast<size_t>(nr),
                            std::numeric_limits<float>::infinity());
    for (int i = 0; i < nc; ++i) {
      const float* row = dist.ptr<float>(i);
      for (int j = 0; j < nr; ++j) {
        if (row[j] < best[j]) {
          best[j] = row[j];
          best_of_column[j] = i;
        }
      }
    }
  }
  for (int i = 0; i < nc; ++i) {
    const float* row = dist.ptr<float>(i);
    int best = -1;
    float d1 = std::numeric_limits<float>::infinity();
    float d2 = d1;
    for (int j = 0; j < nr; ++j) {
      if (row[j] < d1) {
        d2 = d1;
        d1 = row[j];
        best = j;
      } else if (row[j] < d2) {
        d2 = row[j];
      }
    }
    if (best < 0 || !(d1 < ratio * d2)) continue;
    if (options.mutual && best_of_column[best] != i) continue;
    matches.push_back({best, i});
  }
  return matches;
}

}  // namespace internal
}  // namespace rfs::slam
