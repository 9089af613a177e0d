// DP-SLAM on its own sample log, loop5 (the release's ATRV Jr, about 56 m
// round a block of offices), with the release's map and laser model and
// motion model; 50 particles, the release's default.
#include <gtest/gtest.h>

#include <cstdio>
#include <ctime>

#include "core/angle.h"
#include "core/testing/test_env.h"
#include "slam/dpslam.h"
#include "slam/occupancy.h"
#include "slam/testing/datasets.h"
#include "slam/testing/map_checks.h"

namespace rfs::slam {
namespace {

// The log ends with the robot back in the corridor it started in, about 4 m
// short of its start; the first 46 scans (the start, a turn on the spot
// and the first 2 m) saw that stretch.
constexpr int kEarlyLast = 45;

struct Loop5 {
  testing::LaserLog log;
  Rigid2d base_T_laser{kAtrvJrLaserAheadM, 0, 0};
  DpSlamRun run;
  DpSlamRun odometry_only;  // One particle, no noise: the motion model's mean.
  std::vector<Rigid2d> poses, odometry_poses;
  double cpu_s = 0;
};

const Loop5* RunLoop5() {
  static const Loop5* result = []() -> const Loop5* {
    auto* out = new Loop5;
    const auto dir = rfs::testing::FindDataset("laser2d-dpslam-loop5");
    rfs::testing::TempDir tmp;
    auto log = testing::LoadDpSlamLog(dir / "loop5.log.gz", tmp.path());
    if (!log.ok()) {
      ADD_FAILURE() << log.status();
      return nullptr;
    }
    out->log = std::move(*log);
    DpSlamOptions options;
    options.motion = AtrvJrMotion();
    options.particles = 50;
    const std::clock_t c0 = std::clock();
    auto run = RunDpSlam(
        out->log.scans, out->log.odometry_poses, out->base_T_laser, options);
    out->cpu_s = rfs::testing::CpuSecondsSince(c0);
    if (!run.ok()) {
      ADD_FAILURE() << run.status();
      return nullptr;
    }
    out->run = std::move(*run);
    options.particles = 1;
    options.samples_per_particle = 1;
    options.motion.noise_scale = 0;
    auto plain = RunDpSlam(
        out->log.scans, out->log.odometry_poses, out->base_T_laser, options);
    if (!plain.ok()) {
      ADD_FAILURE() << plain.status();
      return nullptr;
    }
    out->odometry_only = std::move(*plain);
    for (const auto& p : out->run.trajectory)
      out->poses.push_back(p.odom_T_base);
    for (const auto& p : out->odometry_only.trajectory) {
      out->odometry_poses.push_back(p.odom_T_base);
    }
    std::printf("loop5: %s (%.1f s CPU)\n",
                out->run.summary.ToString().c_str(),
                out->cpu_s);
    return out;
  }();
  return result;
}

// The loop closes without any loop-closing step: the last scan, relocalised
// in the map of the first 46 scans (tinySLAM's loop-closing search, 0.6 m
// and 20 degrees around the run's pose), lies within 0.3 m and 3 degrees of
// where the run put it (measured: under a cell, 0.000 m and 0.00 degree,
// at seed 1). The motion model's mean alone ends 2.3 m and 12.9 degrees
// off that reference.
TEST(DpSlamLoop5Test, LoopClosesWithoutLoopClosing) {
  RFS_REQUIRE_DATASET(dir, "laser2d-dpslam-loop5");
  const Loop5* r = RunLoop5();
  ASSERT_NE(r, nullptr);
  ASSERT_EQ(r->run.trajectory.size(), 551u);
  EXPECT_EQ(r->run.summary.integrated + r->run.summary.skipped_small_motion + 1,
            551);
  const int last = static_cast<int>(r->poses.size()) - 1;
  const testing::LoopDeviation loop = testing::MeasureLoopDeviation(
      r->log.scans, r->poses, r->base_T_laser, 0, kEarlyLast, last);
  // The odometry-only run, registered to DP-SLAM's at the early stretch's
  // end, against the same reference.
  const Rigid2d odometry_end = r->poses[kEarlyLast] *
                               r->odometry_poses[kEarlyLast].inverse() *
                               r->odometry_poses[last];
  const Rigid2d odometry_error = odometry_end.inverse() * loop.reference;
  std::printf("loop5 loop: DP-SLAM %.3f m %.2f deg; odometry %.3f m %.2f deg\n",
              loop.translation_m,
              loop.rotation_deg,
              odometry_error.translation().norm(),
              RadToDeg(std::abs(odometry_error.theta())));
  EXPECT_LT(loop.translation_m, 0.3);
  EXPECT_LT(loop.rotation_deg, 3.0);
  // The reference is a real fix, not the search's start kept for want of
  // overlap: from the run's pose moved 0.25 m and 3 degrees, the search
  // comes back to it.
  std::vector<Rigid2d> moved = r->poses;
  moved[static_cast<size_t>(last)] =
      moved[static_cast<size_t>(last)] * Rigid2d(0.2, -0.15, DegToRad(3.0));
  const testing::LoopDeviation again = testing::MeasureLoopDeviation(
      r->log.scans, moved, r->base_T_laser, 0, kEarlyLast, last);
  const Rigid2d back = loop.reference.inverse() * again.reference;
  std::printf(
      "  relocalised from a moved start: %.3f m %.2f deg from the "
      "reference\n",
      back.translation().norm(),
      RadToDeg(std::abs(back.theta())));
  EXPECT_LT(back.translation().norm(), 0.1);
  EXPECT_LT(RadToDeg(std::abs(back.theta())), 1.5);
  EXPECT_GT(odometry_error.translation().norm(), 1.0);
  // Peak memory: the tree stays below twice the particles.
  EXPECT_LT(r->run.summary.peak_memory.ancestry_nodes, 100);
}

// No doubled walls: the walls the last 51 scans draw lie on those of the
// first 46 scans (at the poses each run gives them). Of the late wall cells
// with an early wall within 0.5 m, the share within 2 cells (10 cm) of one
// was 0.63 for DP-SLAM and 0.06 for the odometry (measured; its late walls
// are drawn 0.35 m away); the whole log's hit/miss grid has half the
// odometry's ambiguous cells (0.023 against 0.049).
TEST(DpSlamLoop5Test, NoDoubledWalls) {
  RFS_REQUIRE_DATASET(dir, "laser2d-dpslam-loop5");
  const Loop5* r = RunLoop5();
  ASSERT_NE(r, nullptr);
  const int last = static_cast<int>(r->poses.size()) - 1;
  // The first kEarlyLast scans against the last 50, at `poses`.
  const auto late_on_early = [&](const std::vector<Rigid2d>& poses) {
    return testing::MeasureWallOffset(r->log.scans,
                                      poses,
                                      r->base_T_laser,
                                      0,
                                      kEarlyLast,
                                      last - 50,
                                      last,
                                      0.05,
                                      0.5);
  };
  const testing::WallOffset slam = late_on_early(r->poses);
  const testing::WallOffset odometry = late_on_early(r->odometry_poses);
  auto slam_stats =
      ComputeOccupancyStats(r->log.scans, r->poses, r->base_T_laser);
  auto odometry_stats =
      ComputeOccupancyStats(r->log.scans, r->odometry_poses, r->base_T_laser);
  ASSERT_TRUE(slam_stats.ok() && odometry_stats.ok());
  std::printf(
      "loop5 walls, late on early: DP-SLAM %d of %d compared, median %.3f m, "
      "coincident %.2f; odometry %d of %d, median %.3f m, coincident %.2f\n"
      "  DP-SLAM  %s\n  odometry %s\n",
      slam.compared,
      slam.late_wall_cells,
      slam.median_m,
      slam.coincident_fraction,
      odometry.compared,
      odometry.late_wall_cells,
      odometry.median_m,
      odometry.coincident_fraction,
      slam_stats->Summary().c_str(),
      odometry_stats->Summary().c_str());
  EXPECT_GT(slam.compared, 100);
  EXPECT_GT(slam.coincident_fraction, 0.5);
  EXPECT_LT(slam.median_m, 0.1);
  EXPECT_LT(odometry.coincident_fraction, 0.25);
  EXPECT_LT(slam_stats->ambiguous_fraction(),
            0.7 * odometry_stats->ambiguous_fraction());
  // The exported map has the corridors' walls.
  auto files = EncodeNav2Map(r->run.map);
  ASSERT_TRUE(files.ok());
  EXPECT_GT(r->run.map.KnownCells(), 50000);
}

}  // namespace
}  // namespace rfs::slam
