// DP-SLAM on tinySLAM's Mines runs exp1/exp2 (wheel encoders + Hokuyo).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <ctime>
#include <numbers>

#include "core/angle.h"
#include "core/testing/test_env.h"
#include "slam/dpslam.h"
#include "slam/occupancy.h"
#include "slam/testing/datasets.h"
#include "slam/testing/map_checks.h"
#include "slam/wheel_odometry.h"

namespace rfs::slam {
namespace {

// The Mines logs' Hokuyo URG-04LX: 682 beams over 240 degrees swept in 67
// ms, 70 masked at either end (tinySLAM's test program), 4 m of range used.
DpSlamOptions MinesOptions() {
  DpSlamOptions options;
  options.particles = 50;
  options.cell_size_m = 0.05;
  options.range_std_m = 0.05;
  options.margin_beams = 70;
  options.beam_stride = 3;
  options.max_range_m = 4.0;
  options.sweep_time_s_per_rad = 0.1 / (2 * std::numbers::pi);
  // The wheel odometry turns 17 degrees between scans 15 and 20 of exp1
  // where the robot does not (tinySLAM's test notes it too): rotation noise
  // proportional to the odometry's turn must cover an error as large as the
  // turn itself.
  options.motion.alpha1_rad_per_rad = 0.5;
  options.motion.min_rotation_std_rad = 0.01;
  return options;
}

struct MinesResult {
  size_t scans = 0;
  DpSlamRun run;
  OccupancyStats slam, odometry;
  testing::LoopDeviation loop;
  double heading_25_deg = 0, odometry_heading_25_deg = 0;
};

void RunMines(const std::string& file, int loop_scan, MinesResult& out) {
  const auto dir = rfs::testing::FindDataset("laser2d-tinyslam-mines");
  ASSERT_FALSE(dir.empty());
  rfs::testing::TempDir tmp;
  auto log = testing::LoadTinySlamLog(dir / file, tmp.path());
  ASSERT_TRUE(log.ok()) << log.status();
  auto odometry = DeadReckonDifferentialDrive(log->wheel_encoders, log->wheels);
  ASSERT_TRUE(odometry.ok()) << odometry.status();
  const std::clock_t c0 = std::clock();
  auto run =
      RunDpSlam(log->scans, *odometry, log->base_T_laser, MinesOptions());
  ASSERT_TRUE(run.ok()) << run.status();
  const double cpu_s = rfs::testing::CpuSecondsSince(c0);
  out.scans = log->scans.size();
  out.run = std::move(*run);
  std::vector<Rigid2d> poses, plain;
  for (const auto& p : out.run.trajectory) poses.push_back(p.odom_T_base);
  for (const Scan2d& s : log->scans) {
    plain.push_back(InterpolatePose(*odometry, s.t).value_or(Rigid2d()));
  }
  out.heading_25_deg = RadToDeg(poses[25].theta());
  out.odometry_heading_25_deg = RadToDeg(plain[25].theta());
  auto a = ComputeOccupancyStats(log->scans, poses, log->base_T_laser);
  auto b = ComputeOccupancyStats(log->scans, plain, log->base_T_laser);
  ASSERT_TRUE(a.ok() && b.ok());
  out.slam = *a;
  out.odometry = *b;
  if (loop_scan >= 0) {
    out.loop = testing::MeasureLoopDeviation(
        log->scans, poses, log->base_T_laser, 0, 50, loop_scan);
  }
  std::printf(
      "%s: %s (%.1f s CPU)\n  heading at scan 25: %.1f deg (odometry "
      "%.1f)\n  loop at %d: %.3f m %.2f deg\n  DP-SLAM  %s\n  odometry %s\n",
      file.c_str(),
      out.run.summary.ToString().c_str(),
      cpu_s,
      out.heading_25_deg,
      out.odometry_heading_25_deg,
      loop_scan,
      out.loop.translation_m,
      out.loop.rotation_deg,
      out.slam.Summary().c_str(),
      out.odometry.Summary().c_str());
}

// Runs to the end with a consistent map: every scan gets a pose, the
// odometry's false 17 degree turn at scans 15-20 is not followed (the heading
// at scan 25 stays within 4 degrees of the start's; the odometry's: 17.6),
// and the hit/miss grid of the whole run has fewer ambiguous cells than the
// wheel odometry's (measured: 0.061 against 0.082 of the observed cells).
// Not asserted, and a departure from tinySLAM's own result: at scan 350,
// back at the start, DP-SLAM's pose is 3.4 m and 6.7 degrees from where the
// map of the first 51 scans puts that scan (tinySLAM: 0.34 m); its drift
// over the loop is not corrected at these options (docs/algorithms.md).
TEST(DpSlamMinesTest, Exp1RunsToTheEndWithAConsistentMap) {
  RFS_REQUIRE_DATASET(dir, "laser2d-tinyslam-mines");
  MinesResult r;
  RunMines("exp1.dat.gz", 350, r);
  if (HasFatalFailure()) return;
  EXPECT_EQ(r.run.trajectory.size(), r.scans);
  EXPECT_LT(std::abs(r.heading_25_deg), 4.0);
  EXPECT_GT(std::abs(r.odometry_heading_25_deg), 15.0);
  EXPECT_LT(r.slam.ambiguous_fraction(),
            0.85 * r.odometry.ambiguous_fraction());
}

// exp2: every scan a pose, and a tighter map than the odometry's: fewer
// cells observed (measured 67046 against 73894: walls drawn once) and fewer
// ambiguous ones (5303 against 6340).
TEST(DpSlamMinesTest, Exp2RunsToTheEndWithAConsistentMap) {
  RFS_REQUIRE_DATASET(dir, "laser2d-tinyslam-mines");
  MinesResult r;
  RunMines("exp2.dat.gz", -1, r);
  if (HasFatalFailure()) return;
  EXPECT_EQ(r.run.trajectory.size(), r.scans);
  EXPECT_LT(r.slam.observed_cells, 0.95 * r.odometry.observed_cells);
  EXPECT_LT(r.slam.ambiguous_cells, 0.9 * r.odometry.ambiguous_cells);
}

}  // namespace
}  // namespace rfs::slam
