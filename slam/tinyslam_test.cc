#include "slam/tinyslam.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "core/angle.h"
#include "core/testing/test_env.h"
#include "slam/evaluation.h"
#include "slam/occupancy.h"
#include "slam/testing/datasets.h"
#include "slam/testing/synthetic_scans.h"
#include "slam/wheel_odometry.h"

namespace rfs::slam {
namespace {

constexpr double kPi = std::numbers::pi;

Scan2d RoomScan(const Rigid2d& world_T_laser) {
  return testing::RayCast(
      testing::TestRoom(), world_T_laser, -kPi, kPi / 180, 360, 10.0);
}

// One obstacle 1 m ahead, drawn 60 times (the map converges to the profile:
// (1 - 50/256)^60 < 1e-5). At 1 cm cells the hole is 60 cells wide: the
// value falls linearly from free 30 cells before the obstacle to 0 at it and
// rises back to free 30 cells behind it; cells beyond stay unknown.
TEST(HoleMapTest, DrawsTheHoleProfile) {
  const TinySlamOptions options;  // Quality 50, hole 0.6 m.
  HoleMap map(512, 0.01, Eigen::Vector2d(2.56, 2.56));
  TinySlamScan scan;
  scan.points.push_back({1.0, 0.0, true});
  scan.obstacles = 1;
  for (int k = 0; k < 60; ++k) {
    UpdateHoleMap(
        map, scan, Rigid2d(), options.map_quality, options.hole_width_m);
  }
  const Eigen::Vector2i o = map.CellOf(Eigen::Vector2d(1.0, 0.0));
  EXPECT_EQ(o, Eigen::Vector2i(356, 256));
  auto at = [&](int dx) { return static_cast<int>(map.at(o.x() + dx, o.y())); };
  EXPECT_LT(at(0), 1500);
  EXPECT_NEAR(at(-15), kHoleMapFree / 2, 2500);
  EXPECT_NEAR(at(+15), kHoleMapFree / 2, 2500);
  EXPECT_GT(at(-40), kHoleMapFree - 1500);
  EXPECT_GT(at(-99), kHoleMapFree - 1500);               // Next to the laser.
  EXPECT_EQ(at(+35), kHoleMapUnknown);                   // Behind the hole.
  EXPECT_EQ(map.at(o.x(), o.y() + 3), kHoleMapUnknown);  // Off the ray.
  // A free ray clears without a hole, at a quarter of the weight.
  HoleMap free_map(512, 0.01, Eigen::Vector2d(2.56, 2.56));
  TinySlamScan free_scan;
  free_scan.points.push_back({1.0, 0.0, false});
  UpdateHoleMap(free_map, free_scan, Rigid2d(), 50, 0.6);
  const int once = free_map.at(o.x(), o.y());
  EXPECT_EQ(once, (kHoleMapUnknown * (256 - 12) + kHoleMapFree * 12) >> 8);
}

// The test room's map drawn from 16 exact poses along a diagonal, 2048 cells
// of options.cell_size_m a side, centred on the room.
HoleMap RoomMap(const TinySlamOptions& options) {
  const double half_m = 1024 * options.cell_size_m;
  HoleMap map(2048, options.cell_size_m, Eigen::Vector2d(half_m, half_m));
  for (int k = 0; k < 16; ++k) {
    const Rigid2d pose(-3.0 + 0.4 * k, -2.0 + 0.05 * k, 0.2 * k);
    UpdateHoleMap(map,
                  BuildTinySlamScan(RoomScan(pose), options, 3),
                  pose,
                  options.map_quality,
                  options.hole_width_m);
  }
  return map;
}

// A map drawn from exact poses in the test room: the score is lowest at the
// true pose, and the Monte-Carlo search recovers it from a start 10 cm and 4
// degrees off, to within a centimetre and a quarter degree (measured: under
// 5 mm and 0.1 degree).
TEST(MonteCarloSearchTest, RecoversThePoseInAKnownMap) {
  TinySlamOptions options;
  const HoleMap map = RoomMap(options);
  const Rigid2d truth(0.3, -1.2, 0.7);
  const TinySlamScan scan = BuildTinySlamScan(RoomScan(truth), options, 1);
  EXPECT_GT(scan.obstacles, 300);
  const int64_t at_truth = ScanToMapDistance(map, scan, truth);
  EXPECT_LT(at_truth,
            ScanToMapDistance(map, scan, truth * Rigid2d(0.05, 0, 0)));
  EXPECT_LT(at_truth,
            ScanToMapDistance(map, scan, truth * Rigid2d(0, 0, 0.03)));
  const Rigid2d start = truth * Rigid2d(0.08, -0.06, DegToRad(4.0));
  const MonteCarloResult found =
      MonteCarloSearch(map, scan, start, options.search, 1);
  EXPECT_LT((found.map_T_laser.translation() - truth.translation()).norm(),
            0.01);
  EXPECT_LT(std::abs(NormalizeAngle(found.map_T_laser.theta() - truth.theta())),
            DegToRad(0.25));
  EXPECT_LT(found.distance, found.start_distance);
  EXPECT_GE(found.evaluations, options.search.stop_count);
  EXPECT_GT(found.sigma_halvings, 0);
}

// When the start is already near the minimum, the original search seldom
// beats it, ends at full sigma and returns the start moved by a lucky draw:
// it follows the prediction. With the interpolated score, the refinement
// and the quadratic fit, starts a few tenths of a degree to either side end
// at the same pose, near the truth. Measured: the original's results keep
// 0.16 and -0.26 degrees of the +-0.3 degree offsets; the refined ones are
// 0.006 degrees apart and within 0.01 degrees of the truth.
TEST(MonteCarloSearchTest, RefinedSearchDoesNotFollowTheStart) {
  TinySlamOptions options;
  options.cell_size_m = 0.02;
  const HoleMap map = RoomMap(options);
  const Rigid2d truth(0.31, -1.17, 0.7);
  const TinySlamScan scan = BuildTinySlamScan(RoomScan(truth), options, 1);
  MonteCarloSearchOptions refined = options.search;
  refined.interpolate_map = true;
  refined.refine_levels = 5;
  refined.fit_iterations = 3;
  ASSERT_TRUE(refined.Validate().ok());
  auto heading_error = [&](const MonteCarloSearchOptions& search,
                           double offset_deg) {
    const Rigid2d start = truth * Rigid2d(0.005, 0, DegToRad(offset_deg));
    const MonteCarloResult r = MonteCarloSearch(map, scan, start, search, 3);
    return RadToDeg(NormalizeAngle(r.map_T_laser.theta() - truth.theta()));
  };
  const double original_plus = heading_error(options.search, 0.3);
  const double original_minus = heading_error(options.search, -0.3);
  const double refined_plus = heading_error(refined, 0.3);
  const double refined_minus = heading_error(refined, -0.3);
  std::printf("from +-0.3 deg: original %.3f / %.3f deg, refined %.3f / %.3f\n",
              original_plus,
              original_minus,
              refined_plus,
              refined_minus);
  EXPECT_GT(original_plus - original_minus, 0.2);
  EXPECT_LT(std::abs(refined_plus - refined_minus), 0.05);
  EXPECT_LT(std::abs(refined_plus), 0.05);
  EXPECT_LT(std::abs(refined_minus), 0.05);
  refined.fit_iterations = 17;
  EXPECT_FALSE(refined.Validate().ok());
}

// A noisy-odometry loop around the test room (scans from the true poses,
// odometry 3 % long with 0.5 degree of heading noise per 12 cm step): tinySLAM
// follows the truth where the odometry drifts away, and the same seed gives
// the same trajectory bit for bit.
TEST(TinySlamTest, TracksASyntheticLoopDeterministically) {
  std::vector<Scan2d> scans;
  std::vector<OdometryPose> odometry;
  std::vector<Rigid2d> truth;
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0.0, DegToRad(0.5));
  Rigid2d odom;
  for (int k = 0; k < 150; ++k) {
    const double a = 2 * kPi * k / 150.0;
    const Rigid2d pose(2.6 * std::cos(a) - 2.6, 1.9 * std::sin(a), a + kPi / 2);
    if (k > 0) {
      const Rigid2d step = truth.back().inverse() * pose;
      odom =
          odom *
          Rigid2d(1.03 * step.x(), 1.03 * step.y(), step.theta() + noise(rng));
    }
    truth.push_back(pose);
    Scan2d scan = RoomScan(Rigid2d(2.6, 0, 0) * pose);
    scan.t = Time::FromSeconds(0.1 * k);
    scans.push_back(scan);
    odometry.push_back({scan.t, odom});
  }
  // The run's map frame starts at the first pose: compare in that frame.
  auto truth_in_map = [&](size_t k) { return truth[0].inverse() * truth[k]; };
  TinySlamOptions options;
  auto run = RunTinySlam(scans, odometry, Rigid2d(), options);
  ASSERT_TRUE(run.ok()) << run.status();
  ASSERT_EQ(run->trajectory.size(), scans.size());
  double slam_max = 0, odom_end = 0;
  for (size_t k = 0; k < scans.size(); ++k) {
    slam_max = std::max(slam_max,
                        (run->trajectory[k].odom_T_base.translation() -
                         truth_in_map(k).translation())
                            .norm());
  }
  odom_end = (odometry.back().odom_T_base.translation() -
              truth_in_map(scans.size() - 1).translation())
                 .norm();
  EXPECT_LT(slam_max, 0.05) << run->Summary();  // Measured 0.036 m.
  EXPECT_GT(odom_end, 0.3);
  auto again = RunTinySlam(scans, odometry, Rigid2d(), options);
  ASSERT_TRUE(again.ok());
  for (size_t k = 0; k < scans.size(); ++k) {
    ASSERT_EQ(again->trajectory[k].odom_T_base.translation(),
              run->trajectory[k].odom_T_base.translation());
    ASSERT_EQ(again->trajectory[k].odom_T_base.theta(),
              run->trajectory[k].odom_T_base.theta());
  }
  EXPECT_EQ(again->map.cells(), run->map.cells());
  options.seed = 1234;
  auto other = RunTinySlam(scans, odometry, Rigid2d(), options);
  ASSERT_TRUE(other.ok());
  EXPECT_NE(other->map.cells(), run->map.cells());

  // The map as a PNG: cropped to the observed cells, black walls, white
  // free space.
  HoleMapImageOptions image_options;
  for (const OdometryPose& p : run->trajectory) {
    image_options.map_T_base_trajectory.push_back(p.odom_T_base);
  }
  auto png = EncodeHoleMapPng(run->map, image_options);
  ASSERT_TRUE(png.ok()) << png.status();
  const cv::Mat image = cv::imdecode(*png, cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image.type(), CV_8UC1);
  EXPECT_LT(image.cols, 2048);
  // The map frame starts at the first pose (heading +y): the room's 6 m
  // side runs along the image's x, 600 px at 1 cm, plus margins.
  EXPECT_GT(image.cols, 600);
  double lo = 0, hi = 0;
  cv::minMaxLoc(image, &lo, &hi);
  EXPECT_EQ(lo, 0);
  EXPECT_GE(hi, 250);
}

TEST(TinySlamTest, RefusesBadOptionsAndScans) {
  TinySlamOptions bad;
  bad.map_quality = 0;
  EXPECT_EQ(TinySlam::Create(bad, Rigid2d()).status().code(),
            StatusCode::kInvalidArgument);
  bad = TinySlamOptions();
  bad.search.stop_count = 0;
  EXPECT_EQ(TinySlam::Create(bad, Rigid2d()).status().context(),
            "MonteCarloSearchOptions.stop_count");
  EXPECT_TRUE(LoopClosingSearchOptions().Validate().ok());
  auto slam = TinySlam::Create(TinySlamOptions(), Rigid2d());
  ASSERT_TRUE(slam.ok());
  EXPECT_EQ(slam->AddScan(Scan2d(), Rigid2d()).status().code(),
            StatusCode::kInvalidArgument);
  Scan2d scan = RoomScan(Rigid2d());
  scan.t = Time::FromSeconds(1);
  ASSERT_TRUE(slam->AddScan(scan, Rigid2d()).ok());
  EXPECT_FALSE(slam->AddScan(scan, Rigid2d()).ok());  // Same time again.
}

// The Mines logs (tinySLAM's own test data): the Hokuyo URG-04LX sweeps its
// 240 degrees in 67 ms (100 ms per revolution), and the test program masks 70
// beams at either end.
TinySlamOptions MinesOptions() {
  TinySlamOptions options;
  options.margin_beams = 70;
  options.sweep_time_s_per_rad = 0.1 / (2 * kPi);
  return options;
}

struct MinesRun {
  testing::LaserLog log;
  std::vector<Rigid2d> slam_poses;
  std::vector<Rigid2d> odometry_poses;  // At the scan times.
  double loop_slam_m = 0, loop_slam_deg = 0;
  double loop_odometry_m = 0, loop_odometry_deg = 0;
  OccupancyStats slam_occupancy, odometry_occupancy;
};

// Runs tinySLAM over a log, keeps the map after scan 50 (test_loop_closing.c
// copies loop_map there) and, as that program does at the loop's end,
// relocalises scan `loop_scan` in that early map with the loop-closing search
// (sigma 0.6 m and 20 degrees, stop 100000), from the pose the run reached.
// The relocalised pose is the reference for the loop: the deviation of the
// run's pose from it is how far the run drifted over the loop; the odometry's
// deviation is measured against the same reference (both start at the
// identity in the same frame).
void RunMines(const std::string& file, size_t loop_scan, MinesRun& out) {
  const auto dir = rfs::testing::FindDataset("laser2d-tinyslam-mines");
  ASSERT_FALSE(dir.empty());
  rfs::testing::TempDir tmp;
  auto log = testing::LoadTinySlamLog(dir / file, tmp.path());
  ASSERT_TRUE(log.ok()) << log.status();
  out.log = std::move(*log);
  auto odometry =
      DeadReckonDifferentialDrive(out.log.wheel_encoders, out.log.wheels);
  ASSERT_TRUE(odometry.ok()) << odometry.status();
  const TinySlamOptions options = MinesOptions();
  auto slam = TinySlam::Create(options, out.log.base_T_laser);
  ASSERT_TRUE(slam.ok());
  std::optional<HoleMap> early;
  std::optional<Rigid2d> previous;
  for (size_t i = 0; i < out.log.scans.size(); ++i) {
    const auto odom = InterpolatePose(*odometry, out.log.scans[i].t);
    ASSERT_TRUE(odom.has_value()) << i;
    const Rigid2d increment =
        previous ? previous->inverse() * *odom : Rigid2d();
    previous = odom;
    out.odometry_poses.push_back(*odom);
    auto step = slam->AddScan(out.log.scans[i], increment);
    ASSERT_TRUE(step.ok()) << step.status();
    out.slam_poses.push_back(step->map_T_base);
    if (i == 50) early = slam->map();
  }
  ASSERT_TRUE(early.has_value());
  const RelocalizeResult reference = RelocalizeScan(*early,
                                                    out.log.scans[loop_scan],
                                                    out.log.base_T_laser,
                                                    out.slam_poses[loop_scan],
                                                    options,
                                                    LoopClosingSearchOptions());
  const Rigid2d slam_error =
      out.slam_poses[loop_scan].inverse() * reference.map_T_base;
  const Rigid2d odom_error =
      out.odometry_poses[loop_scan].inverse() * reference.map_T_base;
  out.loop_slam_m = slam_error.translation().norm();
  out.loop_slam_deg = RadToDeg(std::abs(slam_error.theta()));
  out.loop_odometry_m = odom_error.translation().norm();
  out.loop_odometry_deg = RadToDeg(std::abs(odom_error.theta()));
  auto slam_occupancy = ComputeOccupancyStats(
      out.log.scans, out.slam_poses, out.log.base_T_laser);
  auto odometry_occupancy = ComputeOccupancyStats(
      out.log.scans, out.odometry_poses, out.log.base_T_laser);
  ASSERT_TRUE(slam_occupancy.ok() && odometry_occupancy.ok());
  out.slam_occupancy = *slam_occupancy;
  out.odometry_occupancy = *odometry_occupancy;
  std::printf(
      "%s: loop at scan %zu: tinySLAM %.3f m %.2f deg, odometry %.3f m "
      "%.2f deg from the relocalised pose\n  tinySLAM  %s\n  odometry  %s\n",
      file.c_str(),
      loop_scan,
      out.loop_slam_m,
      out.loop_slam_deg,
      out.loop_odometry_m,
      out.loop_odometry_deg,
      out.slam_occupancy.Summary().c_str(),
      out.odometry_occupancy.Summary().c_str());
}

// exp1, the README's "test_SDL exp1 350": the robot is back at its start at
// scan 350. Over 13 seeds of the search (the default 0xdead and 1..12) the
// run's deviation there was 0.04 to 0.51 m (median 0.15 m) and 0.4 to 6.3
// degrees; with the default seed 0.34 m and 1.6 degrees. Tolerance: 0.6 m and
// 8 degrees. The wheel odometry happens to be as good at this scan (0.17 to
// 0.27 m, 2.4 to 4.6 degrees: its 17 degree jump between scans 15 and 20,
// which the scans do not show, is undone by later errors), but its map is
// not: tinySLAM's occupancy grid has 35 to 38 % fewer ambiguous cells
// (0.051 to 0.055 of the observed cells against 0.082) and more clearly free
// ones.
TEST(TinySlamMinesTest, Exp1LoopClosesAndMapIsCrisp) {
  RFS_REQUIRE_DATASET(dir, "laser2d-tinyslam-mines");
  MinesRun run;
  RunMines("exp1.dat.gz", 350, run);
  if (HasFatalFailure()) return;
  EXPECT_EQ(run.log.scans.size(), 756u);
  EXPECT_LT(run.loop_slam_m, 0.6);
  EXPECT_LT(run.loop_slam_deg, 8.0);
  EXPECT_LT(run.slam_occupancy.ambiguous_fraction(),
            0.75 * run.odometry_occupancy.ambiguous_fraction());
  EXPECT_LT(run.slam_occupancy.ambiguous_cells,
            0.75 * run.odometry_occupancy.ambiguous_cells);
  EXPECT_GT(run.slam_occupancy.free_fraction(),
            run.odometry_occupancy.free_fraction());
}

// exp2 passes its start again around scan 350 (tinySLAM's trajectory comes
// within 0.1 m of it at scan 359). Over the 13 seeds the run's deviation at
// scan 350 was 0.13 to 0.81 m (median 0.29 m) and 1.9 to 11.6 degrees; the
// default seed is the worst of them (0.81 m, 11.6 degrees). The odometry's is
// 1.37 m and 26.8 degrees. Tolerances: 0.9 m and 13 degrees, and at most 0.75
// (translation) and 0.5 (heading) of the odometry's.
TEST(TinySlamMinesTest, Exp2LoopClosesAndMapIsCrisp) {
  RFS_REQUIRE_DATASET(dir, "laser2d-tinyslam-mines");
  MinesRun run;
  RunMines("exp2.dat.gz", 350, run);
  if (HasFatalFailure()) return;
  EXPECT_EQ(run.log.scans.size(), 641u);
  EXPECT_LT(run.loop_slam_m, 0.9);
  EXPECT_LT(run.loop_slam_deg, 13.0);
  EXPECT_LT(run.loop_slam_m, 0.75 * run.loop_odometry_m);
  EXPECT_LT(run.loop_slam_deg, 0.5 * run.loop_odometry_deg);
  EXPECT_LT(run.slam_occupancy.ambiguous_fraction(),
            0.75 * run.odometry_occupancy.ambiguous_fraction());
  EXPECT_GT(run.slam_occupancy.free_fraction(),
            run.odometry_occupancy.free_fraction());
}

// The Intel lab with odometry made from the GMapping-corrected reference
// poses plus the importer's documented noise (seed 7): 910 scans, 0.55 m
// apart on average, 496 m of path. The map needs 5 cm cells to hold the 30 m
// building in 2048 cells, and the search runs with the interpolated score,
// the refinement and the quadratic fit (MonteCarloSearchOptions), which at
// 5 cm cells bring the 1 m error's median from 0.036 m to 0.032 m. Measured
// with the default seed (docs/algorithms.md has seeds 1-5): 1 m relative
// translational error median 0.032 m (odometry 0.066: 2.07 times smaller),
// mean 0.046 (0.070), rmse 0.071 (0.077); rotational error rmse 1.12 degrees
// (2.42); ATE after SE(2) alignment 0.72 m (5.74). Over seeds 1-5 the median
// ratio is 1.91-2.07 (the original search: 1.70-1.82): tinySLAM's median
// sits at the reference's own accuracy (GMapping's error on this log is
// about 3 cm, Kuemmerle et al. 2009), which bounds any ratio near 2.
TEST(TinySlamCarmenTest, BeatsPerturbedOdometryOnTheIntelLab) {
  RFS_REQUIRE_DATASET(dir, "laser2d-carmen-corrected");
  rfs::testing::TempDir tmp;
  auto log =
      testing::LoadCarmenLog(dir / "intel-corrected.log.gz", tmp.path(), 7);
  ASSERT_TRUE(log.ok()) << log.status();
  ASSERT_EQ(log->scans.size(), 910u);
  TinySlamOptions options;
  options.cell_size_m = 0.05;
  options.origin_fraction_x = 0.5;
  options.origin_fraction_y = 0.5;
  options.search.interpolate_map = true;
  options.search.refine_levels = 5;
  options.search.fit_iterations = 3;
  auto run =
      RunTinySlam(log->scans, log->odometry_poses, log->base_T_laser, options);
  ASSERT_TRUE(run.ok()) << run.status();
  const Trajectory gt = TrajectoryFromGroundTruth(log->ground_truth);
  RpeOptions rpe_options;
  rpe_options.delta = 1.0;
  rpe_options.unit = DeltaUnit::kMeters;
  auto slam_rpe =
      ComputeRpe(TrajectoryFromPoses2d(run->trajectory), gt, rpe_options);
  auto odom_rpe =
      ComputeRpe(TrajectoryFromPoses2d(log->odometry_poses), gt, rpe_options);
  ASSERT_TRUE(slam_rpe.ok() && odom_rpe.ok());
  AteOptions ate_options;
  ate_options.alignment = Alignment::kSe2;
  auto slam_ate =
      ComputeAte(TrajectoryFromPoses2d(run->trajectory), gt, ate_options);
  auto odom_ate =
      ComputeAte(TrajectoryFromPoses2d(log->odometry_poses), gt, ate_options);
  ASSERT_TRUE(slam_ate.ok() && odom_ate.ok());
  std::printf(
      "Intel: %s\n  tinySLAM %s\n  odometry %s\n  tinySLAM %s\n  "
      "odometry %s\n",
      run->Summary().c_str(),
      slam_rpe->Summary(rpe_options).c_str(),
      odom_rpe->Summary(rpe_options).c_str(),
      slam_ate->Summary().c_str(),
      odom_ate->Summary().c_str());
  EXPECT_LT(slam_rpe->translation_m.median,
            0.5 * odom_rpe->translation_m.median);
  EXPECT_LT(slam_rpe->translation_m.mean, 0.7 * odom_rpe->translation_m.mean);
  EXPECT_LT(slam_rpe->rotation_rad.rmse, 0.5 * odom_rpe->rotation_rad.rmse);
  EXPECT_LT(slam_ate->translation_m.rmse, 0.2 * odom_ate->translation_m.rmse);
}

}  // namespace
}  // namespace rfs::slam
