#ifndef RFS_SLAM_HORIZON_SCAN_H_
#define RFS_SLAM_HORIZON_SCAN_H_

#include <limits>
#include <numbers>
#include <optional>
#include <vector>

#include "core/camera.h"
#include "core/image.h"
#include "core/options.h"
#include "core/records.h"
#include "core/rigid.h"
#include "core/status.h"
#include "core/time.h"

namespace rfs::slam {

// Turns a depth image into a laser-like planar scan (paper section III-B:
// tinySLAM and DP-SLAM run on "horizontal scans" cut from the Kinect depth
// image). A band of rows around the horizon is back-projected through the
// depth intrinsics (distortion removed) and base_T_depth; every point of the
// band votes for the bearing bin it falls in, seen from the base origin in
// the floor plane, and each bin keeps its nearest return, so a missing pixel
// (depth 0) only matters when its whole bin is missing.
struct HorizonScanOptions {
  // Rows used: the horizon row (the image row whose ray through the principal
  // point's column is level in the base frame, from base_T_depth) plus and
  // minus this many. Raising it fills more holes and sees lower or higher
  // obstacles (a table edge) but, on a tilted camera, may reach the floor.
  // 10 rows at 525 px focal length span 2.2 degrees, 4 cm at 1 m.
  int band_half_height_px = 10;
  // Overrides the horizon row (for a camera whose mounting is not known
  // well enough).
  std::optional<int> band_center_row;
  // Bearing step of the output scan (0.25 deg: 4 bins per degree, about 2.8
  // depth columns of a 640 px wide, 57 degree image per bin).
  double bearing_step_rad = 0.25 * std::numbers::pi / 180.0;
  // Planar ranges below min_range_m are ignored like missing pixels (the
  // Kinect reads nothing valid below 0.5 m); at or beyond max_range_m a bin
  // with no nearer return is marked max_range_m, "nothing within reach"
  // (Kinect depth is too noisy past about 5.5 m to map with). Raising
  // max_range_m keeps farther walls at the cost of noisier ranges.
  double min_range_m = 0.5;
  double max_range_m = 5.5;
  // Points outside this height band in the base frame (z, metres) are
  // ignored: set them to cut away the floor and the ceiling on a tilted
  // camera. The default keeps everything.
  double min_height_m = -std::numeric_limits<double>::infinity();
  double max_height_m = std::numeric_limits<double>::infinity();

  // Every option but the band's centre row and the height band, with their
  // ranges.
  static const OptionSchema<HorizonScanOptions>& Schema();
  // InvalidArgument naming the field ("HorizonScanOptions.max_range_m").
  Status Validate() const;
};

// What a conversion saw, for the summary.
struct HorizonScanStats {
  int band_first_row = 0;
  int band_last_row = 0;
  int pixels = 0;          // In the band.
  int missing_pixels = 0;  // Depth 0, or below min_range_m.
  int beyond_range_pixels = 0;
  int filtered_pixels = 0;  // Outside the height band.
  int beams = 0;
  int beams_with_return = 0;
  int beams_beyond_range = 0;    // Marked max_range_m.
  int beams_without_return = 0;  // Marked 0.
};

struct HorizonScan {
  Scan2d scan;
  HorizonScanStats stats;
};

// Converts depth images of one camera. The rays of the band are computed once
// at construction. Thread-compatible: Convert is const.
class HorizonScanner {
 public:
  // Errors: InvalidArgument for bad options or camera, a band outside the
  // image, or a camera whose image rows are not vertical enough for a
  // horizon to exist (optical axis within 10 degrees of vertical).
  static StatusOr<HorizonScanner> Create(
      const PinholeCamera& depth_camera,
      const Rigid3d& base_T_depth,
      const HorizonScanOptions& options = {});

  // The scan in the base frame, with what it saw: beam i at bearing
  // angle_min + i * step, counter-clockwise from the base's x axis, covering
  // the directions of the camera's rays; ranges in metres from the base
  // origin in the floor plane, 0 where a bin saw nothing valid, max_range_m
  // where it saw only returns at or beyond it. With the camera off the base
  // origin, a near obstacle's edge points lie at smaller bearings seen from
  // the base than from the camera, so the outermost bins can stay empty (a
  // camera 0.2 m ahead and a wall 2 m away: the outer 3 degrees). Errors:
  // InvalidArgument when the image size differs from the camera's or its buffer
  // does not match.
  StatusOr<HorizonScan> Convert(const DepthImage& depth, Time t) const;

  int horizon_row() const { return center_row_; }
  double angle_min_rad() const { return angle_min_rad_; }
  int beams() const { return beams_; }

 private:
  HorizonScanner() = default;

  struct Ray {
    int pixel_index = 0;        // y * width + x in the depth image.
    Eigen::Vector3d direction;  // R_base_depth * (x_n, y_n, 1).
  };

  PinholeCamera camera_;
  Eigen::Vector3d base_t_depth_;
  HorizonScanOptions options_;
  std::vector<Ray> rays_;
  int center_row_ = 0;
  int first_row_ = 0;
  int last_row_ = 0;
  double angle_min_rad_ = 0;
  int beams_ = 0;
};

}  // namespace rfs::slam

#endif  // RFS_SLAM_HORIZON_SCAN_H_
