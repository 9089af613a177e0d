#ifndef RFS_SLAM_VISUAL_ROTATION_H_
#define RFS_SLAM_VISUAL_ROTATION_H_

#include <memory>
#include <numbers>
#include <optional>
#include <string>

#include "core/camera.h"
#include "core/image.h"
#include "core/options.h"
#include "core/rigid.h"
#include "core/status.h"

namespace rfs::slam {

// Visual rotation estimation as the paper uses it (section III-A, after
// Grimes and LeCun, "Efficient off-road localization using visually corrected
// odometry", ICRA 2009): corners are tracked from one image to the next, each
// track gives its own yaw, and the yaw is the peak of a histogram of those
// votes rather than their mean, so that features on moving people or with
// parallax from translation are outvoted.
//
// Per track, with both ends undistorted to normalised coordinates x = X/Z:
//   yaw_i = atan(x_next) - atan(x_prev),
// exact for a rotation about the camera's vertical (y) axis, since such a
// rotation shifts every point's azimuth atan2(X, Z) by the same angle, at any
// depth and height. Positive yaw is counter-clockwise seen from above (about
// the camera's -y, "up", axis): the robot turned left.
struct VisualRotationOptions {
  // Shi-Tomasi corners (cv::goodFeaturesToTrack) on the earlier image.
  // Raising max_features gives more votes and costs tracking time linearly
  // (200 tracked in 1.2 ms here; on TUM fr1 300 were no more accurate).
  int max_features = 200;
  // Minimum corner strength relative to the strongest; raising it keeps only
  // crisp corners (fewer votes on low-texture walls).
  double feature_quality = 0.01;
  // Minimum spacing between corners; raising it spreads them over the image.
  double min_feature_distance_px = 8;
  int feature_block_size_px = 3;
  // Pyramidal Lucas-Kanade (cv::calcOpticalFlowPyrLK). The window and levels
  // bound the displacement it can follow: about window/2 * 2^levels px, here
  // 7 * 16 = 112 px, 12 degrees of yaw per frame at 525 px focal length (the
  // robot turns 0.46 rad/s: 2.6 degrees per frame at 10 Hz, 5.3 at 5 Hz). A
  // larger window is more robust on blur and costs time quadratically.
  int lk_window_px = 15;
  int lk_pyramid_levels = 4;
  int lk_max_iterations = 30;
  double lk_epsilon_px = 0.01;
  // When positive, tracks are followed back from the later image and a track
  // that does not come back within this distance of its corner is dropped
  // (occlusions, repeated texture). Off by default: it doubles the tracking
  // cost, and the histogram vote already outvotes such tracks (on TUM fr1 it
  // made no estimate more accurate; see docs/algorithms.md).
  double max_forward_backward_px = 0.0;
  // Votes beyond this yaw are discarded as outliers.
  double max_abs_yaw_rad = 0.35;  // 20 degrees.
  // Histogram bin width. Raising it tolerates more parallax spread but
  // blurs the peak; the estimate is refined inside the winning window.
  double bin_width_rad = 0.1 * std::numbers::pi / 180.0;  // 0.1 deg.
  // The winning window: the run of this many adjacent bins with the most
  // votes (3 bins keep a peak that straddles a bin edge together). The yaw
  // is the median of the votes inside it.
  int window_bins = 3;
  // Refusals: fewer agreeing tracks than this, or a smaller share of all
  // tracks in the winning window, give no estimate. Raising them trades
  // coverage for reliability.
  int min_agreeing_features = 12;
  double min_confidence = 0.25;

  // The options with their ranges (visual_rotation_options.cc).
  static const OptionSchema<VisualRotationOptions>& Schema();
  // InvalidArgument naming the field and the bad value
  // ("VisualRotationOptions.max_features").
  Status Validate() const;
};

struct VisualRotationResult {
  // The yaw of the later camera relative to the earlier one, counter-clockwise
  // about the up axis; nullopt when the estimate was refused.
  std::optional<double> yaw_rad;
  // Share of the valid tracks inside the winning window, in [0, 1].
  double confidence = 0;
  int features_detected = 0;
  int features_tracked = 0;   // Tracked both ways and within max_abs_yaw.
  int features_agreeing = 0;  // In the winning window.
  // Median absolute deviation of the winning votes from the estimate.
  double spread_rad = 0;
  // Why there is no estimate (empty when there is one).
  std::string refusal;
  double elapsed_ms = 0;

  // "yaw 1.234 deg (confidence 0.71, 212/298 tracks agree, 300 corners)" or
  // "refused: only 3 tracks (need 12)".
  std::string Summary() const;
};

// The estimator for one camera. It keeps its image buffers between calls and,
// streaming, converts, pyramids and searches each frame once. Its speed
// depends on the process's allocator settings more than on anything here:
// with glibc's defaults the heap is trimmed after every call and OpenCV's
// transient buffers (several MB) fault their pages in again (23 ms instead of 4
// per frame on this VM; docs/algorithms.md). Move-only. Not thread-safe; use
// one estimator per thread.
class VisualRotationEstimator {
 public:
  // Errors: InvalidArgument for bad options or an invalid camera.
  static StatusOr<VisualRotationEstimator> Create(
      const PinholeCamera& camera, const VisualRotationOptions& options = {});
  VisualRotationEstimator(VisualRotationEstimator&&) noexcept;
  VisualRotationEstimator& operator=(VisualRotationEstimator&&) noexcept;
  ~VisualRotationEstimator();

  // The yaw from `previous` to `next`. Errors: InvalidArgument for images
  // whose size differs from the camera's (or whose buffer does not match);
  // Internal for an OpenCV exception. Low texture, a blank image or
  // disagreeing tracks are not errors: they give a refusal.
  StatusOr<VisualRotationResult> Estimate(const RgbImage& previous,
                                          const RgbImage& next);

  // Streaming: the yaw from the frame given at the previous call to this one.
  // Each frame is converted, pyramided and searched for corners once. The
  // first frame (and the first after Reset) gives a refusal ("first frame").
  StatusOr<VisualRotationResult> AddFrame(const RgbImage& image);
  void Reset();

 private:
  struct Impl;
  explicit VisualRotationEstimator(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// One-shot convenience: Create then Estimate (allocates its buffers anew).
StatusOr<VisualRotationResult> EstimateVisualRotation(
    const RgbImage& previous,
    const RgbImage& next,
    const PinholeCamera& camera,
    const VisualRotationOptions& options = {});

// The yaw between two camera poses in the convention above: the rotation of
// camera 1 relative to camera 0 projected onto camera 0's vertical axis,
//   yaw = -atan2(R(0, 2), R(2, 2)),  R = R_world_camera0^T R_world_camera1,
// i.e. the azimuth change of camera 1's optical axis seen in camera 0.
double CameraYawChange(const Rigid3d& world_T_camera0,
                       const Rigid3d& world_T_camera1);

}  // namespace rfs::slam

#endif  // RFS_SLAM_VISUAL_ROTATION_H_
