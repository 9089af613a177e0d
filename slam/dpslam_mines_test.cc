// DP-SLAM on tinySLAM's Mines runs exp1/exp2 (wheel encoders + Hokuyo).
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <numbers>

#include "core/testing/test_env.h"
#include "slam/dpslam.h"
#include "slam/occupancy.h"
#include "slam/testing/datasets.h"
#include "slam/testing/map_checks.h"
#include "slam/wheel_odometry.h"

namespace rfs::slam {
namespace {

double CpuSince(std::clock_t c0) {
  return static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
}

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
  auto env = [](const char* n, double d) {
    return std::getenv(n) ? std::atof(std::getenv(n)) : d;
  };
  options.motion.alpha1_rad_per_rad = env("A1", options.motion.alpha1_rad_per_rad);
  options.motion.alpha2_rad_per_m = env("A2", options.motion.alpha2_rad_per_m);
  options.motion.alpha3_m_per_m = env("A3", options.motion.alpha3_m_per_m);
  options.motion.min_rotation_std_rad = env("MINROT", options.motion.min_rotation_std_rad);
  options.particles = (int)env("P", options.particles);
  options.range_std_m = env("SIGMA", options.range_std_m);
  options.max_range_m = env("MAXR", options.max_range_m);
  return options;
}

struct MinesResult {
  size_t scans = 0;
  DpSlamRun run;
  OccupancyStats slam, odometry;
  testing::LoopDeviation loop;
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
  const double cpu_s = CpuSince(c0);
  out.scans = log->scans.size();
  out.run = std::move(*run);
  std::vector<Rigid2d> poses, plain;
  for (const auto& p : out.run.trajectory) poses.push_back(p.odom_T_base);
  for (const Scan2d& s : log->scans) {
    plain.push_back(InterpolatePose(*odometry, s.t).value_or(Rigid2d()));
  }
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
      "%s: %s (%.1f s CPU)\n  loop at %d: %.3f m %.2f deg\n"
      "  DP-SLAM  %s\n  odometry %s\n",
      file.c_str(),
      out.run.summary.ToString().c_str(),
      cpu_s,
      loop_scan,
      out.loop.translation_m,
      out.loop.rotation_deg,
      out.slam.Summary().c_str(),
      out.odometry.Summary().c_str());
}

// Runs to the end with a consistent map: every scan gets a pose, the
// hit/miss grid of the whole run has fewer ambiguous cells than the wheel
// odometry's, and at exp1's scan 350 (back at its start) the pose agrees
// with the map of the first 51 scans.
TEST(DpSlamMinesTest, Exp1RunsToTheEndWithAConsistentMap) {
  RFS_REQUIRE_DATASET(dir, "laser2d-tinyslam-mines");
  MinesResult r;
  RunMines("exp1.dat.gz", 350, r);
  if (HasFatalFailure()) return;
  EXPECT_EQ(r.run.trajectory.size(), r.scans);
  EXPECT_LT(r.slam.ambiguous_fraction(), 0.8 * r.odometry.ambiguous_fraction());
  EXPECT_LT(r.loop.translation_m, 0.3);
  EXPECT_LT(r.loop.rotation_deg, 3.0);
}

TEST(DpSlamMinesTest, Exp2RunsToTheEndWithAConsistentMap) {
  RFS_REQUIRE_DATASET(dir, "laser2d-tinyslam-mines");
  MinesResult r;
  RunMines("exp2.dat.gz", -1, r);
  if (HasFatalFailure()) return;
  EXPECT_EQ(r.run.trajectory.size(), r.scans);
  EXPECT_LT(r.slam.ambiguous_fraction(), 0.8 * r.odometry.ambiguous_fraction());
}

}  // namespace
}  // namespace rfs::slam
