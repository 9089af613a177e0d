#ifndef RFS_SLAM_OCCUPANCY_H_
#define RFS_SLAM_OCCUPANCY_H_

#include <cstdint>
#include <string>
#include <vector>

#include "core/options.h"
#include "core/records.h"
#include "core/rigid.h"
#include "core/status.h"

namespace rfs::slam {

// How crisp the map of a set of scans at a set of poses is, as a plain
// hit/miss occupancy grid counts it: every beam with a return marks the cells
// its ray crosses as missed and its end cell as hit (Bresenham, in the map
// frame). With consistent poses a wall is hit from every viewpoint in the same
// cells; with drifting poses the same wall is drawn at several offsets, so its
// cells are hit from some poses and crossed from others: ambiguous. The
// grid is independent of any SLAM method's own map, so it compares
// trajectories from different methods fairly.
struct OccupancyStatsOptions {
  // Raising it hides small pose errors (they stay within one cell).
  double cell_size_m = 0.05;
  // Cells crossed or hit fewer times are not counted (unobserved).
  int min_observations = 3;
  // hits / (hits + misses) at or above this: clearly wall; at or below
  // free_max_hit_fraction: clearly free; in between: ambiguous.
  double wall_min_hit_fraction = 0.5;
  double free_max_hit_fraction = 0.1;
  // Returns nearer than this are ignored (the robot's own body).
  double min_range_m = 0.3;
  // Bound on the grid (cells), against runaway trajectories.
  int64_t max_cells = 64'000'000;

  // The options' one description (occupancy_options.cc).
  static const OptionSchema<OccupancyStatsOptions>& Schema();
  // InvalidArgument naming the field ("OccupancyStatsOptions.cell_size_m"):
  // the schema's ranges, then free_max_hit_fraction <
  // wall_min_hit_fraction.
  Status Validate() const;
};

struct OccupancyStats {
  int64_t observed_cells = 0;
  int64_t wall_cells = 0;
  int64_t free_cells = 0;
  int64_t ambiguous_cells = 0;
  int64_t beams = 0;  // Traced.

  double wall_fraction() const;
  double free_fraction() const;
  double ambiguous_fraction() const;
  // "66270 observed cells: 0.0401 wall, 0.9076 free, 0.0523 ambiguous".
  std::string Summary() const;
};

// `map_T_base[i]` is the pose of scans[i]. Beams without a return (0, at or
// beyond max_range_m) are not traced. Errors: InvalidArgument for bad options
// or when the counts differ; ResourceExhausted when the scans span more than
// max_cells.
StatusOr<OccupancyStats> ComputeOccupancyStats(
    const std::vector<Scan2d>& scans,
    const std::vector<Rigid2d>& map_T_base,
    const Rigid2d& base_T_laser,
    const OccupancyStatsOptions& options = {});

}  // namespace rfs::slam

#endif  // RFS_SLAM_OCCUPANCY_H_
