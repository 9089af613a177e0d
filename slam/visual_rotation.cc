#include "slam/visual_rotation.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <vector>

#include "slam/internal/cv_image.h"

namespace rfs::slam {
namespace {

// The median; reorders v.
double Median(std::vector<double>& v) {
  const size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(m), v.end());
  const double hi = v[m];
  if (v.size() % 2 == 1) return hi;
  const double lo =
      *std::max_element(v.begin(), v.begin() + static_cast<long>(m));
  return 0.5 * (lo + hi);
}

double NormalizedX(const PinholeCamera& camera, const cv::Point2f& pixel) {
  const Eigen::Vector2d distorted((pixel.x - camera.cx) / camera.fx,
                                  (pixel.y - camera.cy) / camera.fy);
  return camera.distortion.IsZero() ? distorted.x()
                                    : camera.Undistort(distorted).x();
}

}  // namespace

std::string VisualRotationResult::Summary() const {
  char buffer[256];
  if (yaw_rad) {
    std::snprintf(buffer,
                  sizeof(buffer),
                  "yaw %.4f deg (confidence %.2f, %d/%d tracks agree, spread "
                  "%.3f deg, %d corners, %.2f ms)",
                  *yaw_rad * 180.0 / std::numbers::pi,
                  confidence,
                  features_agreeing,
                  features_tracked,
                  spread_rad * 180.0 / std::numbers::pi,
                  features_detected,
                  elapsed_ms);
  } else {
    std::snprintf(buffer,
                  sizeof(buffer),
                  "refused: %s (%d corners, %d tracks, %.2f ms)",
                  refusal.c_str(),
                  features_detected,
                  features_tracked,
                  elapsed_ms);
  }
  return buffer;
}

struct VisualRotationEstimator::Impl {
  PinholeCamera camera;
  VisualRotationOptions options;
  // Buffers kept between calls (cv::Mat reuses its allocation when the size
  // and type match). Slot `current` holds the earlier frame of the pair.
  cv::Mat grey[2];
  std::vector<cv::Mat> pyramid[2];
  std::vector<cv::Point2f> corners[2];
  int current = 0;
  bool has_previous = false;
  std::vector<cv::Point2f> tracked, back;
  std::vector<uchar> status, back_status;
  std::vector<float> error;
  std::vector<double> votes, agreeing, deviations;
  std::vector<int> histogram;

  Status CheckImage(const RgbImage& image) const {
    if (image.width_px != camera.width_px ||
        image.height_px != camera.height_px ||
        image.bgr.size() != static_cast<size_t>(image.width_px) *
                                static_cast<size_t>(image.height_px) * 3) {
      return InvalidArgumentError(
          "image of " + std::to_string(image.width_px) + "x" +
          std::to_string(image.height_px) + " px does not match the " +
          std::to_string(camera.width_px) + "x" +
          std::to_string(camera.height_px) + " camera (or its buffer size)");
    }
    return Status::Ok();
  }

  // Grey image and pyramid of `image` into slot k.
  void Prepare(const RgbImage& image, int k) {
    cv::cvtColor(internal::BgrView(image), grey[k], cv::COLOR_BGR2GRAY);
    cv::buildOpticalFlowPyramid(
        grey[k],
        pyramid[k],
        cv::Size(options.lk_window_px, options.lk_window_px),
        options.lk_pyramid_levels);
  }

  void Detect(int k) {
    cv::goodFeaturesToTrack(grey[k],
                            corners[k],
                            options.max_features,
                            options.feature_quality,
                            options.min_feature_distance_px,
                            cv::noArray(),
                            options.feature_block_size_px,
                            /*useHarrisDetector=*/false);
  }

  // Tracks corners[from] from slot `from` into slot `to` and votes.
  VisualRotationResult Track(int from, int to);
};

VisualRotationResult VisualRotationEstimator::Impl::Track(int from, int to) {
  VisualRotationResult result;
  const std::vector<cv::Point2f>& start = corners[from];
  result.features_detected = static_cast<int>(start.size());
  votes.clear();
  if (!start.empty()) {
    const cv::Size window(options.lk_window_px, options.lk_window_px);
    const cv::TermCriteria criteria(
        cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
        options.lk_max_iterations,
        options.lk_epsilon_px);
    cv::calcOpticalFlowPyrLK(pyramid[from],
                             pyramid[to],
                             start,
                             tracked,
                             status,
                             error,
                             window,
                             options.lk_pyramid_levels,
                             criteria);
    const bool fb = options.max_forward_backward_px > 0;
    if (fb) {
      cv::calcOpticalFlowPyrLK(pyramid[to],
                               pyramid[from],
                               tracked,
                               back,
                               back_status,
                               error,
                               window,
                               options.lk_pyramid_levels,
                               criteria);
    }
    const double fb_sq =
        options.max_forward_backward_px * options.max_forward_backward_px;
    for (size_t i = 0; i < start.size(); ++i) {
      if (!status[i]) continue;
      if (fb) {
        if (!back_status[i]) continue;
        const cv::Point2f d = back[i] - start[i];
        if (d.x * d.x + d.y * d.y > fb_sq) continue;
      }
      const double yaw = std::atan(NormalizedX(camera, tracked[i])) -
                         std::atan(NormalizedX(camera, start[i]));
      if (std::abs(yaw) > options.max_abs_yaw_rad) continue;
      votes.push_back(yaw);
    }
  }
  result.features_tracked = static_cast<int>(votes.size());
  if (result.features_tracked < options.min_agreeing_features) {
    result.refusal = "only " + std::to_string(result.features_tracked) +
                     " valid tracks (need " +
                     std::to_string(options.min_agreeing_features) + ")";
    return result;
  }
  // Histogram over [-max, max]; the winning window is the run of window_bins
  // adjacent bins with the most votes (the first such run on ties).
  const int bins = static_cast<int>(
      std::ceil(2.0 * options.max_abs_yaw_rad / options.bin_width_rad));
  histogram.assign(static_cast<size_t>(bins), 0);
  auto bin_of = [&](double yaw) {
    const int b = static_cast<int>(
        std::floor((yaw + options.max_abs_yaw_rad) / options.bin_width_rad));
    return std::clamp(b, 0, bins - 1);
  };
  for (double v : votes) ++histogram[static_cast<size_t>(bin_of(v))];
  const int width = std::min(options.window_bins, bins);
  int window_sum = 0;
  for (int b = 0; b < width; ++b) {
    window_sum += histogram[static_cast<size_t>(b)];
  }
  int best_sum = window_sum, best_first = 0;
  for (int first = 1; first + width <= bins; ++first) {
    window_sum += histogram[static_cast<size_t>(first + width - 1)] -
                  histogram[static_cast<size_t>(first - 1)];
    if (window_sum > best_sum) {
      best_sum = window_sum;
      best_first = first;
    }
  }
  agreeing.clear();
  for (double v : votes) {
    const int b = bin_of(v);
    if (b >= best_first && b < best_first + width) agreeing.push_back(v);
  }
  result.features_agreeing = static_cast<int>(agreeing.size());
  result.confidence =
      static_cast<double>(agreeing.size()) / static_cast<double>(votes.size());
  if (result.features_agreeing < options.min_agreeing_features) {
    result.refusal = "only " + std::to_string(result.features_agreeing) +
                     " tracks agree (need " +
                     std::to_string(options.min_agreeing_features) + ")";
    return result;
  }
  if (result.confidence < options.min_confidence) {
    char buffer[128];
    std::snprintf(buffer,
                  sizeof(buffer),
                  "tracks disagree: the peak holds %.2f of them (need %.2f)",
                  result.confidence,
                  options.min_confidence);
    result.refusal = buffer;
    return result;
  }
  const double yaw = Median(agreeing);
  deviations.clear();
  for (double v : agreeing) deviations.push_back(std::abs(v - yaw));
  result.spread_rad = Median(deviations);
  result.yaw_rad = yaw;
  return result;
}

VisualRotationEstimator::VisualRotationEstimator(std::unique_ptr<Impl> impl)
    : impl_(std::move(impl)) {}
VisualRotationEstimator::VisualRotationEstimator(
    VisualRotationEstimator&&) noexcept = default;
VisualRotationEstimator& VisualRotationEstimator::operator=(
    VisualRotationEstimator&&) noexcept = default;
VisualRotationEstimator::~VisualRotationEstimator() = default;

StatusOr<VisualRotationEstimator> VisualRotationEstimator::Create(
    const PinholeCamera& camera, const VisualRotationOptions& options) {
  RFS_RETURN_IF_ERROR(options.Validate());
  RFS_RETURN_IF_ERROR(camera.Validate());
  auto impl = std::make_unique<Impl>();
  impl->camera = camera;
  impl->options = options;
  return VisualRotationEstimator(std::move(impl));
}

StatusOr<VisualRotationResult> VisualRotationEstimator::Estimate(
    const RgbImage& previous, const RgbImage& next) {
  const auto start = std::chrono::steady_clock::now();
  RFS_RETURN_IF_ERROR(impl_->CheckImage(previous));
  RFS_RETURN_IF_ERROR(impl_->CheckImage(next));
  VisualRotationResult result;
  try {
    impl_->Prepare(previous, 0);
    impl_->Prepare(next, 1);
    impl_->Detect(0);
    result = impl_->Track(0, 1);
  } catch (const cv::Exception& e) {
    return InternalError(std::string("OpenCV: ") + e.what());
  }
  // The pair mode leaves no stream state behind.
  impl_->has_previous = false;
  result.elapsed_ms = std::chrono::duration<double, std::milli>(
                          std::chrono::steady_clock::now() - start)
                          .count();
  return result;
}

StatusOr<VisualRotationResult> VisualRotationEstimator::AddFrame(
    const RgbImage& image) {
  const auto start = std::chrono::steady_clock::now();
  RFS_RETURN_IF_ERROR(impl_->CheckImage(image));
  VisualRotationResult result;
  try {
    const int next = impl_->has_previous ? 1 - impl_->current : impl_->current;
    impl_->Prepare(image, next);
    if (impl_->has_previous) {
      result = impl_->Track(impl_->current, next);
    } else {
      result.refusal = "first frame";
    }
    // The corners of this frame serve the next call.
    impl_->Detect(next);
    impl_->current = next;
    impl_->has_previous = true;
  } catch (const cv::Exception& e) {
    impl_->has_previous = false;
    return InternalError(std::string("OpenCV: ") + e.what());
  }
  result.elapsed_ms = std::chrono::duration<double, std::milli>(
                          std::chrono::steady_clock::now() - start)
                          .count();
  return result;
}

void VisualRotationEstimator::Reset() { impl_->has_previous = false; }

StatusOr<VisualRotationResult> EstimateVisualRotation(
    const RgbImage& previous,
    const RgbImage& next,
    const PinholeCamera& camera,
    const VisualRotationOptions& options) {
  RFS_ASSIGN_OR_RETURN(VisualRotationEstimator estimator,
                       VisualRotationEstimator::Create(camera, options));
  return estimator.Estimate(previous, next);
}

double CameraYawChange(const Rigid3d& world_T_camera0,
                       const Rigid3d& world_T_camera1) {
  const Eigen::Matrix3d r =
      (world_T_camera0.rotation().conjugate() * world_T_camera1.rotation())
          .toRotationMatrix();
  return -std::atan2(r(0, 2), r(2, 2));
}

}  // namespace rfs::slam
