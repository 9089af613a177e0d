#ifndef RFS_SLAM_TINYSLAM_H_
#define RFS_SLAM_TINYSLAM_H_

#include <cstdint>
#include <numbers>
#include <string>
#include <vector>

#include "core/options.h"
#include "core/records.h"
#include "core/rigid.h"
#include "core/status.h"
#include "core/time.h"

namespace rfs::slam {

// tinySLAM (B. Steux, O. El Hamzaoui, "tinySLAM: A SLAM algorithm in less
// than 200 lines C-language program", ICARCV 2010; the CoreSLAM code of
// OpenSLAM, CoreSLAM.c / CoreSLAM_random.c / CoreSLAM_state.c), the paper's
// bearing correction near obstacles (section III-B). One map, one pose: each
// scan is matched against the map by a Monte-Carlo search around the odometry
// prediction, then drawn into the map at the best pose. The map is a "hole
// map": every obstacle is drawn as a V-shaped hole of width hole_width_m
// along its ray, so that the match score (the mean map value under the scan's
// obstacle points) has a smooth basin around the right pose. Distances and
// angles here are metres and radians; the original counts millimetres and
// degrees, and each option below gives the original's value in its units.

// Map values (16 bits): the original's TS_OBSTACLE and TS_NO_OBSTACLE; a new
// map holds their mean (ts_map_init).
inline constexpr uint16_t kHoleMapObstacle = 0;
inline constexpr uint16_t kHoleMapFree = 65500;
inline constexpr uint16_t kHoleMapUnknown =
    (kHoleMapObstacle + kHoleMapFree) / 2;

// A square grid of 16-bit cells in the run's `map` frame: cell (i, j) is
// centred at grid coordinates (i, j) * cell_size_m, and the map frame's origin
// sits at grid coordinates origin_in_grid_m. Cell (0, 0) is at the bottom
// left (x right, y up). Copyable (a 2048x2048 map is 8 MiB).
class HoleMap {
 public:
  HoleMap(int size_cells, double cell_size_m, Eigen::Vector2d origin_in_grid_m);

  int size_cells() const { return size_; }
  double cell_size_m() const { return cell_size_m_; }
  const Eigen::Vector2d& origin_in_grid_m() const { return origin_m_; }
  uint16_t at(int i, int j) const {
    return cells_[static_cast<size_t>(j) * static_cast<size_t>(size_) +
                  static_cast<size_t>(i)];
  }
  const std::vector<uint16_t>& cells() const { return cells_; }
  std::vector<uint16_t>& mutable_cells() { return cells_; }
  // The cell of a point of the map frame (the original's floor(x * scale +
  // 0.5)); may lie outside the grid.
  Eigen::Vector2i CellOf(const Eigen::Vector2d& map_point) const;

 private:
  int size_;
  double cell_size_m_;
  Eigen::Vector2d origin_m_;
  std::vector<uint16_t> cells_;
};

// The map as an 8-bit grey PNG (value >> 8, as ts_save_map_pgm writes it:
// black walls, white free space, mid-grey unknown), north up, optionally
// cropped to the observed cells plus a margin and with a trajectory drawn in
// black (the original's overlay).
struct HoleMapImageOptions {
  bool crop_to_observed = true;
  int margin_cells = 20;
  std::vector<Rigid2d> map_T_base_trajectory;
};
// Errors: Internal when encoding fails.
StatusOr<std::vector<uint8_t>> EncodeHoleMapPng(
    const HoleMap& map, const HoleMapImageOptions& options = {});

// The Monte-Carlo search of ts_monte_carlo_search: from the start pose, draw
// a candidate around the current best-so-far base (Gaussian in x, y and
// theta); keep it when its score is lower. After more than stop_count / 3
// failures, if the best improved on the base, it becomes the new base, the
// failure counter restarts and both sigmas halve. The search ends after
// stop_count failures since the last restart.
struct MonteCarloSearchOptions {
  // tinySLAM's state sigma_xy = 100 mm and sigma_theta = 20 degrees
  // (ts_state_init(..., 100, 20, 600, ...) in test_loop_closing.c; BreezySLAM
  // keeps both). They bound how far from the odometry prediction a match is
  // looked for; raising them finds larger odometry errors but takes longer
  // to settle and risks a jump to a similar-looking place. Halving during the
  // search gives the precision.
  double sigma_xy_m = 0.1;
  double sigma_theta_rad = 20.0 * std::numbers::pi / 180.0;
  // The original's stop = 1000. Raising it searches longer per scan (cost is
  // linear); lowering it risks stopping before the basin's floor.
  int stop_count = 1000;
  // Off (the original): each point reads the map cell it falls in, so the
  // score moves in steps of a cell. On: the map is interpolated bilinearly
  // between cell centres, so the score varies smoothly with the pose and the
  // search settles between cells.
  bool interpolate_map = false;
  // Coarse-to-fine refinement after the Monte-Carlo search (not in the
  // original; 0 turns it off): a pattern search from the best pose, stepping
  // +-refine_xy_m in x and y and +-refine_theta_rad in theta while that
  // lowers the score, then halving both steps, refine_levels times. The
  // original's search halves its sigmas only after it has improved on its
  // base, so when the prediction is already near the minimum (small odometry
  // errors: the usual case) it ends at full sigma and returns the prediction
  // moved by whatever lucky draw beat it; tinySLAM then follows the
  // odometry's small biases. The refinement walks down to the local minimum
  // instead (with interpolate_map, between cells). Each level costs a few
  // dozen evaluations.
  int refine_levels = 0;
  double refine_xy_m = 0.02;
  double refine_theta_rad = 0.005;
  // Then (0: off) a quadratic fit: the score on a 3x3x3 grid of poses
  // spaced fit_xy_m and fit_theta_rad around the pose, a least-squares
  // quadratic through the 27 values, and the move to its minimum (at most
  // one spacing per axis), fit_iterations times. The fit averages the score
  // over a few cells, so its minimum does not depend on which of the small
  // local minima between cells the search happened to reach from its start.
  int fit_iterations = 0;
  double fit_xy_m = 0.02;
  double fit_theta_rad = 0.004;

  // The options with their ranges (tinyslam_options.cc).
  static const OptionSchema<MonteCarloSearchOptions>& Schema();
  // InvalidArgument naming the field ("MonteCarloSearchOptions.stop_count").
  Status Validate() const;
};

// The loop-closing search of ts_close_loop_position (600 mm, 20 degrees,
// stop 100000): for relocalising a scan in an older map.
MonteCarloSearchOptions LoopClosingSearchOptions();

struct TinySlamOptions {
  // TS_MAP_SIZE = 2048 cells per side.
  int map_size_cells = 2048;
  // 1 / TS_MAP_SCALE: TS_MAP_SCALE = 0.1 cells per mm, 10 mm cells, so the
  // original map spans 20.48 m. Raising it covers larger buildings with the
  // same memory but coarsens the match.
  double cell_size_m = 0.01;
  // Where the first pose sits in the grid, as a fraction of its side (the
  // test program's startpos: 0.5 and 0.6).
  double origin_fraction_x = 0.5;
  double origin_fraction_y = 0.6;
  // TS_HOLE_WIDTH: 600 mm. The width of the V-shaped hole drawn around each
  // obstacle along its ray; also, returns nearer than half of it are ignored
  // (ts_build_scan). Raising it widens the match basin (tolerates larger
  // odometry errors) but blurs nearby walls together.
  double hole_width_m = 0.6;
  // The integration weight out of 256 of an obstacle ray (the quality 50 of
  // ts_iterative_map_building); rays without a return integrate at a quarter
  // of it (ts_map_update). Raising it makes the map follow new scans faster
  // (less memory of old, possibly wrong, ones).
  int map_quality = 50;
  // distance_no_detection = 4000 mm: a beam with no return (range 0, or at or
  // beyond the scan's max_range_m or max_range_m below) clears a free ray this
  // long. 0 disables free rays for such beams.
  double no_return_range_m = 4.0;
  // Returns at or beyond this count as "no return" (0: only the scan's own
  // max_range_m). Long rays cost map-update time.
  double max_range_m = 0.0;
  // detection_margin: beams this many from either end are ignored (70 on
  // the Hokuyo logs, where the robot's body is in view). 0 uses all beams.
  int margin_beams = 0;
  // Motion during the sweep: a scanner that sweeps its beams in bearing
  // order takes this long per radian (the Hokuyo URG-04LX: 100 ms per
  // revolution, 0.1 / (2 pi) s/rad; its 240 degree scan lasts 67 ms). Each
  // beam is then moved into the laser frame of the scan's time stamp (taken
  // as the first beam's) with the odometry's velocity over the last step:
  // bearing + w tau, and the arc v tau, w tau travelled by then (tinySLAM's
  // ts_build_scan applies the same rotation but subtracts the translation,
  // and uses the step before the last). 0 (the default) assumes the whole
  // scan is taken at once (a depth camera's horizon scan; a fast scanner).
  double sweep_time_s_per_rad = 0.0;
  // The map update draws each beam `map_update_span` times over interpolated
  // bearings (ts_build_scan with span 3) so that distant walls are drawn
  // without gaps; the match uses the beams as they are (span 1).
  int map_update_span = 3;
  MonteCarloSearchOptions search;
  // ts_random_init(&state->randomizer, 0xdead). The search draws from
  // std::mt19937_64 seeded with this (see internal/gaussian.h), so the same
  // scans, odometry and seed give the same trajectory and map, bit for bit on
  // one build.
  uint64_t seed = 0xdead;
  // Off: scans are drawn at the odometry prediction without any search (the
  // odometry-only map, for comparison).
  bool search_enabled = true;

  // Every option but the seed, the search's under "search.".
  static const OptionSchema<TinySlamOptions>& Schema();
  // InvalidArgument naming the field ("TinySlamOptions.cell_size_m").
  Status Validate() const;
};

// One scan as tinySLAM sees it, in the laser frame: obstacle points and the
// ends of free rays.
struct TinySlamScan {
  struct Point {
    double x_m = 0;
    double y_m = 0;
    bool obstacle = true;
  };
  std::vector<Point> points;
  int obstacles = 0;
};
// The base's motion while a scan is taken, for the sweep correction.
struct SweepMotion {
  double speed_mps = 0;
  double turn_rate_radps = 0;
};

// ts_build_scan: beams outside the margins, bearings spread over `span`
// sub-beams each (bearing of sub-beam k = angle_min + k * increment * (n - 1)
// / (n * span - 1)), obstacle points for ranges above hole_width / 2, free-ray
// ends at no_return_range_m for beams without a return; with
// sweep_time_s_per_rad, each point corrected for `motion` during the sweep.
TinySlamScan BuildTinySlamScan(const Scan2d& scan,
                               const TinySlamOptions& options,
                               int span,
                               const SweepMotion& motion = {});

// The match score of ts_distance_scan_to_map: 1024 times the mean map value
// under the obstacle points placed at map_T_laser (lower is better;
// 2,000,000,000 when none falls inside the map).
int64_t ScanToMapDistance(const HoleMap& map,
                          const TinySlamScan& scan,
                          const Rigid2d& map_T_laser,
                          bool interpolate = false);

// ts_map_update: draws every point's ray from the laser into the map with the
// hole profile, obstacles at `quality` / 256, free rays at quality / 4.
void UpdateHoleMap(HoleMap& map,
                   const TinySlamScan& scan,
                   const Rigid2d& map_T_laser,
                   int quality,
                   double hole_width_m);

struct MonteCarloResult {
  Rigid2d map_T_laser;
  int64_t distance = 0;        // Score at the result.
  int64_t start_distance = 0;  // Score at the start pose.
  int evaluations = 0;
  int sigma_halvings = 0;
  int refine_moves = 0;  // Steps the refinement took.
};
// ts_monte_carlo_search, on the laser pose. Deterministic in the generator's
// state.
MonteCarloResult MonteCarloSearch(const HoleMap& map,
                                  const TinySlamScan& scan,
                                  const Rigid2d& start_map_T_laser,
                                  const MonteCarloSearchOptions& options,
                                  uint64_t seed);

// What one AddScan did.
struct TinySlamStep {
  Time t;
  Rigid2d predicted_map_T_base;  // Previous pose composed with the odometry.
  Rigid2d map_T_base;            // After the search.
  bool searched = false;
  MonteCarloResult search;
  int obstacle_points = 0;
  double elapsed_ms = 0;  // The whole step.
  double search_ms = 0;   // Of which the Monte-Carlo search,
  double update_ms = 0;   // and the map update.
};

// The online tinySLAM loop (ts_iterative_map_building). Not thread-safe.
class TinySlam {
 public:
  // base_T_laser places the scanner on the base (the Hokuyo logs: 145 mm
  // ahead; depth horizon scans are already in the base frame: identity).
  // Errors: InvalidArgument for bad options.
  static StatusOr<TinySlam> Create(const TinySlamOptions& options,
                                   const Rigid2d& base_T_laser,
                                   const Rigid2d& initial_map_T_base = {});

  // Integrates one scan. `odom_previous_T_current` is the odometry's motion
  // since the previous scan (ignored for the first; with the time between the
  // scans, it also gives the sweep correction's velocity). Errors:
  // InvalidArgument for a scan without beams, with an increment that is not
  // positive, or not after the previous scan.
  StatusOr<TinySlamStep> AddScan(const Scan2d& scan,
                                 const Rigid2d& odom_previous_T_current);

  // The two halves of AddScan, for callers that fuse tinySLAM's estimate
  // with other sensors (the online stage keeps only its heading). Match
  // searches the pose of `scan` from `predicted_map_T_base` in the current
  // map and changes nothing (its step has update_ms 0); Integrate draws the
  // scan into the map at `map_T_base`, which becomes the pose the next
  // prediction starts from. AddScan is Match at the odometry's prediction
  // followed by Integrate at the pose found. `motion` is the base's velocity
  // during the scan, for the sweep correction. Errors: as AddScan.
  StatusOr<TinySlamStep> Match(const Scan2d& scan,
                               const Rigid2d& predicted_map_T_base,
                               const SweepMotion& motion = {}) const;
  Status Integrate(const Scan2d& scan,
                   const Rigid2d& map_T_base,
                   const SweepMotion& motion = {});

  const Rigid2d& map_T_base() const { return map_T_base_; }
  const HoleMap& map() const { return map_; }
  const std::vector<OdometryPose>& trajectory() const { return trajectory_; }
  const TinySlamOptions& options() const { return options_; }
  const Rigid2d& base_T_laser() const { return base_T_laser_; }

 private:
  TinySlam(const TinySlamOptions& options,
           const Rigid2d& base_T_laser,
           const Rigid2d& initial_map_T_base);
  Status CheckScan(const Scan2d& scan) const;

  TinySlamOptions options_;
  Rigid2d base_T_laser_;
  HoleMap map_;
  Rigid2d map_T_base_;
  std::vector<OdometryPose> trajectory_;  // map_T_base per scan.
  uint64_t scans_ = 0;
  Time last_time_;
};

// Runs tinySLAM over a whole log: the odometry motion between scans comes from
// `odometry` interpolated at the scan times (scans outside its time span are
// skipped and counted).
struct TinySlamRun {
  std::vector<OdometryPose> trajectory;  // map_T_base per integrated scan.
  std::vector<TinySlamStep> steps;
  HoleMap map;
  int skipped_scans = 0;
  double total_ms = 0;

  // "tinySLAM: 756 scans (0 skipped), 3.1 ms per scan, mean 1460
  // evaluations, path 44.1 m".
  std::string Summary() const;
};
// Errors: as TinySlam::Create and AddScan; InvalidArgument when no scan lies
// inside the odometry's time span.
StatusOr<TinySlamRun> RunTinySlam(const std::vector<Scan2d>& scans,
                                  const std::vector<OdometryPose>& odometry,
                                  const Rigid2d& base_T_laser,
                                  const TinySlamOptions& options = {});

// Relocalises one scan in a map (the loop-closing check of
// test_loop_closing.c: the scan at the loop's end is matched against the map
// as it was early in the run, from the pose the run reached). Returns the
// base pose found.
struct RelocalizeResult {
  Rigid2d map_T_base;
  MonteCarloResult search;
};
RelocalizeResult RelocalizeScan(const HoleMap& map,
                                const Scan2d& scan,
                                const Rigid2d& base_T_laser,
                                const Rigid2d& start_map_T_base,
                                const TinySlamOptions& options,
                                const MonteCarloSearchOptions& search);

}  // namespace rfs::slam

#endif  // RFS_SLAM_TINYSLAM_H_
