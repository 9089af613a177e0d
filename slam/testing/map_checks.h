#ifndef RFS_SLAM_TESTING_MAP_CHECKS_H_
#define RFS_SLAM_TESTING_MAP_CHECKS_H_

#include <Eigen/Core>
#include <vector>

#include "core/records.h"
#include "core/rigid.h"
#include "slam/occupancy_grid.h"
#include "slam/tinyslam.h"

namespace rfs::slam::testing {

// Doubled walls, measured directly: the walls the scans in [early_first,
// early_last] draw at their poses against those the scans in [late_first,
// late_last] draw (a plain hit/miss grid of cell_size_m cells: a cell hit at
// least twice and in at least half of the rays that reach it is wall). Where
// the late walls lie within search_m of an early wall (the stretch both
// passes saw), the distance from each late wall cell to the nearest early
// one: a loop that closed puts the second pass's walls on the first's (a
// cell or so apart), one that did not draws them again at the loop's error.
struct WallOffset {
  int late_wall_cells = 0;
  int compared = 0;  // Late wall cells with an early wall within search_m.
  double median_m = 0;
  double p90_m = 0;
  // Of the compared cells, the share with an early wall within 2 cells.
  double coincident_fraction = 0;
};
WallOffset MeasureWallOffset(const std::vector<Scan2d>& scans,
                             const std::vector<Rigid2d>& map_T_base,
                             const Rigid2d& base_T_laser,
                             int early_first,
                             int early_last,
                             int late_first,
                             int late_last,
                             double cell_size_m = 0.05,
                             double search_m = 1.0);

// How far apart a trajectory's start and a later pose are, as in
// tinySLAM's test_loop_closing.c: the scans first..last are drawn at the
// trajectory's own poses into a tinySLAM hole map (the start map), the scan
// `query` is relocalised in it with the loop-closing search (0.6 m, 20
// degrees) from the trajectory's pose there; the deviation is between that
// pose and the relocalised one.
struct LoopDeviation {
  Rigid2d reference;  // Where the start map puts the query scan.
  double translation_m = 0;
  double rotation_deg = 0;
};
LoopDeviation MeasureLoopDeviation(const std::vector<Scan2d>& scans,
                                   const std::vector<Rigid2d>& map_T_base,
                                   const Rigid2d& base_T_laser,
                                   int first,
                                   int last,
                                   int query,
                                   const TinySlamOptions& tinyslam = {});

}  // namespace rfs::slam::testing

#endif  // RFS_SLAM_TESTING_MAP_CHECKS_H_
