// DP-SLAM on a simulated office survey: the paper's use, horizon scans from
// the Kinect-like depth camera (narrow field of view, 0.5-5.5 m, stretches
// facing open space) with the online stage's odometry+bearing as motion
// input, against the simulator's ground truth.
#include <gtest/gtest.h>

#include <cstdio>
#include <ctime>

#include "core/testing/test_env.h"
#include "slam/dpslam.h"
#include "slam/evaluation.h"
#include "slam/testing/sim_survey.h"

namespace rfs::slam {
namespace {

// The options a depth survey calls for (docs/algorithms.md, DP-SLAM): the
// simulator's depth noise is a few cm, every 4th of the horizon scan's
// columns is enough, and odometry+bearing's heading is already corrected,
// so its rotation noise is small.
DpSlamOptions DepthSurveyOptions() {
  DpSlamOptions options = DepthSurveyDpSlamOptions();
  options.particles = 30;
  return options;
}

// 120 s (27 m) of wall following in the office world. Measured: DP-SLAM ATE
// 0.051 m against odometry+bearing's 0.111 m (SE(2)-aligned RMSE).
TEST(DpSlamSimTest, DepthSurveyBeatsOdometryPlusBearing) {
  testing::DepthSurveyOptions so;
  so.duration_s = 120;
  auto survey = testing::SimulateDepthSurvey(so);
  ASSERT_TRUE(survey.ok()) << survey.status();
  auto motion = testing::WheelOdometryWithTinySlamBearing(
      survey->scans, survey->wheel_odometry);
  ASSERT_TRUE(motion.ok()) << motion.status();
  const DpSlamOptions options = DepthSurveyOptions();
  const std::clock_t c0 = std::clock();
  auto run = RunDpSlam(survey->scans, *motion, Rigid2d(), options);
  ASSERT_TRUE(run.ok()) << run.status();
  const double cpu_s = rfs::testing::CpuSecondsSince(c0);
  Trajectory truth;
  for (const auto& p : survey->truth) {
    truth.push_back({p.t, Rigid3d::FromRigid2(p.odom_T_base)});
  }
  AteOptions ate;
  ate.alignment = Alignment::kSe2;
  auto slam = ComputeAte(TrajectoryFromPoses2d(run->trajectory), truth, ate);
  auto plain = ComputeAte(TrajectoryFromPoses2d(*motion), truth, ate);
  ASSERT_TRUE(slam.ok() && plain.ok());
  std::printf(
      "sim survey (%.0f m): %s (%.1f s CPU)\nATE DP-SLAM %.3f m, "
      "odometry+bearing %.3f m\n",
      survey->distance_m,
      run->summary.ToString().c_str(),
      cpu_s,
      slam->translation_m.rmse,
      plain->translation_m.rmse);
  EXPECT_EQ(run->trajectory.size(), survey->scans.size());
  EXPECT_LT(slam->translation_m.rmse, 0.7 * plain->translation_m.rmse);
  EXPECT_LT(slam->translation_m.rmse, 0.15);
  // Effective particles are reported for every step.
  for (const DpSlamStep& step : run->steps) {
    if (step.kind == DpSlamStepKind::kIntegrated) {
      EXPECT_GE(step.effective_particles, 1.0);
    }
  }
  // The map is the office's: walls seen.
  EXPECT_GT(run->map.KnownCells(), 10000);
}

}  // namespace
}  // namespace rfs::slam
