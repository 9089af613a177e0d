#ifndef RFS_SIM_INTERNAL_SEGMENTS_H_
#define RFS_SIM_INTERNAL_SEGMENTS_H_

#include <Eigen/Core>
#include <cmath>

namespace rfs::sim::internal {

// The z of the cross product of two plane vectors.
inline double Cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

// Whether the segment from -> to crosses the wall wall_a -> wall_b. Ends of
// the segment lying on the wall (an AP mounted on it, a receiver against it)
// do not count; passing through one of the wall's ends does.
inline bool CrossesWall(const Eigen::Vector2d& from,
                        const Eigen::Vector2d& to,
                        const Eigen::Vector2d& wall_a,
                        const Eigen::Vector2d& wall_b) {
  const Eigen::Vector2d d = to - from;
  const Eigen::Vector2d e = wall_b - wall_a;
  const double denom = Cross(d, e);
  if (std::abs(denom) < 1e-12) return false;
  const Eigen::Vector2d ao = wall_a - from;
  const double s = Cross(ao, e) / denom;
  const double t = Cross(ao, d) / denom;
  return s > 0 && s < 1 && t >= 0 && t <= 1;
}

}  // namespace rfs::sim::internal

#endif  // RFS_SIM_INTERNAL_SEGMENTS_H_
