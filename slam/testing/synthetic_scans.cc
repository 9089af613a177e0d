#include "slam/testing/synthetic_scans.h"

#include <cmath>
#include <limits>
#include <numbers>
#include <random>

#include "core/angle.h"

namespace rfs::slam::testing {

std::vector<Wall> TestRoom() {
  std::vector<Wall> walls;
  auto box = [&](double x0, double y0, double x1, double y1) {
    walls.push_back({{x0, y0}, {x1, y0}});
    walls.push_back({{x1, y0}, {x1, y1}});
    walls.push_back({{x1, y1}, {x0, y1}});
    walls.push_back({{x0, y1}, {x0, y0}});
  };
  box(-4, -3, 4, 3);                        // The room.
  box(-0.5, -0.4, 0.5, 0.6);                // A pillar in the middle.
  walls.push_back({{-4, 1.5}, {-2.5, 3}});  // A diagonal corner.
  return walls;
}

Scan2d RayCast(const std::vector<Wall>& walls,
               const Rigid2d& world_T_laser,
               double angle_min_rad,
               double increment_rad,
               int beams,
               double max_range_m) {
  Scan2d scan;
  scan.angle_min_rad = angle_min_rad;
  scan.angle_increment_rad = increment_rad;
  scan.max_range_m = max_range_m;
  const Eigen::Vector2d o = world_T_laser.translation();
  for (int i = 0; i < beams; ++i) {
    const double bearing =
        world_T_laser.theta() + angle_min_rad + i * increment_rad;
    const Eigen::Vector2d d(std::cos(bearing), std::sin(bearing));
    double best = std::numeric_limits<double>::infinity();
    for (const Wall& w : walls) {
      // o + t d = a + s (b - a), t > 0, s in [0, 1].
      const Eigen::Vector2d e = w.b - w.a;
      const double den = d.x() * (-e.y()) - d.y() * (-e.x());
      if (std::abs(den) < 1e-12) continue;
      const Eigen::Vector2d r = w.a - o;
      const double t = (r.x() * (-e.y()) - r.y() * (-e.x())) / den;
      const double s = (d.x() * r.y() - d.y() * r.x()) / den;
      if (t > 1e-9 && s >= 0 && s <= 1) best = std::min(best, t);
    }
    scan.ranges_m.push_back(
        static_cast<float>(best < max_range_m ? best : max_range_m));
  }
  return scan;
}

RoomLoop MakeRoomLoop(int laps,
                      double fov_rad,
                      double increment_rad,
                      double max_range_m) {
  constexpr double kPi = std::numbers::pi;
  RoomLoop loop;
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0.0, DegToRad(1.0));
  Rigid2d odom;
  std::vector<Rigid2d> world;
  const int beams = static_cast<int>(std::lround(fov_rad / increment_rad)) + 1;
  for (int k = 0; k < 150 * laps; ++k) {
    const double a = 2 * kPi * k / 150.0;
    const Rigid2d pose(2.6 * std::cos(a) - 2.6, 1.9 * std::sin(a), a + kPi / 2);
    if (k > 0) {
      const Rigid2d step = world.back().inverse() * pose;
      odom =
          odom *
          Rigid2d(1.03 * step.x(), 1.03 * step.y(), step.theta() + noise(rng));
    }
    world.push_back(pose);
    Scan2d scan = RayCast(TestRoom(),
                          Rigid2d(2.6, 0, 0) * pose,
                          -0.5 * fov_rad,
                          increment_rad,
                          beams,
                          max_range_m);
    scan.t = Time::FromSeconds(0.2 * k);
    loop.scans.push_back(scan);
    loop.odometry.push_back({scan.t, odom});
  }
  for (const Rigid2d& w : world) loop.truth.push_back(world[0].inverse() * w);
  return loop;
}

}  // namespace rfs::slam::testing
