#include "slam/tinyslam.h"

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "slam/internal/gaussian.h"
#include "slam/wheel_odometry.h"

namespace rfs::slam {
namespace {

constexpr int64_t kNoPointsDistance = 2'000'000'000;

// SplitMix64's finaliser: decorrelates the per-scan seeds drawn from one run
// seed.
uint64_t MixSeed(uint64_t seed, uint64_t index) {
  uint64_t z = seed + 0x9e3779b97f4a7c15ull * (index + 1);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

int FloorToInt(double v) { return static_cast<int>(std::floor(v)); }

// ts_map_laser_ray: a Bresenham line from the laser cell (x1, y1) to the
// extended end (x2, y2), clipped to the map. Along it the drawn value stays
// kHoleMapFree until 2 * derrorv cells before the end, falls linearly to
// `value` at the obstacle cell (xp, yp), derrorv cells before the end, and
// rises back to kHoleMapFree at the end; each cell moves towards the drawn
// value by alpha / 256. Ported statement by statement, in integers, so that
// maps match the original's.
void DrawHoleRay(uint16_t* map,
                 int size,
                 int x1,
                 int y1,
                 int x2,
                 int y2,
                 int xp,
                 int yp,
                 int value,
                 int alpha) {
  if (x1 < 0 || x1 >= size || y1 < 0 || y1 >= size) return;
  int x2c = x2, y2c = y2;
  if (x2c < 0) {
    if (x2c == x1) return;
    y2c += (y2c - y1) * (-x2c) / (x2c - x1);
    x2c = 0;
  }
  if (x2c >= size) {
    if (x1 == x2c) return;
    y2c += (y2c - y1) * (size - 1 - x2c) / (x2c - x1);
    x2c = size - 1;
  }
  if (y2c < 0) {
    if (y1 == y2c) return;
    x2c += (x1 - x2c) * (-y2c) / (y1 - y2c);
    y2c = 0;
  }
  if (y2c >= size) {
    if (y1 == y2c) return;
    x2c += (x1 - x2c) * (size - 1 - y2c) / (y1 - y2c);
    y2c = size - 1;
  }
  // The original's integer clipping can leave the end a cell outside when it
  // clips on both axes; such rays are not drawn rather than written outside.
  if (x2c < 0 || x2c >= size || y2c < 0 || y2c >= size) return;
  int dx = std::abs(x2 - x1), dy = std::abs(y2 - y1);
  int dxc = std::abs(x2c - x1), dyc = std::abs(y2c - y1);
  long incptrx = (x2 > x1) ? 1 : -1;
  long incptry = (y2 > y1) ? size : -size;
  const int sincv = (value > kHoleMapFree) ? 1 : -1;
  int derrorv;
  if (dx > dy) {
    derrorv = std::abs(xp - x2);
  } else {
    std::swap(dx, dy);
    std::swap(dxc, dyc);
    std::swap(incptrx, incptry);
    derrorv = std::abs(yp - y2);
  }
  // The original divides by derrorv unchecked; a hole narrower than a cell
  // along the major axis is drawn one cell wide.
  if (derrorv == 0) derrorv = 1;
  int error = 2 * dyc - dxc;
  const int horiz = 2 * dyc;
  const int diago = 2 * (dyc - dxc);
  int errorv = derrorv / 2;
  const int incv = (value - kHoleMapFree) / derrorv;
  const int incerrorv = value - kHoleMapFree - derrorv * incv;
  long ptr = static_cast<long>(y1) * size + x1;
  int pixval = kHoleMapFree;
  // Before the hole (and along a free ray, whose profile is flat: incv and
  // incerrorv are 0) the drawn value is constant; the loop is split there so
  // that the long part of every ray runs without the hole's branches.
  const int flat_end =
      value == kHoleMapFree ? dxc : std::min(dxc, dx - 2 * derrorv);
  int x = 0;
  for (; x <= flat_end; ++x, ptr += incptrx) {
    uint16_t& cell = map[ptr];
    cell = static_cast<uint16_t>(((256 - alpha) * cell + alpha * pixval) >> 8);
    if (error > 0) {
      ptr += incptry;
      error += diago;
    } else {
      error += horiz;
    }
  }
  for (; x <= dxc; ++x, ptr += incptrx) {
    if (x <= dx - derrorv) {
      pixval += incv;
      errorv += incerrorv;
      if (errorv > derrorv) {
        pixval += sincv;
        errorv -= derrorv;
      }
    } else {
      pixval -= incv;
      errorv -= incerrorv;
      if (errorv < 0) {
        pixval -= sincv;
        errorv += derrorv;
      }
    }
    uint16_t& cell = map[ptr];
    cell = static_cast<uint16_t>(
        std::clamp(((256 - alpha) * cell + alpha * pixval) >> 8, 0, 65535));
    if (error > 0) {
      ptr += incptry;
      error += diago;
    } else {
      error += horiz;
    }
  }
}

}  // namespace

HoleMap::HoleMap(int size_cells,
                 double cell_size_m,
                 Eigen::Vector2d origin_in_grid_m)
    : size_(size_cells),
      cell_size_m_(cell_size_m),
      origin_m_(origin_in_grid_m),
      cells_(static_cast<size_t>(size_cells) * static_cast<size_t>(size_cells),
             kHoleMapUnknown) {}

Eigen::Vector2i HoleMap::CellOf(const Eigen::Vector2d& map_point) const {
  const Eigen::Vector2d g = (map_point + origin_m_) / cell_size_m_;
  return Eigen::Vector2i(FloorToInt(g.x() + 0.5), FloorToInt(g.y() + 0.5));
}

StatusOr<std::vector<uint8_t>> EncodeHoleMapPng(
    const HoleMap& map, const HoleMapImageOptions& options) {
  const int n = map.size_cells();
  int i0 = 0, i1 = n - 1, j0 = 0, j1 = n - 1;
  if (options.crop_to_observed) {
    i0 = n;
    j0 = n;
    i1 = -1;
    j1 = -1;
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        if (map.at(i, j) == kHoleMapUnknown) continue;
        i0 = std::min(i0, i);
        i1 = std::max(i1, i);
        j0 = std::min(j0, j);
        j1 = std::max(j1, j);
      }
    }
    if (i1 < 0) {  // Nothing observed: the whole (uniform) map.
      i0 = j0 = 0;
      i1 = j1 = n - 1;
    }
    i0 = std::max(0, i0 - options.margin_cells);
    j0 = std::max(0, j0 - options.margin_cells);
    i1 = std::min(n - 1, i1 + options.margin_cells);
    j1 = std::min(n - 1, j1 + options.margin_cells);
  }
  const int w = i1 - i0 + 1;
  const int h = j1 - j0 + 1;
  cv::Mat image(h, w, CV_8UC1);
  for (int r = 0; r < h; ++r) {
    const int j = j1 - r;  // North up.
    uint8_t* row = image.ptr<uint8_t>(r);
    for (int c = 0; c < w; ++c)
      row[c] = static_cast<uint8_t>(map.at(i0 + c, j) >> 8);
  }
  auto to_pixel = [&](const Rigid2d& pose) {
    const Eigen::Vector2i cell = map.CellOf(pose.translation());
    return cv::Point(cell.x() - i0, j1 - cell.y());
  };
  const auto& trajectory = options.map_T_base_trajectory;
  for (size_t k = 1; k < trajectory.size(); ++k) {
    cv::line(image, to_pixel(trajectory[k - 1]), to_pixel(trajectory[k]), 0);
  }
  std::vector<uint8_t> png;
  try {
    if (!cv::imencode(".png", image, png)) {
      return InternalError("OpenCV could not encode the map as PNG");
    }
  } catch (const cv::Exception& e) {
    return InternalError(std::string("OpenCV: ") + e.what());
  }
  return png;
}

MonteCarloSearchOptions LoopClosingSearchOptions() {
  MonteCarloSearchOptions options;
  options.sigma_xy_m = 0.6;
  options.sigma_theta_rad = 20.0 * std::numbers::pi / 180.0;
  options.stop_count = 100000;
  return options;
}

TinySlamScan BuildTinySlamScan(const Scan2d& scan,
                               const TinySlamOptions& options,
                               int span,
                               const SweepMotion& motion) {
  TinySlamScan out;
  const int n = static_cast<int>(scan.ranges_m.size());
  if (n == 0) return out;
  out.points.reserve(static_cast<size_t>(n * span));
  double max_range = scan.max_range_m > 0
                         ? scan.max_range_m
                         : std::numeric_limits<double>::infinity();
  if (options.max_range_m > 0)
    max_range = std::min(max_range, options.max_range_m);
  // The whole scan's angular extent, spread over n * span sub-beams.
  const double extent = scan.angle_increment_rad * (n - 1);
  const double sub_step = n * span > 1 ? extent / (n * span - 1) : 0.0;
  const double min_range = 0.5 * options.hole_width_m;
  for (int i = options.margin_beams; i < n - options.margin_beams; ++i) {
    const double r = scan.ranges_m[static_cast<size_t>(i)];
    const bool no_return = !(r > 0) || !std::isfinite(r) || r >= max_range;
    if (no_return && options.no_return_range_m <= 0) continue;
    if (!no_return && r <= min_range) continue;
    for (int j = 0; j < span; ++j) {
      const double bearing = scan.angle_min_rad + (i * span + j) * sub_step;
      const double d = no_return ? options.no_return_range_m : r;
      Eigen::Vector2d p(d * std::cos(bearing), d * std::sin(bearing));
      if (options.sweep_time_s_per_rad > 0) {
        const double tau =
            (bearing - scan.angle_min_rad) * options.sweep_time_s_per_rad;
        p = ArcMotion(motion.speed_mps * tau, motion.turn_rate_radps * tau) * p;
      }
      out.points.push_back({p.x(), p.y(), !no_return});
      if (!no_return) ++out.obstacles;
    }
  }
  return out;
}

namespace {

// The obstacle points of a scan in cell units (x / cell_size), packed for the
// score loop, which runs thousands of times per scan.
std::vector<double> ObstaclesInCells(const TinySlamScan& scan,
                                     double cell_size_m) {
  std::vector<double> xy;
  xy.reserve(2 * static_cast<size_t>(scan.obstacles));
  for (const TinySlamScan::Point& p : scan.points) {
    if (!p.obstacle) continue;
    xy.push_back(p.x_m / cell_size_m);
    xy.push_back(p.y_m / cell_size_m);
  }
  return xy;
}

int64_t Score(const HoleMap& map,
              const std::vector<double>& xy_cells,
              const Rigid2d& map_T_laser) {
  const double inv_cell = 1.0 / map.cell_size_m();
  const double c = std::cos(map_T_laser.theta());
  const double s = std::sin(map_T_laser.theta());
  // +0.5 folded in: cell = floor(g / cell + 0.5), and g >= 0 inside the map.
  const double tx =
      (map_T_laser.x() + map.origin_in_grid_m().x()) * inv_cell + 0.5;
  const double ty =
      (map_T_laser.y() + map.origin_in_grid_m().y()) * inv_cell + 0.5;
  const double size = map.size_cells();
  const uint16_t* cells = map.cells().data();
  const long stride = map.size_cells();
  int64_t sum = 0;
  int64_t points = 0;
  const size_t n = xy_cells.size();
  for (size_t k = 0; k < n; k += 2) {
    const double px = xy_cells[k], py = xy_cells[k + 1];
    const double gx = tx + c * px - s * py;
    const double gy = ty + s * px + c * py;
    if (gx >= 0 && gx < size && gy >= 0 && gy < size) {
      sum += cells[static_cast<long>(gy) * stride + static_cast<long>(gx)];
      ++points;
    }
  }
  return points > 0 ? sum * 1024 / points : kNoPointsDistance;
}

// The same mean, with the map read by bilinear interpolation between the
// four cell centres around each point: the score then varies continuously
// with the pose instead of in steps of a cell, so the search can settle
// between cells (a 5 cm cell is 1 degree of heading for a point 3 m away).
int64_t InterpolatedScore(const HoleMap& map,
                          const std::vector<double>& xy_cells,
                          const Rigid2d& map_T_laser) {
  const double inv_cell = 1.0 / map.cell_size_m();
  const double c = std::cos(map_T_laser.theta());
  const double s = std::sin(map_T_laser.theta());
  // Cell (i, j) is centred at grid coordinates (i, j) in cell units.
  const double tx = (map_T_laser.x() + map.origin_in_grid_m().x()) * inv_cell;
  const double ty = (map_T_laser.y() + map.origin_in_grid_m().y()) * inv_cell;
  const double last = map.size_cells() - 1;
  const uint16_t* cells = map.cells().data();
  const long stride = map.size_cells();
  double sum = 0;
  int64_t points = 0;
  const size_t n = xy_cells.size();
  for (size_t k = 0; k < n; k += 2) {
    const double px = xy_cells[k], py = xy_cells[k + 1];
    const double gx = tx + c * px - s * py;
    const double gy = ty + s * px + c * py;
    if (gx >= 0 && gx < last && gy >= 0 && gy < last) {
      const long ix = static_cast<long>(gx);
      const long iy = static_cast<long>(gy);
      const double fx = gx - static_cast<double>(ix);
      const double fy = gy - static_cast<double>(iy);
      const uint16_t* p = cells + iy * stride + ix;
      const double low = p[0] + fx * (p[1] - p[0]);
      const double high = p[stride] + fx * (p[stride + 1] - p[stride]);
      sum += low + fy * (high - low);
      ++points;
    }
  }
  return points > 0 ? static_cast<int64_t>(sum * 1024 / points)
                    : kNoPointsDistance;
}

int64_t ScoreOf(const HoleMap& map,
                const std::vector<double>& xy_cells,
                const Rigid2d& map_T_laser,
                bool interpolate) {
  return interpolate ? InterpolatedScore(map, xy_cells, map_T_laser)
                     : Score(map, xy_cells, map_T_laser);
}

}  // namespace

int64_t ScanToMapDistance(const HoleMap& map,
                          const TinySlamScan& scan,
                          const Rigid2d& map_T_laser,
                          bool interpolate) {
  return ScoreOf(
      map, ObstaclesInCells(scan, map.cell_size_m()), map_T_laser, interpolate);
}

void UpdateHoleMap(HoleMap& map,
                   const TinySlamScan& scan,
                   const Rigid2d& map_T_laser,
                   int quality,
                   double hole_width_m) {
  const double inv_cell = 1.0 / map.cell_size_m();
  const double c = std::cos(map_T_laser.theta());
  const double s = std::sin(map_T_laser.theta());
  const double gx = (map_T_laser.x() + map.origin_in_grid_m().x()) * inv_cell;
  const double gy = (map_T_laser.y() + map.origin_in_grid_m().y()) * inv_cell;
  const int x1 = FloorToInt(gx + 0.5);
  const int y1 = FloorToInt(gy + 0.5);
  const double half_hole = 0.5 * hole_width_m;
  const int size = map.size_cells();
  uint16_t* cells = map.mutable_cells().data();
  for (const TinySlamScan::Point& p : scan.points) {
    double x2p = c * p.x_m - s * p.y_m;
    double y2p = s * p.x_m + c * p.y_m;
    const int xp = FloorToInt(gx + x2p * inv_cell + 0.5);
    const int yp = FloorToInt(gy + y2p * inv_cell + 0.5);
    const double dist = std::hypot(x2p, y2p);
    if (!(dist > 0)) continue;
    const double add = half_hole / dist;
    x2p *= inv_cell * (1 + add);
    y2p *= inv_cell * (1 + add);
    const int x2 = FloorToInt(gx + x2p + 0.5);
    const int y2 = FloorToInt(gy + y2p + 0.5);
    const int value = p.obstacle ? kHoleMapObstacle : kHoleMapFree;
    const int q = p.obstacle ? quality : quality / 4;
    DrawHoleRay(cells, size, x1, y1, x2, y2, xp, yp, value, q);
  }
}

MonteCarloResult MonteCarloSearch(const HoleMap& map,
                                  const TinySlamScan& scan,
                                  const Rigid2d& start_map_T_laser,
                                  const MonteCarloSearchOptions& options,
                                  uint64_t seed) {
  internal::Gaussian gaussian(seed);
  const std::vector<double> xy = ObstaclesInCells(scan, map.cell_size_m());
  MonteCarloResult result;
  Rigid2d best = start_map_T_laser;
  Rigid2d last_best = start_map_T_laser;
  int64_t best_distance =
      ScoreOf(map, xy, start_map_T_laser, options.interpolate_map);
  int64_t last_best_distance = best_distance;
  result.start_distance = best_distance;
  result.evaluations = 1;
  double sigma_xy = options.sigma_xy_m;
  double sigma_theta = options.sigma_theta_rad;
  int counter = 0;
  do {
    // Three draws per candidate, in the order x, y, theta, as the original.
    const double x = last_best.x() + sigma_xy * gaussian.Next();
    const double y = last_best.y() + sigma_xy * gaussian.Next();
    const double theta = last_best.theta() + sigma_theta * gaussian.Next();
    const Rigid2d candidate(x, y, theta);
    const int64_t distance =
        ScoreOf(map, xy, candidate, options.interpolate_map);
    ++result.evaluations;
    if (distance < best_distance) {
      best_distance = distance;
      best = candidate;
    } else {
      ++counter;
    }
    if (counter > options.stop_count / 3 &&
        best_distance < last_best_distance) {
      last_best = best;
      last_best_distance = best_distance;
      counter = 0;
      sigma_xy *= 0.5;
      sigma_theta *= 0.5;
      ++result.sigma_halvings;
    }
  } while (counter < options.stop_count);
  // The refinement: a pattern search, greedy along each axis in turn.
  double step_xy = options.refine_xy_m;
  double step_theta = options.refine_theta_rad;
  constexpr int kMaxMovesPerLevel = 64;
  for (int level = 0; level < options.refine_levels; ++level) {
    for (int moves = 0; moves < kMaxMovesPerLevel; ++moves) {
      bool improved = false;
      for (int axis = 0; axis < 6; ++axis) {
        const double sign = axis % 2 == 0 ? 1.0 : -1.0;
        const Rigid2d candidate(
            best.x() + (axis / 2 == 0 ? sign * step_xy : 0.0),
            best.y() + (axis / 2 == 1 ? sign * step_xy : 0.0),
            best.theta() + (axis / 2 == 2 ? sign * step_theta : 0.0));
        const int64_t distance =
            ScoreOf(map, xy, candidate, options.interpolate_map);
        ++result.evaluations;
        if (distance < best_distance) {
          best_distance = distance;
          best = candidate;
          improved = true;
        }
      }
      if (!improved) break;
      ++result.refine_moves;
    }
    step_xy *= 0.5;
    step_theta *= 0.5;
  }
  // The quadratic fit, in grid units (-1, 0, 1 spacings per axis).
  for (int iteration = 0; iteration < options.fit_iterations; ++iteration) {
    Eigen::Matrix<double, 10, 10> normal =
        Eigen::Matrix<double, 10, 10>::Zero();
    Eigen::Matrix<double, 10, 1> rhs = Eigen::Matrix<double, 10, 1>::Zero();
    for (int i = -1; i <= 1; ++i) {
      for (int j = -1; j <= 1; ++j) {
        for (int k = -1; k <= 1; ++k) {
          const Rigid2d candidate(best.x() + i * options.fit_xy_m,
                                  best.y() + j * options.fit_xy_m,
                                  best.theta() + k * options.fit_theta_rad);
          const double value = static_cast<double>(
              ScoreOf(map, xy, candidate, options.interpolate_map));
          ++result.evaluations;
          Eigen::Matrix<double, 10, 1> row;
          row << 1, i, j, k, i * i, j * j, k * k, i * j, i * k, j * k;
          normal += row * row.transpose();
          rhs += row * value;
        }
      }
    }
    const Eigen::Matrix<double, 10, 1> c = normal.ldlt().solve(rhs);
    Eigen::Matrix3d hessian;
    hessian << 2 * c(4), c(7), c(8), c(7), 2 * c(5), c(9), c(8), c(9), 2 * c(6);
    const Eigen::Vector3d gradient(c(1), c(2), c(3));
    // A corridor leaves one direction flat: a small ridge keeps the step
    // along it bounded, and the clamp below keeps it within the grid.
    hessian +=
        1e-3 * std::abs(hessian.trace()) / 3 * Eigen::Matrix3d::Identity();
    const Eigen::LLT<Eigen::Matrix3d> llt(hessian);
    if (llt.info() != Eigen::Success) break;
    const Eigen::Vector3d step =
        (-llt.solve(gradient)).cwiseMax(-1.0).cwiseMin(1.0);
    if (!step.allFinite()) break;
    best = Rigid2d(best.x() + step.x() * options.fit_xy_m,
                   best.y() + step.y() * options.fit_xy_m,
                   best.theta() + step.z() * options.fit_theta_rad);
    best_distance = ScoreOf(map, xy, best, options.interpolate_map);
    ++result.evaluations;
    ++result.refine_moves;
  }
  result.map_T_laser = best;
  result.distance = best_distance;
  return result;
}

TinySlam::TinySlam(const TinySlamOptions& options,
                   const Rigid2d& base_T_laser,
                   const Rigid2d& initial_map_T_base)
    : options_(options),
      base_T_laser_(base_T_laser),
      map_(options.map_size_cells,
           options.cell_size_m,
           // The first pose sits at the origin fractions, wherever it is in
           // the map frame.
           Eigen::Vector2d(options.origin_fraction_x * options.map_size_cells *
                               options.cell_size_m,
                           options.origin_fraction_y * options.map_size_cells *
                               options.cell_size_m) -
               initial_map_T_base.translation()),
      map_T_base_(initial_map_T_base) {}

StatusOr<TinySlam> TinySlam::Create(const TinySlamOptions& options,
                                    const Rigid2d& base_T_laser,
                                    const Rigid2d& initial_map_T_base) {
  RFS_RETURN_IF_ERROR(options.Validate());
  return TinySlam(options, base_T_laser, initial_map_T_base);
}

Status TinySlam::CheckScan(const Scan2d& scan) const {
  if (scan.ranges_m.empty()) {
    return InvalidArgumentError("scan at " + FormatSeconds(scan.t) +
                                " has no beams");
  }
  if (scan.ranges_m.size() > 1 && !(scan.angle_increment_rad > 0)) {
    return InvalidArgumentError("scan at " + FormatSeconds(scan.t) +
                                " has a non-positive angle increment");
  }
  if (scans_ > 0 && !(scan.t > last_time_)) {
    return InvalidArgumentError("scan at " + FormatSeconds(scan.t) +
                                " is not after the previous one");
  }
  return Status::Ok();
}

namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

}  // namespace

StatusOr<TinySlamStep> TinySlam::Match(const Scan2d& scan,
                                       const Rigid2d& predicted_map_T_base,
                                       const SweepMotion& motion) const {
  const auto start = Clock::now();
  RFS_RETURN_IF_ERROR(CheckScan(scan));
  TinySlamStep step;
  step.t = scan.t;
  step.predicted_map_T_base = predicted_map_T_base;
  const TinySlamScan match_scan = BuildTinySlamScan(scan, options_, 1, motion);
  step.obstacle_points = match_scan.obstacles;
  Rigid2d map_T_laser = predicted_map_T_base * base_T_laser_;
  // The first scan has nothing to match against (a uniform map scores every
  // pose alike, so the original's search returns the start unchanged).
  if (options_.search_enabled && scans_ > 0 && match_scan.obstacles > 0) {
    step.search = MonteCarloSearch(map_,
                                   match_scan,
                                   map_T_laser,
                                   options_.search,
                                   MixSeed(options_.seed, scans_));
    step.searched = true;
    map_T_laser = step.search.map_T_laser;
  }
  step.map_T_base = map_T_laser * base_T_laser_.inverse();
  step.search_ms = MsSince(start);
  step.elapsed_ms = step.search_ms;
  return step;
}

Status TinySlam::Integrate(const Scan2d& scan,
                           const Rigid2d& map_T_base,
                           const SweepMotion& motion) {
  RFS_RETURN_IF_ERROR(CheckScan(scan));
  const TinySlamScan update_scan =
      BuildTinySlamScan(scan, options_, options_.map_update_span, motion);
  UpdateHoleMap(map_,
                update_scan,
                map_T_base * base_T_laser_,
                options_.map_quality,
                options_.hole_width_m);
  map_T_base_ = map_T_base;
  trajectory_.push_back({scan.t, map_T_base_});
  ++scans_;
  last_time_ = scan.t;
  return Status::Ok();
}

StatusOr<TinySlamStep> TinySlam::AddScan(
    const Scan2d& scan, const Rigid2d& odom_previous_T_current) {
  const auto start = Clock::now();
  RFS_RETURN_IF_ERROR(CheckScan(scan));
  SweepMotion motion;
  if (scans_ > 0) {
    const double dt = (scan.t - last_time_).seconds();
    const double s = odom_previous_T_current.x() >= 0
                         ? odom_previous_T_current.translation().norm()
                         : -odom_previous_T_current.translation().norm();
    motion.speed_mps = s / dt;
    motion.turn_rate_radps = odom_previous_T_current.theta() / dt;
  }
  const Rigid2d predicted =
      scans_ == 0 ? map_T_base_ : map_T_base_ * odom_previous_T_current;
  RFS_ASSIGN_OR_RETURN(TinySlamStep step, Match(scan, predicted, motion));
  const auto update_start = Clock::now();
  RFS_RETURN_IF_ERROR(Integrate(scan, step.map_T_base, motion));
  step.update_ms = MsSince(update_start);
  step.elapsed_ms = MsSince(start);
  return step;
}

std::string TinySlamRun::Summary() const {
  double evaluations = 0;
  int searched = 0;
  for (const TinySlamStep& s : steps) {
    if (!s.searched) continue;
    evaluations += s.search.evaluations;
    ++searched;
  }
  double path_m = 0;
  for (size_t i = 1; i < trajectory.size(); ++i) {
    path_m += (trajectory[i].odom_T_base.translation() -
               trajectory[i - 1].odom_T_base.translation())
                  .norm();
  }
  char buffer[256];
  std::snprintf(buffer,
                sizeof(buffer),
                "tinySLAM: %zu scans (%d skipped), %.2f ms per scan, %.0f "
                "evaluations per search, path %.2f m",
                steps.size(),
                skipped_scans,
                steps.empty() ? 0.0 : total_ms / steps.size(),
                searched > 0 ? evaluations / searched : 0.0,
                path_m);
  return buffer;
}

StatusOr<TinySlamRun> RunTinySlam(const std::vector<Scan2d>& scans,
                                  const std::vector<OdometryPose>& odometry,
                                  const Rigid2d& base_T_laser,
                                  const TinySlamOptions& options) {
  RFS_ASSIGN_OR_RETURN(TinySlam slam, TinySlam::Create(options, base_T_laser));
  TinySlamRun run{.trajectory = {},
                  .steps = {},
                  .map = HoleMap(1, 1.0, Eigen::Vector2d::Zero()),
                  .skipped_scans = 0,
                  .total_ms = 0};
  std::optional<Rigid2d> previous_odom;
  for (const Scan2d& scan : scans) {
    const std::optional<Rigid2d> odom = InterpolatePose(odometry, scan.t);
    if (!odom) {
      ++run.skipped_scans;
      continue;
    }
    const Rigid2d increment =
        previous_odom ? previous_odom->inverse() * *odom : Rigid2d::Identity();
    previous_odom = odom;
    RFS_ASSIGN_OR_RETURN(TinySlamStep step, slam.AddScan(scan, increment));
    run.total_ms += step.elapsed_ms;
    run.steps.push_back(step);
  }
  if (run.steps.empty()) {
    return InvalidArgumentError("no scan lies inside the odometry's time span");
  }
  run.trajectory = slam.trajectory();
  run.map = slam.map();
  return run;
}

RelocalizeResult RelocalizeScan(const HoleMap& map,
                                const Scan2d& scan,
                                const Rigid2d& base_T_laser,
                                const Rigid2d& start_map_T_base,
                                const TinySlamOptions& options,
                                const MonteCarloSearchOptions& search) {
  const TinySlamScan match_scan = BuildTinySlamScan(scan, options, 1);
  RelocalizeResult result;
  result.search = MonteCarloSearch(map,
                                   match_scan,
                                   start_map_T_base * base_T_laser,
                                   search,
                                   MixSeed(options.seed, ~0ull));
  result.map_T_base = result.search.map_T_laser * base_T_laser.inverse();
  return result;
}

}  // namespace rfs::slam
