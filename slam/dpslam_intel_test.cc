// DP-SLAM on the Intel Research Lab log (CARMEN, GMapping-corrected reference
// poses, odometry made from them with the importer's documented noise model).
// About 40 s of CPU at the 100 particles the log needs (50 lose the big loop:
// relative error 0.61 m): ctest label `long`.
#include <gtest/gtest.h>

#include <cstdio>
#include <ctime>

#include "core/testing/test_env.h"
#include "slam/dpslam.h"
#include "slam/evaluation.h"
#include "slam/relations.h"
#include "slam/testing/datasets.h"

namespace rfs::slam {
namespace {

// The Intel options (docs/algorithms.md, DP-SLAM): 5 cm cells and a 5 cm
// range std (the SICK LMS of the Intel log, with corrected poses, is far
// more consistent than the loop5 release's 13 cm model assumes).
DpSlamOptions IntelOptions() {
  DpSlamOptions options;
  options.particles = 100;
  options.cell_size_m = 0.05;
  options.range_std_m = 0.05;
  return options;
}

// Intel, 910 scans: the odometry is the reference perturbed with the
// importer's noise model (ingest/importers/odometry_noise.h, seed 7, the
// same as `rfsurvey import carmen --perturb-odometry 7`). Kümmerle-style
// relative error over every pose pair within 1 m in the reference:
// DP-SLAM's mean translational error must be under 0.05 m and at least 3x
// smaller than the noisy odometry's.
TEST(DpSlamIntelTest, RelativeErrorBeatsPerturbedOdometry) {
  RFS_REQUIRE_DATASET(dir, "laser2d-carmen-corrected");
  rfs::testing::TempDir tmp;
  auto log = testing::LoadCarmenLog(
      dir / "intel-corrected.log.gz", tmp.path(), uint64_t{7});
  ASSERT_TRUE(log.ok()) << log.status();
  ASSERT_EQ(log->scans.size(), 910u);
  const std::clock_t c0 = std::clock();
  auto run = RunDpSlam(
      log->scans, log->odometry_poses, log->base_T_laser, IntelOptions());
  ASSERT_TRUE(run.ok()) << run.status();
  const double cpu_s = rfs::testing::CpuSecondsSince(c0);
  const Trajectory reference = TrajectoryFromGroundTruth(log->ground_truth);
  RelationGeneratorOptions ro;
  ro.max_distance_m = 1.0;
  auto relations = GenerateRelations(reference, ro);
  ASSERT_TRUE(relations.ok()) << relations.status();
  auto slam =
      ComputeRelationErrors(TrajectoryFromPoses2d(run->trajectory), *relations);
  auto odometry = ComputeRelationErrors(
      TrajectoryFromPoses2d(log->odometry_poses), *relations);
  ASSERT_TRUE(slam.ok() && odometry.ok());
  std::printf(
      "intel: %s (%.1f s CPU for %.0f s of data)\n  DP-SLAM  %s\n"
      "  odometry %s\n",
      run->summary.ToString().c_str(),
      cpu_s,
      run->summary.data_s,
      slam->Summary().c_str(),
      odometry->Summary().c_str());
  EXPECT_EQ(run->trajectory.size(), 910u);
  EXPECT_LT(slam->translation_m.mean, 0.05);
  EXPECT_LT(3 * slam->translation_m.mean, odometry->translation_m.mean);
  EXPECT_LT(slam->rotation_rad.mean, odometry->rotation_rad.mean);
}

}  // namespace
}  // namespace rfs::slam
