#include "slam/graph_slam.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <vector>

#include "core/angle.h"
#include "slam/internal/ceres_scan_matcher.h"
#include "slam/internal/correlative_matcher.h"
#include "slam/internal/probability_grid.h"
#include "slam/testing/synthetic_scans.h"

namespace rfs::slam {
namespace {

constexpr double kPi = std::numbers::pi;
using internal::ProbabilityGrid;

std::vector<Eigen::Vector2d> Points(const Scan2d& scan) {
  std::vector<Eigen::Vector2d> out;
  for (size_t i = 0; i < scan.ranges_m.size(); ++i) {
    const double b = scan.angle_min_rad + i * scan.angle_increment_rad;
    const double r = scan.ranges_m[i];
    if (r < scan.max_range_m)
      out.emplace_back(r * std::cos(b), r * std::sin(b));
  }
  return out;
}

Scan2d RoomScan(const Rigid2d& world_T_laser) {
  return testing::RayCast(
      testing::TestRoom(), world_T_laser, -kPi / 2, kPi / 180, 181, 10.0);
}

// The test room mapped from ten poses along its south side, each scan
// inserted with the free space of its rays.
ProbabilityGrid RoomGrid() {
  ProbabilityGrid grid(0.05);
  for (int k = 0; k < 10; ++k) {
    const Rigid2d pose(-3 + 0.5 * k, -2 + 0.1 * k, 0.1 * k);
    std::vector<Eigen::Vector2d> hits;
    for (const Eigen::Vector2d& p : Points(RoomScan(pose))) {
      hits.push_back(pose * p);
    }
    EXPECT_TRUE(grid.Insert(pose.translation(), hits, {}, {}).ok());
  }
  return grid;
}

// Odds updates once per scan: a cell hit twice reads 0.55^2 odds, a free
// one 0.49, clamped at 0.9 after many hits; unknown cells read 0.1 and the
// grid grows to cover whatever is inserted.
TEST(ProbabilityGridTest, OddsUpdatesOncePerScan) {
  ProbabilityGrid grid(0.1);
  const Eigen::Vector2d origin(0.05, 0.05);
  const std::vector<Eigen::Vector2d> hits = {{1.05, 0.05}, {1.06, 0.04}};
  ASSERT_TRUE(grid.Insert(origin, hits, {}, {}).ok());
  EXPECT_NEAR(grid.Probability(10, 0), 0.55, 1e-6);  // Two hits, one update.
  EXPECT_NEAR(grid.Probability(5, 0), 0.49, 1e-6);
  EXPECT_FALSE(grid.Known(5, 1));
  EXPECT_EQ(grid.Probability(5, 1), ProbabilityGrid::kUnknownProbability);
  ASSERT_TRUE(grid.Insert(origin, hits, {}, {}).ok());
  const double odds = 0.55 / 0.45;
  EXPECT_NEAR(grid.Probability(10, 0), odds * odds / (1 + odds * odds), 1e-6);
  for (int k = 0; k < 40; ++k)
    ASSERT_TRUE(grid.Insert(origin, hits, {}, {}).ok());
  EXPECT_NEAR(grid.Probability(10, 0), ProbabilityGrid::kMaxProbability, 1e-6);
  // A ray without a return frees its whole length, end cell included; far
  // cells grow the grid.
  ASSERT_TRUE(grid.Insert(origin, {}, {{-20.05, 0.05}}, {}).ok());
  EXPECT_NEAR(grid.Probability(-201, 0), 0.49, 1e-6);
  EXPECT_LE(grid.x0(), -201 - ProbabilityGrid::kMargin);
  ProbabilityGrid::InsertOptions small;
  small.max_cells = 1000;
  EXPECT_EQ(grid.Insert(origin, {{500, 500}}, {}, small).code(),
            StatusCode::kResourceExhausted);
}

// Branch and bound returns the best pose of the window exactly: the same
// score as scoring every discretised pose of a (smaller) window.
TEST(CorrelativeMatcherTest, BranchAndBoundEqualsExhaustiveSearch) {
  const ProbabilityGrid grid = RoomGrid();
  const internal::PrecomputedGridStack stack(grid, 5);
  const Rigid2d truth(-1.0, -1.2, 0.15);
  const std::vector<Eigen::Vector2d> points = Points(RoomScan(truth));
  const Rigid2d start(-0.62, -1.41, 0.21);
  internal::BranchAndBoundOptions bb;
  bb.linear_window_m = 0.5;
  bb.angular_window_rad = 0.1;
  bb.min_score = 0.2;
  const auto found = internal::BranchAndBoundMatch(stack, points, start, bb);
  ASSERT_TRUE(found.has_value());
  // Exhaustive: the real-time search scores the same discretisation; with
  // no motion prior its best raw score is the window's best.
  internal::RealTimeSearchOptions all;
  all.linear_window_m = 0.5;
  all.angular_window_rad = 0.1;
  all.translation_cost_weight = 0;
  all.rotation_cost_weight = 0;
  const auto exhaustive =
      internal::RealTimeCorrelativeMatch(grid, points, start, all);
  EXPECT_NEAR(found->score, exhaustive.raw_score, 1.0 / 255);
  EXPECT_LT(found->evaluated, exhaustive.evaluated / 4);
  std::printf("branch and bound: %lld scores against %lld exhaustive\n",
              static_cast<long long>(found->evaluated),
              static_cast<long long>(exhaustive.evaluated));
  EXPECT_LT((found->grid_T_base.translation() - truth.translation()).norm(),
            0.08);
  EXPECT_LT(std::abs(found->grid_T_base.theta() - truth.theta()), 0.03);
  // A min_score above every pose's: no match.
  bb.min_score = 0.89;
  EXPECT_FALSE(internal::BranchAndBoundMatch(stack, points, start, bb));
}

// The real-time search followed by Ceres on the smoothed grid recovers a
// pose from a prediction 4 cm and 1.7 degrees off, to about a centimetre.
TEST(CorrelativeMatcherTest, RealTimeSearchAndCeresRefineRecoverThePose) {
  const ProbabilityGrid grid = RoomGrid();
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n01(0, 1);
  double sum_m = 0, sum_rad = 0, start_m = 0;
  const int n = 30;
  for (int i = 0; i < n; ++i) {
    const Rigid2d truth(-2.5 + 0.08 * i, -1.5 + 0.01 * i, 0.015 * i);
    const std::vector<Eigen::Vector2d> points = Points(RoomScan(truth));
    const Rigid2d start(truth.x() + 0.03 * n01(rng),
                        truth.y() + 0.03 * n01(rng),
                        truth.theta() + 0.03 * n01(rng));
    const auto csm =
        internal::RealTimeCorrelativeMatch(grid, points, start, {});
    internal::CeresMatchOptions ceres;
    ceres.translation_weight = 1;
    ceres.rotation_weight = 1;
    auto refined = internal::CeresRefine(
        grid, points, csm.grid_T_base, csm.grid_T_base, ceres);
    ASSERT_TRUE(refined.ok()) << refined.status();
    sum_m += (refined->grid_T_base.translation() - truth.translation()).norm();
    sum_rad += std::abs(refined->grid_T_base.theta() - truth.theta());
    start_m += (start.translation() - truth.translation()).norm();
  }
  std::printf("matches: mean %.4f m, %.4f rad from %.4f m\n",
              sum_m / n,
              sum_rad / n,
              start_m / n);
  EXPECT_LT(sum_m / n, 0.012);
  EXPECT_LT(sum_rad / n, 0.006);
}

// Two laps around the room with odometry that drifts (3 % long, 1 degree
// of heading noise a step): local SLAM keeps each lap together, loop
// closure ties the second lap to the first, the result is deterministic
// and the map has the room's walls.
testing::RoomLoop MakeTwoLaps() {
  return testing::MakeRoomLoop(2, kPi, kPi / 180, 10.0);
}

// The defaults, solving every 30 nodes (the loop is 150 nodes long).
GraphSlamOptions RoomGraphOptions() {
  GraphSlamOptions o;
  o.optimize_every_nodes = 30;
  return o;
}

// The shared hook: progress after every scan, a cancel asked before each.
TEST(GraphSlamTest, ReportsEveryScanAndStopsWhenCancelled) {
  const testing::RoomLoop laps = MakeTwoLaps();
  size_t reported = 0;
  RunHooks hooks;
  hooks.progress = [&](double, std::string_view stage) {
    ++reported;
    EXPECT_EQ(stage, "graph");
  };
  hooks.cancelled = [&] { return reported >= 7; };
  auto run = RunGraphSlam(
      laps.scans, laps.odometry, Rigid2d(), RoomGraphOptions(), hooks);
  ASSERT_FALSE(run.ok());
  EXPECT_EQ(run.status().code(), StatusCode::kCancelled);
  EXPECT_NE(run.status().message().find("scan 7"), std::string::npos)
      << run.status();
  EXPECT_EQ(reported, 7u);
}

TEST(GraphSlamTest, ClosesTheRoomLoopDeterministically) {
  const testing::RoomLoop laps = MakeTwoLaps();
  const GraphSlamOptions options = RoomGraphOptions();
  auto run = RunGraphSlam(laps.scans, laps.odometry, Rigid2d(), options);
  ASSERT_TRUE(run.ok()) << run.status();
  std::printf("%s\n", run->summary.ToString().c_str());
  ASSERT_EQ(run->trajectory.size(), laps.scans.size());
  double worst_m = 0, worst_deg = 0, odom_m = 0;
  for (size_t k = 0; k < laps.truth.size(); ++k) {
    const Rigid2d e = laps.truth[k].inverse() * run->trajectory[k].odom_T_base;
    worst_m = std::max(worst_m, e.translation().norm());
    worst_deg = std::max(worst_deg, RadToDeg(std::abs(e.theta())));
    odom_m = std::max(odom_m,
                      (laps.truth[k].inverse() * laps.odometry[k].odom_T_base)
                          .translation()
                          .norm());
  }
  std::printf("two laps: graph within %.3f m, %.2f deg; odometry %.3f m\n",
              worst_m,
              worst_deg,
              odom_m);
  // Measured 0.019 m and 0.51 degrees.
  EXPECT_LT(worst_m, 0.03);
  EXPECT_LT(worst_deg, 1.0);
  EXPECT_GT(odom_m, 0.5);
  EXPECT_GT(run->summary.loop_closures, 10);
  EXPECT_GE(run->summary.submaps, 5);
  int robust = 0;
  for (const PoseGraphEdge& e : run->graph.edges) robust += e.robust ? 1 : 0;
  EXPECT_EQ(robust, run->summary.loop_closures);

  auto again = RunGraphSlam(laps.scans, laps.odometry, Rigid2d(), options);
  ASSERT_TRUE(again.ok());
  for (size_t k = 0; k < laps.scans.size(); ++k) {
    ASSERT_EQ(again->trajectory[k].odom_T_base.translation(),
              run->trajectory[k].odom_T_base.translation());
  }
  EXPECT_EQ(again->map.occupancy, run->map.occupancy);

  // 30 m of wall at 20 cells a metre; the floor free.
  int walls = 0, free = 0;
  for (float p : run->map.occupancy) {
    walls += p >= 0.65f ? 1 : 0;
    free += p >= 0 && p <= 0.3f ? 1 : 0;
  }
  EXPECT_GT(walls, 400);
  EXPECT_GT(free, 12000);
  EXPECT_TRUE(EncodeNav2Map(run->map).ok());

  // Without loop closure the second lap drifts off the first.
  GraphSlamOptions open = options;
  open.loop.sampling_ratio = 0;
  auto local = RunGraphSlam(laps.scans, laps.odometry, Rigid2d(), open);
  ASSERT_TRUE(local.ok());
  EXPECT_EQ(local->summary.loop_closures, 0);
}

TEST(GraphSlamTest, RefusesBadOptionsAndInput) {
  GraphSlamOptions bad;
  bad.local.resolution_m = 0;
  EXPECT_EQ(bad.Validate().context(), "GraphSlamOptions.local.resolution_m");
  bad = GraphSlamOptions();
  bad.loop.min_score = 0.95;
  EXPECT_EQ(bad.Validate().context(), "GraphSlamOptions.loop.min_score");
  bad = GraphSlamOptions();
  bad.local.hit_probability = 1.0;
  EXPECT_EQ(bad.Validate().context(), "GraphSlamOptions.local.hit_probability");
  bad = GraphSlamOptions();
  bad.local.max_iterations = 0;
  EXPECT_EQ(bad.Validate().context(),
            "GraphSlamOptions.local.match_max_iterations");
  bad = GraphSlamOptions();
  bad.local.min_range_m = bad.local.max_range_m;
  EXPECT_EQ(bad.Validate().message(), "must be below max_range_m");
  bad = GraphSlamOptions();
  bad.max_grid_cells = 100;
  EXPECT_EQ(bad.Validate().context(), "GraphSlamOptions.max_grid_cells");
  EXPECT_TRUE(DepthSurveyGraphSlamOptions().Validate().ok());
  const testing::RoomLoop laps = MakeTwoLaps();
  EXPECT_EQ(RunGraphSlam(laps.scans, {}, Rigid2d()).status().code(),
            StatusCode::kInvalidArgument);
  std::vector<Scan2d> twice = {laps.scans[0], laps.scans[0]};
  EXPECT_EQ(RunGraphSlam(twice, laps.odometry, Rigid2d()).status().code(),
            StatusCode::kInvalidArgument);
  std::vector<Scan2d> empty = {laps.scans[0]};
  empty[0].ranges_m.clear();
  EXPECT_EQ(RunGraphSlam(empty, laps.odometry, Rigid2d()).status().code(),
            StatusCode::kInvalidArgument);
  // A runaway odometry is refused, not allocated for.
  std::vector<OdometryPose> runaway = laps.odometry;
  for (size_t k = 10; k < runaway.size(); ++k) {
    runaway[k].odom_T_base = Rigid2d(1e5, 0, 0);
  }
  GraphSlamOptions bounded;
  bounded.max_map_extent_m = 100;
  EXPECT_EQ(
      RunGraphSlam(laps.scans, runaway, Rigid2d(), bounded).status().code(),
      StatusCode::kResourceExhausted);
}

}  // namespace
}  // namespace rfs::slam
