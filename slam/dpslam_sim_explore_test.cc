#include <gtest/gtest.h>

#include <cstdio>
#include <ctime>

#include "slam/dpslam.h"
#include "slam/evaluation.h"
#include "slam/testing/sim_survey.h"
namespace rfs::slam {
namespace {
TEST(DpSlamSimTest, Explore) {
  auto env = [](const char* n, double d) {
    return std::getenv(n) ? std::atof(std::getenv(n)) : d;
  };
  testing::DepthSurveyOptions so;
  so.duration_s = env("DUR", 360);
  auto survey = testing::SimulateDepthSurvey(so);
  ASSERT_TRUE(survey.ok()) << survey.status();
  auto ob = testing::WheelOdometryWithTinySlamBearing(survey->scans,
                                                      survey->wheel_odometry);
  ASSERT_TRUE(ob.ok());
  DpSlamOptions options;
  options.particles = (int)env("P", 50);
  options.range_std_m = env("SIGMA", 0.05);
  options.motion.alpha1_rad_per_rad = env("A1", 0.05);
  options.motion.alpha2_rad_per_m = env("A2", 0.01);
  options.motion.alpha3_m_per_m = env("A3", 0.03);
  options.beam_stride = (int)env("STRIDE", 4);
  options.samples_per_particle = (int)env("SPP", 10);
  options.cell_size_m = env("CELL", options.cell_size_m);
  options.min_returns = (int)env("MINRET", 12);
  options.blind_noise_growth = env("BLIND", options.blind_noise_growth);
  options.seed = (uint64_t)env("SEED", 1);
  const std::clock_t c0 = std::clock();
  auto run = RunDpSlam(survey->scans, *ob, Rigid2d(), options);
  ASSERT_TRUE(run.ok()) << run.status();
  std::printf("dpslam cpu %.1f s\n%s\n",
              double(std::clock() - c0) / CLOCKS_PER_SEC,
              run->summary.ToString().c_str());
  Trajectory gt;
  for (const auto& p : survey->truth)
    gt.push_back({p.t, Rigid3d::FromRigid2(p.odom_T_base)});
  AteOptions ate;
  ate.alignment = Alignment::kSe2;
  auto a = ComputeAte(TrajectoryFromPoses2d(run->trajectory), gt, ate);
  auto b = ComputeAte(TrajectoryFromPoses2d(*ob), gt, ate);
  std::printf("ATE dpslam %.3f odo+bearing %.3f\n",
              a->translation_m.rmse,
              b->translation_m.rmse);
}
}  // namespace
}  // namespace rfs::slam
