#include "slam/occupancy.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "slam/testing/synthetic_scans.h"

namespace rfs::slam {
namespace {

// A loop through the test room with 360-degree scans every 0.1 m.
struct Loop {
  std::vector<Scan2d> scans;
  std::vector<Rigid2d> truth;
};

Loop MakeLoop() {
  Loop loop;
  const auto walls = testing::TestRoom();
  for (int k = 0; k < 120; ++k) {
    const double a = 2 * std::numbers::pi * k / 120.0;
    const Rigid2d pose(
        2.6 * std::cos(a), 1.9 * std::sin(a), a + std::numbers::pi / 2);
    loop.truth.push_back(pose);
    loop.scans.push_back(testing::RayCast(
        walls, pose, -std::numbers::pi, std::numbers::pi / 180, 360, 10.0));
  }
  return loop;
}

TEST(OccupancyStatsTest, DriftMakesWallsAmbiguous) {
  const Loop loop = MakeLoop();
  auto crisp = ComputeOccupancyStats(loop.scans, loop.truth, Rigid2d());
  ASSERT_TRUE(crisp.ok()) << crisp.status();
  // A heading drift of 0.1 degree per scan (12 degrees over the loop).
  std::vector<Rigid2d> drifted;
  for (size_t k = 0; k < loop.truth.size(); ++k) {
    drifted.push_back(Rigid2d(0, 0, 0.1 * std::numbers::pi / 180 * k) *
                      loop.truth[k]);
  }
  auto blurred = ComputeOccupancyStats(loop.scans, drifted, Rigid2d());
  ASSERT_TRUE(blurred.ok());
  EXPECT_EQ(crisp->beams, blurred->beams);
  EXPECT_GT(crisp->observed_cells, 1000) << crisp->Summary();
  // Exact poses: walls are hit in the same cells from everywhere; the few
  // ambiguous cells are those a wall crosses at a grazing angle.
  EXPECT_LT(crisp->ambiguous_fraction(), 0.04) << crisp->Summary();
  EXPECT_GT(blurred->ambiguous_fraction(), 2 * crisp->ambiguous_fraction())
      << blurred->Summary();
  // Drift spreads each wall over more cells, crossed from other poses.
  EXPECT_GT(crisp->free_fraction(), blurred->free_fraction());
  EXPECT_LT(crisp->ambiguous_cells, blurred->ambiguous_cells);
}

TEST(OccupancyStatsTest, RefusesMismatchedInput) {
  const Loop loop = MakeLoop();
  EXPECT_EQ(ComputeOccupancyStats(loop.scans, {}, Rigid2d()).status().code(),
            StatusCode::kInvalidArgument);
  OccupancyStatsOptions tiny;
  tiny.max_cells = 100;
  EXPECT_EQ(ComputeOccupancyStats(loop.scans, loop.truth, Rigid2d(), tiny)
                .status()
                .code(),
            StatusCode::kResourceExhausted);
  OccupancyStatsOptions bad;
  bad.wall_min_hit_fraction = 0.05;
  EXPECT_FALSE(
      ComputeOccupancyStats(loop.scans, loop.truth, Rigid2d(), bad).ok());
}

TEST(OccupancyStatsOptionsTest, ValidateNamesTheField) {
  EXPECT_TRUE(OccupancyStatsOptions().Validate().ok());
  OccupancyStatsOptions o;
  o.cell_size_m = 0;
  EXPECT_EQ(o.Validate().context(), "OccupancyStatsOptions.cell_size_m");
  o = OccupancyStatsOptions();
  o.max_cells = 0;
  EXPECT_EQ(o.Validate().context(), "OccupancyStatsOptions.max_cells");
  o = OccupancyStatsOptions();
  o.wall_min_hit_fraction = 0.05;  // Below free_max_hit_fraction (0.1).
  EXPECT_EQ(o.Validate().context(),
            "OccupancyStatsOptions.free_max_hit_fraction");
}

}  // namespace
}  // namespace rfs::slam
