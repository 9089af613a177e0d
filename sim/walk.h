#ifndef RFS_SIM_WALK_H_
#define RFS_SIM_WALK_H_

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/status.h"
#include "core/time.h"
#include "sim/robot.h"
#include "sim/world.h"

namespace rfs::sim {

// A person carrying a laptop along World::walk_route_m at walking speed,
// pausing now and then, back and forth along the route until the time is up.
// Their heading follows the leg they walk.
struct WalkOptions {
  double speed_mps = 1.2;
  // Std of a random factor on the speed, drawn for each leg.
  double speed_jitter_fraction = 0.1;
  // Chance of stopping at a waypoint, and how long (uniform in the range).
  double pause_probability = 0.35;
  double min_pause_s = 3;
  double max_pause_s = 15;
  // Ground-truth sampling of the walk.
  double sample_period_s = 0.05;
  // The laptop's WiFi antenna above the floor.
  double laptop_height_m = 1.0;

  Status Validate() const;
};

// The walk's true poses every sample_period_s for duration_s from start
// (`distance_m` is the path walked). InvalidArgument when options are bad or
// the world has no walk route.
StatusOr<std::vector<TruthSample>> SimulateWalk(const World& world,
                                                const WalkOptions& options,
                                                double duration_s,
                                                Time start,
                                                uint64_t seed);

// The same along a route in three dimensions (a campus's: z the height of
// the floor walked, changing on stairs); the truth's z_m follows it and the
// heading the leg's horizontal direction (the last one on a vertical leg).
// InvalidArgument for bad options or fewer than 2 waypoints.
StatusOr<std::vector<TruthSample>> SimulateRouteWalk(
    const std::vector<Eigen::Vector3d>& route,
    const WalkOptions& options,
    double duration_s,
    Time start,
    uint64_t seed);

}  // namespace rfs::sim

#endif  // RFS_SIM_WALK_H_
