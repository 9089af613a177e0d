#include "slam/occupancy.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace rfs::slam {
namespace {

double Fraction(int64_t part, int64_t whole) {
  return whole > 0 ? static_cast<double>(part) / static_cast<double>(whole)
                   : 0.0;
}

bool IsReturn(const Scan2d& scan, float range, double min_range_m) {
  return std::isfinite(range) && range >= min_range_m &&
         (scan.max_range_m <= 0 || range < scan.max_range_m);
}

}  // namespace

double OccupancyStats::wall_fraction() const {
  return Fraction(wall_cells, observed_cells);
}
double OccupancyStats::free_fraction() const {
  return Fraction(free_cells, observed_cells);
}
double OccupancyStats::ambiguous_fraction() const {
  return Fraction(ambiguous_cells, observed_cells);
}

std::string OccupancyStats::Summary() const {
  char buffer[192];
  std::snprintf(buffer,
                sizeof(buffer),
                "%lld observed cells: %.4f wall, %.4f free, %.4f ambiguous "
                "(%lld beams)",
                static_cast<long long>(observed_cells),
                wall_fraction(),
                free_fraction(),
                ambiguous_fraction(),
                static_cast<long long>(beams));
  return buffer;
}

StatusOr<OccupancyStats> ComputeOccupancyStats(
    const std::vector<Scan2d>& scans,
    const std::vector<Rigid2d>& map_T_base,
    const Rigid2d& base_T_laser,
    const OccupancyStatsOptions& options) {
  RFS_RETURN_IF_ERROR(options.Validate());
  if (scans.size() != map_T_base.size()) {
    return InvalidArgumentError(std::to_string(scans.size()) + " scans but " +
                                std::to_string(map_T_base.size()) + " poses");
  }
  // Bounds of every laser position and return, in the map frame.
  double min_x = std::numeric_limits<double>::infinity();
  double min_y = min_x, max_x = -min_x, max_y = -min_x;
  auto extend = [&](const Eigen::Vector2d& p) {
    min_x = std::min(min_x, p.x());
    min_y = std::min(min_y, p.y());
    max_x = std::max(max_x, p.x());
    max_y = std::max(max_y, p.y());
  };
  std::vector<Rigid2d> map_T_laser;
  map_T_laser.reserve(scans.size());
  for (size_t i = 0; i < scans.size(); ++i) {
    map_T_laser.push_back(map_T_base[i] * base_T_laser);
    extend(map_T_laser.back().translation());
    const Scan2d& scan = scans[i];
    for (size_t b = 0; b < scan.ranges_m.size(); ++b) {
      const float r = scan.ranges_m[b];
      if (!IsReturn(scan, r, options.min_range_m)) continue;
      const double bearing = scan.angle_min_rad +
                             static_cast<double>(b) * scan.angle_increment_rad;
      extend(map_T_laser.back() *
             Eigen::Vector2d(r * std::cos(bearing), r * std::sin(bearing)));
    }
  }
  OccupancyStats stats;
  if (!std::isfinite(min_x)) return stats;
  const double cell = options.cell_size_m;
  const int64_t width =
      static_cast<int64_t>(std::floor((max_x - min_x) / cell)) + 1;
  const int64_t height =
      static_cast<int64_t>(std::floor((max_y - min_y) / cell)) + 1;
  if (width * height > options.max_cells) {
    return ResourceExhaustedError("the scans span " + std::to_string(width) +
                                  " x " + std::to_string(height) +
                                  " cells of " + std::to_string(cell) +
                                  " m, more than max_cells");
  }
  std::vector<uint32_t> hits(static_cast<size_t>(width * height), 0);
  std::vector<uint32_t> misses(hits.size(), 0);
  auto cell_of = [&](const Eigen::Vector2d& p) {
    return Eigen::Vector2i(
        static_cast<int>(std::floor((p.x() - min_x) / cell)),
        static_cast<int>(std::floor((p.y() - min_y) / cell)));
  };
  auto index = [&](int x, int y) {
    return static_cast<size_t>(y) * static_cast<size_t>(width) +
           static_cast<size_t>(x);
  };
  for (size_t i = 0; i < scans.size(); ++i) {
    const Scan2d& scan = scans[i];
    const Eigen::Vector2i a = cell_of(map_T_laser[i].translation());
    for (size_t b = 0; b < scan.ranges_m.size(); ++b) {
      const float r = scan.ranges_m[b];
      if (!IsReturn(scan, r, options.min_range_m)) continue;
      const double bearing = scan.angle_min_rad +
                             static_cast<double>(b) * scan.angle_increment_rad;
      const Eigen::Vector2i e =
          cell_of(map_T_laser[i] * Eigen::Vector2d(r * std::cos(bearing),
                                                   r * std::sin(bearing)));
      ++stats.beams;
      // Bresenham from the laser cell to the end cell; every cell before the
      // end is a miss. All cells lie inside the grid by construction.
      int x = a.x(), y = a.y();
      const int dx = std::abs(e.x() - x), sx = x < e.x() ? 1 : -1;
      const int dy = -std::abs(e.y() - y), sy = y < e.y() ? 1 : -1;
      int error = dx + dy;
      while (x != e.x() || y != e.y()) {
        ++misses[index(x, y)];
        const int e2 = 2 * error;
        if (e2 >= dy) {
          error += dy;
          x += sx;
        }
        if (e2 <= dx) {
          error += dx;
          y += sy;
        }
      }
      ++hits[index(e.x(), e.y())];
    }
  }
  for (size_t k = 0; k < hits.size(); ++k) {
    const uint32_t total = hits[k] + misses[k];
    if (total < static_cast<uint32_t>(options.min_observations)) continue;
    ++stats.observed_cells;
    const double p = static_cast<double>(hits[k]) / total;
    if (p >= options.wall_min_hit_fraction) {
      ++stats.wall_cells;
    } else if (p <= options.free_max_hit_fraction) {
      ++stats.free_cells;
    } else {
      ++stats.ambiguous_cells;
    }
  }
  return stats;
}

}  // namespace rfs::slam
