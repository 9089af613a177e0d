#include "sim/walk.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "sim/internal/random.h"

namespace rfs::sim {

Status WalkOptions::Validate() const {
  auto bad = [](const char* field, const char* why) {
    return InvalidArgumentError(why, std::string("walk.") + field);
  };
  if (!(speed_mps > 0.1 && speed_mps <= 3))
    return bad("speed_mps", "must be within (0.1, 3] m/s");
  if (!(speed_jitter_fraction >= 0 && speed_jitter_fraction <= 0.5))
    return bad("speed_jitter_fraction", "must be within [0, 0.5]");
  if (!(pause_probability >= 0 && pause_probability <= 1))
    return bad("pause_probability", "must be within [0, 1]");
  if (!(min_pause_s >= 0 && min_pause_s <= max_pause_s && max_pause_s <= 600))
    return bad("min_pause_s", "need 0 <= min_pause_s <= max_pause_s <= 600");
  if (!(sample_period_s >= 0.001 && sample_period_s <= 1))
    return bad("sample_period_s", "must be within [0.001, 1] s");
  if (!(laptop_height_m > 0 && laptop_height_m < 3))
    return bad("laptop_height_m", "must be within (0, 3) m");
  return Status::Ok();
}

StatusOr<std::vector<TruthSample>> SimulateWalk(const World& world,
                                                const WalkOptions& options,
                                                double duration_s,
                                                Time start,
                                                uint64_t seed) {
  std::vector<Eigen::Vector3d> route;
  for (const Eigen::Vector2d& p : world.walk_route_m)
    route.emplace_back(p.x(), p.y(), 0.0);
  if (route.size() < 2)
    return InvalidArgumentError("the world has no walk route",
                                "world.walk_route_m");
  return SimulateRouteWalk(route, options, duration_s, start, seed);
}

StatusOr<std::vector<TruthSample>> SimulateRouteWalk(
    const std::vector<Eigen::Vector3d>& route,
    const WalkOptions& options,
    double duration_s,
    Time start,
    uint64_t seed) {
  RFS_RETURN_IF_ERROR(options.Validate());
  if (!(duration_s > 0 && duration_s <= 24 * 3600))
    return InvalidArgumentError("must be within (0, 86400] s", "duration_s");
  if (route.size() < 2)
    return InvalidArgumentError("needs at least 2 waypoints", "walk route");
  internal::Rng rng(internal::StreamSeed(seed, "walk"));
  const double dt = options.sample_period_s;
  const int64_t samples =
      static_cast<int64_t>(std::floor(duration_s / dt + 1e-9));
  // Walk state: on the leg from route[from] to route[to].
  size_t from = 0;
  size_t to = 1;
  int direction = 1;
  double along = 0;
  auto leg_speed = [&] {
    return options.speed_mps *
           std::max(0.3, 1 + options.speed_jitter_fraction * rng.Normal());
  };
  double speed = leg_speed();
  double pause_left = 0;
  double walked = 0;
  double heading = 0;
  std::vector<TruthSample> out;
  out.reserve(static_cast<size_t>(samples) + 1);
  for (int64_t k = 0; k <= samples; ++k) {
    const Eigen::Vector3d a = route[from];
    const Eigen::Vector3d b = route[to];
    const double len = (b - a).norm();
    const Eigen::Vector3d dir = (b - a) / len;
    if (dir.head<2>().squaredNorm() > 1e-12)
      heading = std::atan2(dir.y(), dir.x());
    const Eigen::Vector3d p = a + along * dir;
    out.push_back({start + Duration::FromNs(std::llround(k * dt * 1e9)),
                   Rigid2d(p.head<2>(), heading),
                   walked,
                   p.z()});
    double step = dt;
    if (pause_left > 0) {
      const double used = std::min(pause_left, step);
      pause_left -= used;
      step -= used;
    }
    while (step > 0) {
      const double leg_len = (route[to] - route[from]).norm();
      const double remaining = leg_len - along;
      const double go = std::min(remaining, speed * step);
      along += go;
      walked += go;
      step -= go / speed;
      if (along < leg_len - 1e-9) break;
      // At a waypoint: maybe pause, then take the next leg (turning back at
      // the route's ends).
      if ((to == route.size() - 1 && direction > 0) ||
          (to == 0 && direction < 0))
        direction = -direction;
      from = to;
      to = static_cast<size_t>(static_cast<int>(to) + direction);
      along = 0;
      speed = leg_speed();
      if (rng.Bernoulli(options.pause_probability)) {
        pause_left = rng.Uniform(options.min_pause_s, options.max_pause_s);
        const double used = std::min(pause_left, step);
        pause_left -= used;
        step -= used;
      }
    }
  }
  return out;
}

}  // namespace rfs::sim
