#include "slam/horizon_scan.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/angle.h"

namespace rfs::slam {

const OptionSchema<HorizonScanOptions>& HorizonScanOptions::Schema() {
  // The height band's defaults are unbounded (keep everything), which a
  // range cannot describe: it is checked by hand below.
  static const auto* schema = [] {
    auto* s = new OptionSchema<HorizonScanOptions>();
    s->Add("band_half_height_px",
           RFS_OPTION_FIELD(band_half_height_px),
           {.unit = "px",
            .min = 0,
            .max = 200,
            .doc = "Rows above and below the horizon whose nearest return "
                   "makes the scan; more fill holes and may reach the "
                   "floor."})
        .Add("bearing_step_rad",
             RFS_OPTION_FIELD(bearing_step_rad),
             {.unit = "rad",
              .min = 0.0001,
              .max = 0.1,
              .doc = "Bearing step of the scan (0.25 degrees: about 3 depth "
                     "columns a beam)."})
        .Add("min_range_m",
             RFS_OPTION_FIELD(min_range_m),
             {.unit = "m",
              .min = 0,
              .max = 100,
              .doc = "Nearer returns count as missing (the Kinect's: 0.5 "
                     "m)."})
        .Add("max_range_m",
             RFS_OPTION_FIELD(max_range_m),
             {.unit = "m",
              .min = 0.1,
              .max = 100,
              .doc = "A beam with no nearer return reads this, 'nothing "
                     "within reach'; raising it keeps farther, noisier "
                     "walls."});
    return s;
  }();
  return *schema;
}

Status HorizonScanOptions::Validate() const {
  RFS_RETURN_IF_ERROR(Schema().Validate(*this, "HorizonScanOptions"));
  if (!(max_range_m > min_range_m)) {
    return InvalidArgumentError("must be above min_range_m",
                                "HorizonScanOptions.max_range_m");
  }
  if (std::isnan(min_height_m) || std::isnan(max_height_m) ||
      !(max_height_m > min_height_m)) {
    return InvalidArgumentError("must be above min_height_m",
                                "HorizonScanOptions.max_height_m");
  }
  return Status::Ok();
}

StatusOr<HorizonScanner> HorizonScanner::Create(
    const PinholeCamera& depth_camera,
    const Rigid3d& base_T_depth,
    const HorizonScanOptions& options) {
  RFS_RETURN_IF_ERROR(options.Validate());
  RFS_RETURN_IF_ERROR(depth_camera.Validate());
  const Eigen::Matrix3d r = base_T_depth.rotation().toRotationMatrix();
  HorizonScanner scanner;
  scanner.camera_ = depth_camera;
  scanner.base_t_depth_ = base_T_depth.translation();
  scanner.options_ = options;
  if (options.band_center_row) {
    scanner.center_row_ = *options.band_center_row;
  } else {
    // The ray (0, y, 1) through the principal column is level where the base
    // z of R * (0, y, 1) vanishes: y = -R(2,2) / R(2,1). R(2,1) is the base z
    // of the camera's y (down) axis: near 0 when the optical axis is near
    // vertical, where no horizon crosses the image.
    if (std::abs(r(2, 1)) < std::sin(DegToRad(10.0))) {
      return InvalidArgumentError(
          "the depth camera's optical axis is within 10 degrees of vertical "
          "(base_T_depth): no horizon row; set band_center_row");
    }
    const double y = -r(2, 2) / r(2, 1);
    const auto pixel = depth_camera.Project(Eigen::Vector3d(0, y, 1));
    if (!pixel) {
      return InvalidArgumentError(
          "the horizon does not project into the image");
    }
    scanner.center_row_ = static_cast<int>(std::lround(pixel->y()));
  }
  scanner.first_row_ =
      std::max(0, scanner.center_row_ - options.band_half_height_px);
  scanner.last_row_ =
      std::min(depth_camera.height_px - 1,
               scanner.center_row_ + options.band_half_height_px);
  if (scanner.first_row_ > scanner.last_row_) {
    return InvalidArgumentError(
        "the band around row " + std::to_string(scanner.center_row_) +
        " lies outside the " + std::to_string(depth_camera.height_px) +
        "-row image");
  }
  const int w = depth_camera.width_px;
  scanner.rays_.reserve(
      static_cast<size_t>(scanner.last_row_ - scanner.first_row_ + 1) *
      static_cast<size_t>(w));
  // Bearings relative to the principal ray's, so that a span across +-pi is
  // handled.
  const Eigen::Vector3d axis = r * Eigen::Vector3d(0, 0, 1);
  const double centre_bearing = std::atan2(axis.y(), axis.x());
  double min_rel = 0, max_rel = 0;
  for (int v = scanner.first_row_; v <= scanner.last_row_; ++v) {
    for (int u = 0; u < w; ++u) {
      const Eigen::Vector3d ray =
          r * depth_camera.Unproject(Eigen::Vector2d(u, v));
      scanner.rays_.push_back({v * w + u, ray});
      const double rel =
          NormalizeAngle(std::atan2(ray.y(), ray.x()) - centre_bearing);
      min_rel = std::min(min_rel, rel);
      max_rel = std::max(max_rel, rel);
    }
  }
  const double step = options.bearing_step_rad;
  const long first_bin = std::lround((centre_bearing + min_rel) / step);
  const long last_bin = std::lround((centre_bearing + max_rel) / step);
  scanner.angle_min_rad_ = static_cast<double>(first_bin) * step;
  scanner.beams_ = static_cast<int>(last_bin - first_bin + 1);
  return scanner;
}

StatusOr<HorizonScan> HorizonScanner::Convert(const DepthImage& depth,
                                              Time t) const {
  if (depth.width_px != camera_.width_px ||
      depth.height_px != camera_.height_px ||
      depth.units.size() != static_cast<size_t>(depth.width_px) *
                                static_cast<size_t>(depth.height_px)) {
    return InvalidArgumentError(
        "depth image of " + std::to_string(depth.width_px) + "x" +
        std::to_string(depth.height_px) + " px does not match the " +
        std::to_string(camera_.width_px) + "x" +
        std::to_string(camera_.height_px) + " camera (or its buffer size)");
  }
  if (!(depth.scale_m_per_unit > 0)) {
    return InvalidArgumentError("depth image scale must be positive");
  }
  HorizonScan out;
  HorizonScanStats& stats = out.stats;
  stats.band_first_row = first_row_;
  stats.band_last_row = last_row_;
  const size_t beams = static_cast<size_t>(beams_);
  std::vector<double> nearest(beams, std::numeric_limits<double>::infinity());
  std::vector<bool> beyond(beams, false);
  const double step = options_.bearing_step_rad;
  for (const Ray& ray : rays_) {
    ++stats.pixels;
    const uint16_t units = depth.units[static_cast<size_t>(ray.pixel_index)];
    if (units == 0) {
      ++stats.missing_pixels;
      continue;
    }
    const Eigen::Vector3d p =
        ray.direction * (units * depth.scale_m_per_unit) + base_t_depth_;
    if (p.z() < options_.min_height_m || p.z() > options_.max_height_m) {
      ++stats.filtered_pixels;
      continue;
    }
    const double range = std::hypot(p.x(), p.y());
    if (range < options_.min_range_m) {
      ++stats.missing_pixels;
      continue;
    }
    const double rel =
        NormalizeAngle(std::atan2(p.y(), p.x()) - angle_min_rad_);
    const long bin = std::lround(rel / step);
    if (bin < 0 || bin >= beams_) continue;
    const size_t b = static_cast<size_t>(bin);
    if (range >= options_.max_range_m) {
      ++stats.beyond_range_pixels;
      beyond[b] = true;
    } else {
      nearest[b] = std::min(nearest[b], range);
    }
  }
  Scan2d& scan = out.scan;
  scan.t = t;
  scan.angle_min_rad = angle_min_rad_;
  scan.angle_increment_rad = step;
  scan.max_range_m = options_.max_range_m;
  scan.ranges_m.resize(beams);
  stats.beams = beams_;
  for (size_t b = 0; b < beams; ++b) {
    if (std::isfinite(nearest[b])) {
      scan.ranges_m[b] = static_cast<float>(nearest[b]);
      ++stats.beams_with_return;
    } else if (beyond[b]) {
      scan.ranges_m[b] = static_cast<float>(options_.max_range_m);
      ++stats.beams_beyond_range;
    } else {
      scan.ranges_m[b] = 0.0f;
      ++stats.beams_without_return;
    }
  }
  return out;
}

}  // namespace rfs::slam
