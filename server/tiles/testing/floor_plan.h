#ifndef RFS_SERVER_TILES_TESTING_FLOOR_PLAN_H_
#define RFS_SERVER_TILES_TESTING_FLOOR_PLAN_H_

#include "server/tiles/occupancy_tiles.h"
#include "sim/world.h"

namespace rfs::server::tiles::testing {

// The simulator's floor plan as an occupancy grid in the building frame, for
// tests and benchmarks that need a realistic grid: walls occupied (two cells
// thick), the rest of the walls' bounding box (plus a 0.5 m margin) free.
OccupancyGrid FloorPlanGrid(const sim::World& world,
                            double resolution_m = 0.05);

}  // namespace rfs::server::tiles::testing

#endif  // RFS_SERVER_TILES_TESTING_FLOOR_PLAN_H_
