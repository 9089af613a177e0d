// The online stage end to end on the simulated office survey (the
// simulator's default world, 6 minutes at 5 Hz, seed 1): a real bundle is
// written and read back, and both variants run on it from the true start
// pose. Its own ctest executable (label "long"): the simulation dominates
// its time. The cameras are scaled to 320x240 (same field of view) to keep it
// near 30 s; RFS_ONLINE_SIM_WIDTH=640 runs the full 640x480 survey (about 2
// minutes; docs/algorithms.md has both results).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "core/angle.h"
#include "core/testing/test_env.h"
#include "slam/evaluation.h"
#include "slam/online_stage.h"
#include "slam/testing/simulated_survey.h"
#include "slam/wheel_odometry.h"

namespace rfs::slam {
namespace {

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
      .count();
}

struct Score {
  AteResult ate_se2;   // After SE(2) alignment (evaluate_ate.py's way).
  AteResult ate_none;  // As is: both start at the true pose.
  double final_heading_deg = 0;
  double max_heading_deg = 0;
};

Score Evaluate(const OnlineTrajectory& run,
               const std::vector<GroundTruthPose>& truth,
               const std::vector<OdometryPose>& truth_2d) {
  Score score;
  const Trajectory gt = TrajectoryFromGroundTruth(truth);
  const Trajectory est = TrajectoryFromPoses2d(run.Poses());
  AteOptions se2;
  se2.alignment = Alignment::kSe2;
  AteOptions none;
  none.alignment = Alignment::kNone;
  auto a = ComputeAte(est, gt, se2);
  auto b = ComputeAte(est, gt, none);
  EXPECT_TRUE(a.ok() && b.ok());
  if (!a.ok() || !b.ok()) return score;
  score.ate_se2 = std::move(*a);
  score.ate_none = std::move(*b);
  for (const OnlineStep& step : run.steps) {
    const auto t = InterpolatePose(truth_2d, step.t);
    EXPECT_TRUE(t.has_value());
    if (!t) continue;
    const double error = RadToDeg(
        std::abs(NormalizeAngle(step.map_T_base.theta() - t->theta())));
    score.max_heading_deg = std::max(score.max_heading_deg, error);
    score.final_heading_deg = error;
  }
  return score;
}

TEST(OnlineStageOfficeTest, BearingCorrectionBeatsDeadReckoning) {
  sim::SimulationOptions options;  // The office, 360 s, 5 Hz, seed 1.
  constexpr int width = 320;
  options.rgbd.rgb = sim::ScaleCamera(options.rgbd.rgb, width, width * 3 / 4);
  options.rgbd.depth =
      sim::ScaleCamera(options.rgbd.depth, width, width * 3 / 4);

  rfs::testing::TempDir dir;
  auto t0 = std::chrono::steady_clock::now();
  auto sim = testing::SimulateSurvey(options, dir.path());
  ASSERT_TRUE(sim.ok()) << sim.status();
  const double simulate_s = SecondsSince(t0);
  std::vector<OdometryPose> truth;
  for (const GroundTruthPose& p : sim->ground_truth) {
    truth.push_back({p.t, p.reference_T_body.ToRigid2()});
  }
  const auto start = InterpolatePose(truth, sim->survey.frames.front().t);
  ASSERT_TRUE(start.has_value());

  // Defaults throughout; the runner's part: the manifest's turn speed, and
  // the true start pose so that the map frame is the building frame.
  OnlineStageOptions spec;
  spec.odometry.turn_speed_radps = sim->turn_speed_radps;
  spec.initial_map_T_base = *start;
  auto odometry = RunDeadReckoning(sim->survey, spec);
  ASSERT_TRUE(odometry.ok()) << odometry.status();
  t0 = std::chrono::steady_clock::now();
  auto bearing = RunOdometryBearing(sim->survey, sim->Loader(), spec);
  ASSERT_TRUE(bearing.ok()) << bearing.status();
  const double bearing_s = SecondsSince(t0);

  const Score dr = Evaluate(*odometry, sim->ground_truth, truth);
  const Score ob = Evaluate(*bearing, sim->ground_truth, truth);
  std::printf(
      "simulated %s at %dx%d: %lld frames, %.1f m (%.1f s)\n"
      "  %s\n  %s (%.1f s)\n"
      "  odometry:         ATE se2 rmse %.3f m, as is %.3f m; heading "
      "error final %.2f deg, max %.2f deg\n"
      "  odometry+bearing: ATE se2 rmse %.3f m, as is %.3f m; heading "
      "error final %.2f deg, max %.2f deg\n",
      sim->simulation.survey_id.c_str(),
      width,
      width * 3 / 4,
      static_cast<long long>(sim->simulation.frames),
      sim->simulation.distance_m,
      simulate_s,
      odometry->summary.ToString().c_str(),
      bearing->summary.ToString().c_str(),
      bearing_s,
      dr.ate_se2.translation_m.rmse,
      dr.ate_none.translation_m.rmse,
      dr.final_heading_deg,
      dr.max_heading_deg,
      ob.ate_se2.translation_m.rmse,
      ob.ate_none.translation_m.rmse,
      ob.final_heading_deg,
      ob.max_heading_deg);

  // The bounds: ATE at most a third of dead reckoning's, and the
  // final heading within 5 degrees.
  EXPECT_LT(ob.ate_se2.translation_m.rmse, dr.ate_se2.translation_m.rmse / 3);
  EXPECT_LT(ob.ate_none.translation_m.rmse, dr.ate_none.translation_m.rmse / 3);
  EXPECT_LT(ob.final_heading_deg, 5.0);
  // Both correctors had their turn: tinySLAM in the corridors, visual
  // rotation in the hall.
  EXPECT_GT(bearing->summary.tinyslam_steps, 1000);
  EXPECT_GT(bearing->summary.visual_steps, 200);
}

}  // namespace
}  // namespace rfs::slam
