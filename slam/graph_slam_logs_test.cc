// The submap graph SLAM on the shared CARMEN logs (GMapping-corrected
// reference poses, odometry made from them with the importer's noise model,
// seed 7): Kümmerle-style relative errors over the reference pose pairs
// within 1 m. About 11 s of CPU for Intel's run and 83 s for Freiburg 079's
// (95 s with the logs' loading): ctest label `long`.
#include <gtest/gtest.h>

#include <cstdio>
#include <ctime>

#include "core/testing/test_env.h"
#include "slam/evaluation.h"
#include "slam/graph_slam.h"
#include "slam/relations.h"
#include "slam/testing/datasets.h"

namespace rfs::slam {
namespace {

struct LogResult {
  RelationErrorResult errors;
  RelationErrorResult odometry;
  GraphSlamSummary summary;
  double cpu_s = 0;
};

LogResult RunOnLog(const std::filesystem::path& file) {
  LogResult out;
  rfs::testing::TempDir tmp;
  auto log = testing::LoadCarmenLog(file, tmp.path(), uint64_t{7});
  EXPECT_TRUE(log.ok()) << log.status();
  if (!log.ok()) return out;
  const std::clock_t c0 = std::clock();
  auto run =
      RunGraphSlam(log->scans, log->odometry_poses, log->base_T_laser, {});
  out.cpu_s = rfs::testing::CpuSecondsSince(c0);
  EXPECT_TRUE(run.ok()) << run.status();
  if (!run.ok()) return out;
  EXPECT_EQ(run->trajectory.size(), log->scans.size());
  out.summary = run->summary;
  auto relations =
      GenerateRelations(TrajectoryFromGroundTruth(log->ground_truth));
  EXPECT_TRUE(relations.ok());
  auto errors =
      ComputeRelationErrors(TrajectoryFromPoses2d(run->trajectory), *relations);
  auto odometry = ComputeRelationErrors(
      TrajectoryFromPoses2d(log->odometry_poses), *relations);
  EXPECT_TRUE(errors.ok() && odometry.ok());
  out.errors = *errors;
  out.odometry = *odometry;
  std::printf("%s\n  graph    %s (%.1f s CPU)\n  odometry %s\n",
              run->summary.ToString().c_str(),
              errors->Summary().c_str(),
              out.cpu_s,
              odometry->Summary().c_str());
  // The map for the tiles: the walls of a building.
  int walls = 0;
  for (float p : run->map.occupancy) walls += p >= 0.65f ? 1 : 0;
  EXPECT_GT(walls, 5000);
  return out;
}

// Intel (910 scans, 2651 s): measured mean 0.043 m, max 0.23 m, the loop
// revisits 0.053 m; perturbed odometry 4.06 m. Cartographer reports 0.0229
// m on Kümmerle's relations (docs/algorithms.md says why ours are higher).
TEST(GraphSlamLogsTest, IntelHoldsItsLoops) {
  RFS_REQUIRE_DATASET(dir, "laser2d-carmen-corrected");
  const LogResult r = RunOnLog(dir / "intel-corrected.log.gz");
  EXPECT_LT(r.errors.translation_m.mean, 0.05);
  EXPECT_LT(r.errors.translation_m.max, 0.3);
  EXPECT_LT(r.errors.revisit_translation_m.mean, 0.065);
  EXPECT_GT(r.summary.loop_closures, 300);
  EXPECT_LT(20 * r.errors.translation_m.mean, r.odometry.translation_m.mean);
}

// Freiburg 079 (4791 scans, 1061 s): measured mean 0.0338 m, max 0.23 m,
// the loop revisits 0.038 m.
// Cartographer: 0.0452 m.
TEST(GraphSlamLogsTest, Freiburg079BeatsCartographersFigure) {
  RFS_REQUIRE_DATASET(dir, "laser2d-carmen-corrected");
  const LogResult r = RunOnLog(dir / "freiburg-079-corrected.log.gz");
  EXPECT_LT(r.errors.translation_m.mean, 0.0452);
  EXPECT_LT(r.errors.translation_m.max, 0.3);
  EXPECT_LT(r.errors.revisit_translation_m.mean, 0.045);
}

}  // namespace
}  // namespace rfs::slam
