#include "slam/dpslam.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <vector>

#include "core/angle.h"
#include "slam/testing/synthetic_scans.h"

namespace rfs::slam {
namespace {

constexpr double kPi = std::numbers::pi;

using testing::RoomLoop;

// A loop of 150 poses around the 8 x 6 m test room (pillar, diagonal
// corner), the scans a 181-beam, 180 degree laser would take, and odometry
// with 1 degree of heading noise per 12 cm step and 3 % too long a stride:
// after the loop it ends 0.3 m and several degrees off.
RoomLoop MakeRoomLoop(double fov_rad = kPi,
                      double increment_rad = kPi / 180,
                      double max_range_m = 10.0) {
  return testing::MakeRoomLoop(1, fov_rad, increment_rad, max_range_m);
}

// The proposal for this odometry: its heading noise is 1 degree per step
// whatever the motion.
DpSlamOptions RoomOptions() {
  DpSlamOptions options;
  options.particles = 20;
  options.cell_size_m = 0.05;
  options.range_std_m = 0.05;
  options.motion.min_rotation_std_rad = DegToRad(1.2);
  return options;
}

// RoomOptions() with `particles`, adaptive resampling and the improved
// proposal.
DpSlamOptions ScanMatchRoomOptions(int particles) {
  DpSlamOptions options = RoomOptions();
  options.particles = particles;
  options.resampling = DpSlamResampling::kAdaptive;
  options.proposal = DpSlamProposal::kScanMatch;
  return options;
}

double MaxError(const std::vector<OdometryPose>& estimate,
                const std::vector<Rigid2d>& truth,
                double* max_deg = nullptr) {
  double worst = 0, worst_deg = 0;
  for (size_t k = 0; k < truth.size(); ++k) {
    const Rigid2d e = truth[k].inverse() * estimate[k].odom_T_base;
    worst = std::max(worst, e.translation().norm());
    worst_deg = std::max(worst_deg, RadToDeg(std::abs(e.theta())));
  }
  if (max_deg) *max_deg = worst_deg;
  return worst;
}

// With a perfect map of the room, the scan likelihood (the DP-SLAM 2.0
// full traces) peaks at the true pose: 3 cm off costs 4 to 5.5 in log
// likelihood, 1 degree 10.5 to 11.6 (measured), with the release's 0.13 m
// range std.
TEST(DpSlamLikelihoodTest, PeaksAtTheTruth) {
  DpSlamOptions options;
  options.particles = 1;
  options.samples_per_particle = 1;
  options.motion.noise_scale = 0;  // The map is drawn at the true poses.
  auto slam = DpSlam::Create(options, Rigid2d());
  ASSERT_TRUE(slam.ok());
  const RoomLoop loop = MakeRoomLoop();
  for (int k = 0; k < 60; ++k) {
    ASSERT_TRUE(slam->AddScan(loop.scans[k], loop.truth[k]).ok());
  }
  const Rigid2d truth = loop.truth[40];
  const double at_truth = *slam->ScanLogLikelihood(loop.scans[40], truth);
  for (const Rigid2d& offset : {Rigid2d(0.03, 0, 0),
                                Rigid2d(-0.03, 0, 0),
                                Rigid2d(0, 0.03, 0),
                                Rigid2d(0, -0.03, 0)}) {
    EXPECT_LT(*slam->ScanLogLikelihood(loop.scans[40], truth * offset),
              at_truth - 3.0);
  }
  for (double deg : {-1.0, 1.0}) {
    EXPECT_LT(*slam->ScanLogLikelihood(loop.scans[40],
                                       truth * Rigid2d(0, 0, DegToRad(deg))),
              at_truth - 8.0);
  }
}

// DP-SLAM follows the room loop where the odometry drifts away (measured
// with 20 particles: at most 5.5 cm and 0.9 degree off the truth; the
// odometry ends 0.3 m off), the same seed gives the same trajectory and
// map bit for bit, and another seed another run. The ancestry tree stays
// below twice the particle count at every step.
// The shared hook: progress after every scan, a cancel asked before each.
TEST(DpSlamSyntheticTest, ReportsEveryScanAndStopsWhenCancelled) {
  const RoomLoop loop = MakeRoomLoop();
  DpSlamOptions options = RoomOptions();
  options.particles = 5;
  size_t reported = 0;
  double last = 0;
  RunHooks hooks;
  hooks.progress = [&](double f, std::string_view stage) {
    ++reported;
    last = f;
    EXPECT_EQ(stage, "dpslam");
  };
  hooks.cancelled = [&] { return reported >= 10; };
  auto run =
      RunDpSlam(loop.scans, loop.odometry, Rigid2d(), options, {}, hooks);
  ASSERT_FALSE(run.ok());
  EXPECT_EQ(run.status().code(), StatusCode::kCancelled);
  EXPECT_EQ(reported, 10u);
  EXPECT_DOUBLE_EQ(last, 10.0 / static_cast<double>(loop.scans.size()));
}

TEST(DpSlamSyntheticTest, TracksARoomLoopDeterministically) {
  const RoomLoop loop = MakeRoomLoop();
  const DpSlamOptions options = RoomOptions();
  auto run = RunDpSlam(loop.scans, loop.odometry, Rigid2d(), options);
  ASSERT_TRUE(run.ok()) << run.status();
  std::printf("%s\n", run->summary.ToString().c_str());
  ASSERT_EQ(run->trajectory.size(), loop.scans.size());
  double max_deg = 0;
  const double max_m = MaxError(run->trajectory, loop.truth, &max_deg);
  std::vector<OdometryPose> odometry = loop.odometry;
  const double odom_end =
      (loop.truth.back().inverse() * odometry.back().odom_T_base)
          .translation()
          .norm();
  std::printf(
      "room loop: DP-SLAM within %.3f m and %.2f deg of the truth; "
      "odometry ends %.3f m off\n",
      max_m,
      max_deg,
      odom_end);
  EXPECT_LT(max_m, 0.08);
  EXPECT_LT(max_deg, 1.5);
  EXPECT_GT(odom_end, 0.25);
  for (const DpSlamStep& step : run->steps) {
    ASSERT_LT(step.memory.ancestry_nodes, 2 * options.particles);
    ASSERT_LE(step.particles, options.particles);
  }
  EXPECT_EQ(run->summary.integrated, 149);

  auto again = RunDpSlam(loop.scans, loop.odometry, Rigid2d(), options);
  ASSERT_TRUE(again.ok());
  for (size_t k = 0; k < loop.scans.size(); ++k) {
    ASSERT_EQ(again->trajectory[k].odom_T_base.translation(),
              run->trajectory[k].odom_T_base.translation());
    ASSERT_EQ(again->trajectory[k].odom_T_base.theta(),
              run->trajectory[k].odom_T_base.theta());
  }
  EXPECT_EQ(again->map.occupancy, run->map.occupancy);
  DpSlamOptions other = options;
  other.seed = 99;
  auto different = RunDpSlam(loop.scans, loop.odometry, Rigid2d(), other);
  ASSERT_TRUE(different.ok());
  EXPECT_NE(different->map.occupancy, run->map.occupancy);

  // The map: the room's walls occupied, its inside free, in the nav2 files.
  const OccupancyGrid& map = run->map;
  EXPECT_NEAR(map.resolution_m, 0.05, 1e-12);
  int walls = 0, free = 0;
  for (float p : map.occupancy) {
    walls += p >= 0.65f ? 1 : 0;
    free += p >= 0 && p <= 0.196f ? 1 : 0;
  }
  // 30 m of wall at 20 cells per metre, 48 m^2 of floor at 400 per m^2.
  EXPECT_GT(walls, 400);
  EXPECT_GT(free, 15000);
  auto files = EncodeNav2Map(map);
  ASSERT_TRUE(files.ok());
  EXPECT_EQ(files->pgm.size(),
            map.occupancy.size() + files->pgm.find("255\n") + 4);
}

// A narrow depth-camera-like scan (57 degrees, 0.25 degree bins, 5.5 m)
// that sees nothing for a stretch: scans with fewer than min_returns
// returns are not integrated (their odometry accumulates), and the step that
// ends the stretch widens the motion noise by blind_noise_growth per skipped
// scan, up to max_blind_noise_scale; tracking resumes when walls come back.
// The narrow room loop with scans 40 to 59 blind but for beams
// [first_beam, end_beam) (a sliver of wall), run with every 4th beam.
RoomLoop NarrowLoopWithSliver(size_t first_beam, size_t end_beam) {
  RoomLoop loop = MakeRoomLoop(DegToRad(57.0), DegToRad(0.25), 5.5);
  for (int k = 40; k < 60; ++k) {
    std::vector<float>& ranges = loop.scans[k].ranges_m;
    for (size_t b = 0; b < ranges.size(); ++b) {
      if (b < first_beam || b >= end_beam) ranges[b] = 0;
    }
  }
  return loop;
}

TEST(DpSlamSyntheticTest, SparseScansWidenTheMotionNoise) {
  // Scans 40 to 59 see only a sliver of wall (4 used beams: a dark or
  // distant surface), too little to place the robot even on known walls
  // (sparse_min_returns_on_map 6).
  const RoomLoop loop = NarrowLoopWithSliver(100, 116);
  DpSlamOptions options = RoomOptions();
  options.beam_stride = 4;
  auto run = RunDpSlam(loop.scans, loop.odometry, Rigid2d(), options);
  ASSERT_TRUE(run.ok()) << run.status();
  EXPECT_EQ(run->summary.skipped_sparse, 20);
  for (int k = 40; k < 60; ++k) {
    EXPECT_EQ(run->steps[k].kind, DpSlamStepKind::kSkippedSparse) << k;
  }
  EXPECT_EQ(run->steps[60].kind, DpSlamStepKind::kIntegrated);
  // The walls after the stretch are the room's, already mapped: widened.
  EXPECT_EQ(run->steps[60].blind_scans, 20);
  EXPECT_GE(run->steps[60].overlap_returns, options.min_overlap_returns);
  EXPECT_EQ(run->steps[61].overlap_returns, -1);
  EXPECT_DOUBLE_EQ(run->steps[60].floor_scale, std::sqrt(21.0));
  EXPECT_DOUBLE_EQ(run->steps[60].noise_scale,
                   1.0 + options.blind_noise_growth * 20);
  EXPECT_DOUBLE_EQ(run->steps[61].floor_scale, 1.0);
  EXPECT_DOUBLE_EQ(run->steps[61].noise_scale, 1.0);
  double max_deg = 0;
  const double max_m = MaxError(run->trajectory, loop.truth, &max_deg);
  const Rigid2d end =
      loop.truth.back().inverse() * run->trajectory.back().odom_T_base;
  std::printf(
      "narrow scans with a blind stretch: max %.3f m %.2f deg, end "
      "%.3f m %.2f deg\n",
      max_m,
      max_deg,
      end.translation().norm(),
      RadToDeg(std::abs(end.theta())));
  // Tracking resumes: the widened samples cost position along the blind
  // stretch (measured: max 0.534 m, end 0.531 m), never the heading.
  EXPECT_LT(max_m, 0.6);
  EXPECT_LT(max_deg, 3.0);
  EXPECT_LT(RadToDeg(std::abs(end.theta())), 1.0);
}

// A sliver of 8 returns on walls the map already holds is integrated, not
// skipped: it measures the pose.
TEST(DpSlamSyntheticTest, SparseScansOnKnownWallsAreIntegrated) {
  const RoomLoop loop = NarrowLoopWithSliver(100, 132);
  DpSlamOptions options = RoomOptions();
  options.beam_stride = 4;
  auto run = RunDpSlam(loop.scans, loop.odometry, Rigid2d(), options);
  ASSERT_TRUE(run.ok()) << run.status();
  EXPECT_EQ(run->summary.skipped_sparse, 0);
  int integrated = 0;
  for (int k = 40; k < 60; ++k) {
    EXPECT_EQ(run->steps[k].returns, 8) << k;
    integrated += run->steps[k].kind == DpSlamStepKind::kIntegrated ? 1 : 0;
  }
  EXPECT_GT(integrated, 10);
  double max_deg = 0;
  const double max_m = MaxError(run->trajectory, loop.truth, &max_deg);
  EXPECT_LT(max_m, 0.15);
  EXPECT_LT(max_deg, 3.0);
  // Not trusted when the option asks for more returns on the map.
  options.sparse_min_returns_on_map = 9;
  auto strict = RunDpSlam(loop.scans, loop.odometry, Rigid2d(), options);
  ASSERT_TRUE(strict.ok());
  EXPECT_EQ(strict->summary.skipped_sparse, 20);
}

// Adaptive resampling (N_eff below half the particles): between
// resamplings every particle carries its weight and draws one sample, so
// some steps do not resample; the tree still shares (fewer than 2P nodes)
// and the room loop is tracked; the same seed gives the same run. With the
// improved proposal, whose weights vary less between particles than the
// noise-free scans' likelihood of motion-model samples (with the odometry
// proposal N_eff stays near 4 of 100 and every step resamples).
TEST(DpSlamSyntheticTest, AdaptiveResamplingCarriesWeights) {
  const RoomLoop loop = MakeRoomLoop();
  DpSlamOptions options = ScanMatchRoomOptions(20);
  auto run = RunDpSlam(loop.scans, loop.odometry, Rigid2d(), options);
  ASSERT_TRUE(run.ok()) << run.status();
  std::printf("%s\n", run->summary.ToString().c_str());
  double max_deg = 0;
  const double max_m = MaxError(run->trajectory, loop.truth, &max_deg);
  std::printf("adaptive: within %.3f m and %.2f deg\n", max_m, max_deg);
  // Measured 0.051 m, 0.43 degrees; 95 resamplings in 149 steps.
  EXPECT_LT(max_m, 0.08);
  EXPECT_LT(max_deg, 1.0);
  int quiet = 0;
  for (const DpSlamStep& step : run->steps) {
    if (step.kind != DpSlamStepKind::kIntegrated) continue;
    ASSERT_EQ(step.samples, options.particles);
    ASSERT_LT(step.memory.ancestry_nodes, 2 * options.particles);
    if (!step.resampled) {
      ++quiet;
      // Without resampling every sample carries on.
      EXPECT_EQ(step.particles, step.survivors);
      EXPECT_GE(step.effective_particles, 0.5 * options.particles);
    } else {
      EXPECT_LT(step.effective_particles, 0.5 * options.particles);
    }
  }
  EXPECT_GT(quiet, 0);
  EXPECT_EQ(run->summary.resamplings, 149 - quiet);
  auto again = RunDpSlam(loop.scans, loop.odometry, Rigid2d(), options);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->map.occupancy, run->map.occupancy);
}

// Tempered weights (likelihood_exponent below 1, as GMapping's
// obsSigmaGain): the weights stay more even, so adaptive resampling resamples
// far less often, the tree keeps more lineages (still fewer than 2P nodes)
// and the room loop is still tracked.
TEST(DpSlamSyntheticTest, TemperedWeightsResampleLess) {
  const RoomLoop loop = MakeRoomLoop();
  DpSlamOptions options = ScanMatchRoomOptions(20);
  auto plain = RunDpSlam(loop.scans, loop.odometry, Rigid2d(), options);
  ASSERT_TRUE(plain.ok()) << plain.status();
  options.likelihood_exponent = 0.1;
  auto run = RunDpSlam(loop.scans, loop.odometry, Rigid2d(), options);
  ASSERT_TRUE(run.ok()) << run.status();
  std::printf("%s\n", run->summary.ToString().c_str());
  double max_deg = 0;
  const double max_m = MaxError(run->trajectory, loop.truth, &max_deg);
  std::printf("tempered: within %.3f m and %.2f deg, %d resamplings (%d)\n",
              max_m,
              max_deg,
              run->summary.resamplings,
              plain->summary.resamplings);
  EXPECT_LT(max_m, 0.08);
  EXPECT_LT(max_deg, 1.0);
  EXPECT_LT(3 * run->summary.resamplings, plain->summary.resamplings);
  EXPECT_GT(run->summary.mean_effective_particles,
            plain->summary.mean_effective_particles);
  for (const DpSlamStep& step : run->steps) {
    ASSERT_LT(step.memory.ancestry_nodes, 2 * options.particles);
  }
}

// The improved proposal (Grisetti et al. 2007) tracks the room loop with
// 5 particles, where DP-SLAM's odometry proposal with as few samples loses
// it: each particle's sample is drawn around its scan match.
TEST(DpSlamSyntheticTest, ScanMatchProposalNeedsFewParticles) {
  const RoomLoop loop = MakeRoomLoop();
  DpSlamOptions options = ScanMatchRoomOptions(5);
  auto run = RunDpSlam(loop.scans, loop.odometry, Rigid2d(), options);
  ASSERT_TRUE(run.ok()) << run.status();
  std::printf("%s\n", run->summary.ToString().c_str());
  double max_deg = 0;
  const double max_m = MaxError(run->trajectory, loop.truth, &max_deg);
  options.proposal = DpSlamProposal::kOdometry;
  auto plain = RunDpSlam(loop.scans, loop.odometry, Rigid2d(), options);
  ASSERT_TRUE(plain.ok());
  double plain_deg = 0;
  const double plain_m = MaxError(plain->trajectory, loop.truth, &plain_deg);
  std::printf(
      "scan-match proposal: within %.3f m and %.2f deg; odometry proposal "
      "%.3f m, %.2f deg\n",
      max_m,
      max_deg,
      plain_m,
      plain_deg);
  // Measured 0.049 m, 0.62 degrees; the odometry proposal 0.180 m, 4.2.
  EXPECT_LT(max_m, 0.07);
  EXPECT_LT(max_deg, 1.0);
  EXPECT_GT(plain_m, 2 * max_m);
  EXPECT_LT(run->summary.match_failure_share, 0.05);
}

TEST(DpSlamTest, RefusesBadOptionsAndInput) {
  DpSlamOptions bad;
  bad.particles = 0;
  EXPECT_EQ(DpSlam::Create(bad, Rigid2d()).status().context(),
            "DpSlamOptions.particles");
  bad = DpSlamOptions();
  bad.min_beam_likelihood = 1.5;
  EXPECT_EQ(DpSlam::Create(bad, Rigid2d()).status().context(),
            "DpSlamOptions.min_beam_likelihood");
  bad = DpSlamOptions();
  bad.sparse_min_returns_on_map = -1;
  EXPECT_EQ(DpSlam::Create(bad, Rigid2d()).status().context(),
            "DpSlamOptions.sparse_min_returns_on_map");
  bad = DpSlamOptions();
  bad.blind_overlap_radius_m = -0.1;
  EXPECT_EQ(DpSlam::Create(bad, Rigid2d()).status().context(),
            "DpSlamOptions.blind_overlap_radius_m");
  bad = DpSlamOptions();
  bad.resample_threshold = 0;
  EXPECT_EQ(DpSlam::Create(bad, Rigid2d()).status().context(),
            "DpSlamOptions.resample_threshold");
  bad = DpSlamOptions();
  bad.scan_match.kernel_xy_m = 0;
  EXPECT_EQ(DpSlam::Create(bad, Rigid2d()).status().context(),
            "DpSlamScanMatchOptions.kernel_xy_m");
  bad = DpSlamOptions();
  bad.motion.alpha3_m_per_m = -1;
  EXPECT_EQ(DpSlam::Create(bad, Rigid2d()).status().context(),
            "DpSlamMotionOptions.alpha3_m_per_m");
  bad = DpSlamOptions();
  bad.motion.d.min_std = std::nan("");
  EXPECT_EQ(DpSlam::Create(bad, Rigid2d()).status().context(),
            "DpSlamMotionOptions.d");
  EXPECT_EQ(DpSlam::Create(DpSlamOptions(), Rigid2d(std::nan(""), 0, 0))
                .status()
                .code(),
            StatusCode::kInvalidArgument);

  auto slam = DpSlam::Create(RoomOptions(), Rigid2d());
  ASSERT_TRUE(slam.ok());
  EXPECT_EQ(slam->BestMap().status().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(slam->AddScan(Scan2d(), Rigid2d()).status().code(),
            StatusCode::kInvalidArgument);
  const RoomLoop loop = MakeRoomLoop();
  Scan2d scan = loop.scans[0];
  scan.angle_increment_rad = 0;
  EXPECT_FALSE(slam->AddScan(scan, Rigid2d()).ok());
  ASSERT_TRUE(slam->AddScan(loop.scans[0], Rigid2d()).ok());
  EXPECT_FALSE(slam->AddScan(loop.scans[0], Rigid2d()).ok());  // Same time.
  EXPECT_FALSE(slam->AddScan(loop.scans[1], Rigid2d(0, std::nan(""), 0)).ok());
  // A runaway odometry pose is refused, not allocated for.
  DpSlamOptions small = RoomOptions();
  small.max_map_extent_m = 50;
  auto bounded = DpSlam::Create(small, Rigid2d());
  ASSERT_TRUE(bounded.ok());
  ASSERT_TRUE(bounded->AddScan(loop.scans[0], Rigid2d()).ok());
  EXPECT_EQ(bounded->AddScan(loop.scans[1], Rigid2d(1e4, 0, 0)).status().code(),
            StatusCode::kResourceExhausted);
  // No odometry at any scan time.
  EXPECT_EQ(RunDpSlam(loop.scans, {}, Rigid2d(), RoomOptions()).status().code(),
            StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace rfs::slam
