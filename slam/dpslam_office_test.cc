// DP-SLAM on the simulated office survey with its real motion input: the
// online stage's odometry+bearing (visual rotation in open space, tinySLAM
// near walls) computed on a rendered bundle, and horizon scans from the same
// bundle's depth frames, as variant `dpslam` runs them. The survey is long
// enough to cross the 18 m hall on the ring's north leg (wider than the depth
// camera's 5.5 m: about 60 s of scans without returns) and come out into
// walls never seen before, where DP-SLAM used to fail (docs/algorithms.md,
// DP-SLAM, "Open space"). Its own ctest executable, label "long": the
// rendering dominates. Cameras at 320x240 (the field of view of 640x480).
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <span>

#include "core/testing/test_env.h"
#include "slam/dpslam.h"
#include "slam/evaluation.h"
#include "slam/horizon_scan.h"
#include "slam/image_io.h"
#include "slam/online_stage.h"
#include "slam/testing/simulated_survey.h"

namespace rfs::slam {
namespace {

// Variant dpslam's defaults, with the release's 50 particles.
DpSlamOptions VariantOptions() { return DepthSurveyDpSlamOptions(); }

struct OfficeRun {
  double slam_ate = 0;
  double motion_ate = 0;
  DpSlamSummary summary;
  std::vector<DpSlamStep> steps;
};

class DpSlamOfficeTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    sim::SimulationOptions options;  // The office, seed 1, 5 Hz.
    options.duration_s = 270;
    options.rgbd.rgb = sim::ScaleCamera(options.rgbd.rgb, 320, 240);
    options.rgbd.depth = sim::ScaleCamera(options.rgbd.depth, 320, 240);
    dir_ = new rfs::testing::TempDir;
    auto s = testing::SimulateSurvey(options, dir_->path());
    ASSERT_TRUE(s.ok()) << s.status();
    sim_ = new testing::SimulatedSurvey(std::move(*s));

    OnlineStageOptions spec;
    spec.odometry.turn_speed_radps = sim_->turn_speed_radps;
    auto bearing = RunOdometryBearing(sim_->survey, sim_->Loader(), spec);
    ASSERT_TRUE(bearing.ok()) << bearing.status();
    motion_ = new std::vector<OdometryPose>(bearing->Poses());

    const OnlineSensors& sensors = sim_->survey.sensors;
    auto scanner =
        HorizonScanner::Create(sensors.depth_camera, sensors.base_T_depth());
    ASSERT_TRUE(scanner.ok()) << scanner.status();
    scans_ = new std::vector<Scan2d>;
    const FrameLoader load = sim_->Loader();
    for (size_t i = 0; i < sim_->survey.frames.size(); ++i) {
      const RgbdFrameRef& ref = sim_->survey.frames[i];
      auto frame = load(i, ref);
      ASSERT_TRUE(frame.ok()) << frame.status();
      auto depth = DecodeDepth(std::span<const uint8_t>(frame->depth),
                               sensors.depth_scale_m_per_unit);
      ASSERT_TRUE(depth.ok()) << depth.status();
      auto h = scanner->Convert(*depth, ref.t);
      ASSERT_TRUE(h.ok()) << h.status();
      scans_->push_back(std::move(h->scan));
    }
  }
  static void TearDownTestSuite() {
    delete scans_;
    delete motion_;
    delete sim_;
    delete dir_;
  }

  static OfficeRun Run(const DpSlamOptions& options) {
    OfficeRun out;
    auto run = RunDpSlam(*scans_, *motion_, Rigid2d(), options);
    EXPECT_TRUE(run.ok()) << run.status();
    if (!run.ok()) return out;
    const Trajectory truth = TrajectoryFromGroundTruth(sim_->ground_truth);
    AteOptions ate;
    ate.alignment = Alignment::kSe2;
    auto slam = ComputeAte(TrajectoryFromPoses2d(run->trajectory), truth, ate);
    auto plain = ComputeAte(TrajectoryFromPoses2d(*motion_), truth, ate);
    EXPECT_TRUE(slam.ok() && plain.ok());
    if (!slam.ok() || !plain.ok()) return out;
    out.slam_ate = slam->translation_m.rmse;
    out.motion_ate = plain->translation_m.rmse;
    out.summary = run->summary;
    out.steps = run->steps;
    std::printf("%s\nATE DP-SLAM %.3f m, odometry+bearing %.3f m\n",
                run->summary.ToString().c_str(),
                out.slam_ate,
                out.motion_ate);
    return out;
  }

  static rfs::testing::TempDir* dir_;
  static testing::SimulatedSurvey* sim_;
  static std::vector<OdometryPose>* motion_;
  static std::vector<Scan2d>* scans_;
};

rfs::testing::TempDir* DpSlamOfficeTest::dir_ = nullptr;
testing::SimulatedSurvey* DpSlamOfficeTest::sim_ = nullptr;
std::vector<OdometryPose>* DpSlamOfficeTest::motion_ = nullptr;
std::vector<Scan2d>* DpSlamOfficeTest::scans_ = nullptr;

TEST_F(DpSlamOfficeTest, ThroughTheHallBeatsOdometryPlusBearing) {
  const DpSlamOptions options = VariantOptions();
  const OfficeRun r = Run(options);
  // The hall was crossed: one blind stretch of more than 200 scans, ended
  // by a scan of walls the map did not hold, so not widened.
  const DpSlamStep* hall_exit = nullptr;
  for (const DpSlamStep& step : r.steps) {
    if (step.blind_scans > 200) hall_exit = &step;
  }
  ASSERT_NE(hall_exit, nullptr);
  std::printf("hall exit: %d blind scans, %d returns, %d on the map\n",
              hall_exit->blind_scans,
              hall_exit->returns,
              hall_exit->overlap_returns);
  EXPECT_LT(hall_exit->overlap_returns, options.min_overlap_returns);
  EXPECT_DOUBLE_EQ(hall_exit->noise_scale, 1.0);
  EXPECT_DOUBLE_EQ(hall_exit->floor_scale, 1.0);
  // Measured 0.235 m against 0.263 m (the behaviour before: 0.357 m).
  EXPECT_LT(r.slam_ate, r.motion_ate);
  EXPECT_LT(r.slam_ate, 0.25);
}

}  // namespace
}  // namespace rfs::slam
