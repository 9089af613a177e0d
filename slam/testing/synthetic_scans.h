#ifndef RFS_SLAM_TESTING_SYNTHETIC_SCANS_H_
#define RFS_SLAM_TESTING_SYNTHETIC_SCANS_H_

#include <Eigen/Core>
#include <vector>

#include "core/records.h"
#include "core/rigid.h"

namespace rfs::slam::testing {

// A wall segment of a synthetic floor plan, metres.
struct Wall {
  Eigen::Vector2d a;
  Eigen::Vector2d b;
};

// An 8 m x 6 m room with a 1 m pillar and a diagonal wall, so that no two
// poses inside it see the same scan.
std::vector<Wall> TestRoom();

// A noise-free laser scan of `walls` from world_T_laser: `beams` beams from
// angle_min_rad, `increment_rad` apart; nothing within max_range_m gives
// max_range_m (the Scan2d convention for "nothing in reach").
Scan2d RayCast(const std::vector<Wall>& walls,
               const Rigid2d& world_T_laser,
               double angle_min_rad,
               double increment_rad,
               int beams,
               double max_range_m);

// Laps of an ellipse (2.6 m x 1.9 m) inside TestRoom(), 150 poses a lap,
// one every 0.2 s, each with the scan of a laser of `fov_rad` (beams
// `increment_rad` apart, max_range_m), and odometry with 1 degree of
// heading noise a step (seed 5) and a 3 % too long stride: after a lap it
// ends about 0.3 m and several degrees off.
struct RoomLoop {
  std::vector<Scan2d> scans;
  std::vector<OdometryPose> odometry;
  std::vector<Rigid2d> truth;  // In the run's map frame (first pose at 0).
};
RoomLoop MakeRoomLoop(int laps,
                      double fov_rad,
                      double increment_rad,
                      double max_range_m);

}  // namespace rfs::slam::testing

#endif  // RFS_SLAM_TESTING_SYNTHETIC_SCANS_H_
