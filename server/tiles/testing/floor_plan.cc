#include "server/tiles/testing/floor_plan.h"

#include <algorithm>
#include <cmath>

namespace rfs::server::tiles::testing {

OccupancyGrid FloorPlanGrid(const sim::World& world, double resolution_m) {
  OccupancyGrid g;
  g.resolution_m = resolution_m;
  g.frame = "building";
  const Eigen::Vector2d lo = world.min_m - Eigen::Vector2d(0.5, 0.5);
  const Eigen::Vector2d hi = world.max_m + Eigen::Vector2d(0.5, 0.5);
  g.frame_T_origin = Rigid2d(lo.x(), lo.y(), 0);
  g.width = static_cast<int>(std::ceil((hi.x() - lo.x()) / resolution_m));
  g.height = static_cast<int>(std::ceil((hi.y() - lo.y()) / resolution_m));
  g.cells.assign(static_cast<size_t>(g.width) * g.height, 0);
  for (const sim::Wall& w : world.walls) {
    const double len = (w.b_m - w.a_m).norm();
    const int steps = std::max(1, static_cast<int>(len / (resolution_m / 3)));
    for (int s = 0; s <= steps; ++s) {
      const Eigen::Vector2d p = w.a_m + (w.b_m - w.a_m) * (double(s) / steps);
      const int i = static_cast<int>((p.x() - lo.x()) / resolution_m);
      const int j = static_cast<int>((p.y() - lo.y()) / resolution_m);
      for (int dj = 0; dj <= 1; ++dj) {
        for (int di = 0; di <= 1; ++di) {
          if (i + di >= 0 && j + dj >= 0 && i + di < g.width &&
              j + dj < g.height) {
            g.cells[static_cast<size_t>(j + dj) * g.width + i + di] = 100;
          }
        }
      }
    }
  }
  return g;
}

}  // namespace rfs::server::tiles::testing
