#include "slam/testing/map_checks.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>

#include "core/angle.h"

namespace rfs::slam::testing {

namespace {

std::vector<Eigen::Vector2d> WallCells(const std::vector<Scan2d>& scans,
                                       const std::vector<Rigid2d>& map_T_base,
                                       const Rigid2d& base_T_laser,
                                       int first,
                                       int last,
                                       double cell) {
  std::map<std::pair<int, int>, std::pair<int, int>> counts;  // hits, misses
  auto key = [&](const Eigen::Vector2d& p) {
    return std::pair<int, int>(static_cast<int>(std::floor(p.x() / cell)),
                               static_cast<int>(std::floor(p.y() / cell)));
  };
  for (int k = first; k <= last; ++k) {
    const Scan2d& scan = scans[static_cast<size_t>(k)];
    const Rigid2d laser = map_T_base[static_cast<size_t>(k)] * base_T_laser;
    for (size_t b = 0; b < scan.ranges_m.size(); ++b) {
      const double r = scan.ranges_m[b];
      if (!(r > 0.3) || (scan.max_range_m > 0 && r >= scan.max_range_m)) {
        continue;
      }
      const double bearing = scan.angle_min_rad +
                             static_cast<double>(b) * scan.angle_increment_rad;
      const Eigen::Vector2d dir(std::cos(bearing), std::sin(bearing));
      // Misses every half cell along the ray, the hit at its end.
      const auto end = key(laser * (r * dir));
      for (double s = 0; s < r - cell; s += 0.5 * cell) {
        const auto k2 = key(laser * (s * dir));
        if (k2 != end) ++counts[k2].second;
      }
      ++counts[end].first;
    }
  }
  std::vector<Eigen::Vector2d> walls;
  for (const auto& [k, c] : counts) {
    if (c.first >= 2 && c.first >= c.second) {
      walls.emplace_back((k.first + 0.5) * cell, (k.second + 0.5) * cell);
    }
  }
  return walls;
}

}  // namespace

WallOffset MeasureWallOffset(const std::vector<Scan2d>& scans,
                             const std::vector<Rigid2d>& map_T_base,
                             const Rigid2d& base_T_laser,
                             int early_first,
                             int early_last,
                             int late_first,
                             int late_last,
                             double cell_size_m,
                             double search_m) {
  const std::vector<Eigen::Vector2d> early = WallCells(
      scans, map_T_base, base_T_laser, early_first, early_last, cell_size_m);
  const std::vector<Eigen::Vector2d> late = WallCells(
      scans, map_T_base, base_T_laser, late_first, late_last, cell_size_m);
  WallOffset out;
  out.late_wall_cells = static_cast<int>(late.size());
  std::vector<double> distances;
  for (const Eigen::Vector2d& p : late) {
    double best = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector2d& q : early)
      best = std::min(best, (p - q).norm());
    if (best <= search_m) distances.push_back(best);
  }
  out.compared = static_cast<int>(distances.size());
  if (!distances.empty()) {
    std::sort(distances.begin(), distances.end());
    out.median_m = distances[distances.size() / 2];
    out.p90_m = distances[distances.size() * 9 / 10];
    const auto within = std::upper_bound(
        distances.begin(), distances.end(), 2.0 * cell_size_m + 1e-9);
    out.coincident_fraction =
        static_cast<double>(within - distances.begin()) / distances.size();
  }
  return out;
}

LoopDeviation MeasureLoopDeviation(const std::vector<Scan2d>& scans,
                                   const std::vector<Rigid2d>& map_T_base,
                                   const Rigid2d& base_T_laser,
                                   int first,
                                   int last,
                                   int query,
                                   const TinySlamOptions& tinyslam) {
  const Eigen::Vector2d half(
      0.5 * tinyslam.map_size_cells * tinyslam.cell_size_m,
      0.5 * tinyslam.map_size_cells * tinyslam.cell_size_m);
  // Centred on the start so that both ends of the loop fit.
  HoleMap early(tinyslam.map_size_cells,
                tinyslam.cell_size_m,
                half - map_T_base[static_cast<size_t>(first)].translation());
  for (int k = first; k <= last; ++k) {
    UpdateHoleMap(early,
                  BuildTinySlamScan(scans[static_cast<size_t>(k)], tinyslam, 3),
                  map_T_base[static_cast<size_t>(k)] * base_T_laser,
                  tinyslam.map_quality,
                  tinyslam.hole_width_m);
  }
  LoopDeviation out;
  const Rigid2d at = map_T_base[static_cast<size_t>(query)];
  out.reference = RelocalizeScan(early,
                                 scans[static_cast<size_t>(query)],
                                 base_T_laser,
                                 at,
                                 tinyslam,
                                 LoopClosingSearchOptions())
                      .map_T_base;
  const Rigid2d error = at.inverse() * out.reference;
  out.translation_m = error.translation().norm();
  out.rotation_deg = RadToDeg(std::abs(error.theta()));
  return out;
}

}  // namespace rfs::slam::testing
