#include "slam/online_stage.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "core/angle.h"
#include "core/testing/test_env.h"
#include "slam/testing/simulated_survey.h"
#include "slam/wheel_odometry.h"

namespace rfs::slam {
namespace {

TEST(OnlineStageOptionsTest, NamesBadFields) {
  OnlineStageOptions options;
  EXPECT_TRUE(options.Validate().ok());
  options.tinyslam.cell_size_m = -1;
  Status bad = options.Validate();
  EXPECT_EQ(bad.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(bad.context(), "tinyslam: TinySlamOptions.cell_size_m");
  EXPECT_EQ(bad.message(), "out of range [0.005, 0.5]: -1.0") << bad;
  options = OnlineStageOptions();
  options.visual.max_features = 0;
  EXPECT_EQ(options.Validate().context(),
            "visual: VisualRotationOptions.max_features");
  options = OnlineStageOptions();
  options.odometry.turn_speed_radps = 0;
  EXPECT_EQ(options.Validate().context(),
            "odometry: CommandOdometryOptions.turn_speed_radps");
  options = OnlineStageOptions();
  options.min_near_beams = 0;
  EXPECT_EQ(options.Validate().context(), "OnlineStageOptions.min_near_beams");
  options = OnlineStageOptions();
  options.open_space_range_m = std::nan("");
  EXPECT_EQ(options.Validate().context(),
            "OnlineStageOptions.open_space_range_m");
  options = OnlineStageOptions();
  options.horizon.min_range_m = options.horizon.max_range_m;
  EXPECT_EQ(options.Validate().context(),
            "horizon: HorizonScanOptions.max_range_m");
  options = OnlineStageOptions();
  options.visual.lk_window_px = 16;
  EXPECT_EQ(options.Validate().message(), "must be odd, not 16");

  OnlineSensors sensors;
  EXPECT_TRUE(sensors.Validate().ok());
  sensors.rgb_camera.fx = 0;
  EXPECT_EQ(sensors.Validate().context(), "rgb_camera: fx");
  sensors = OnlineSensors();
  sensors.depth_scale_m_per_unit = 0;
  EXPECT_NE(sensors.Validate().message().find("depth_scale_m_per_unit"),
            std::string::npos);
}

// A short, small survey of the simulator's loop world, shared by the tests
// below: 40 s at 5 Hz (201 frames) at 160x120.
class OnlineStageTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new rfs::testing::TempDir();
    sim::SimulationOptions o;
    o.world = "loop";
    o.duration_s = 40;
    o.rgbd.rgb = sim::ScaleCamera(o.rgbd.rgb, 160, 120);
    o.rgbd.depth = sim::ScaleCamera(o.rgbd.depth, 160, 120);
    o.rgbd.wall_texels_per_m = 40;
    auto survey = testing::SimulateSurvey(o, dir_->path());
    ASSERT_TRUE(survey.ok()) << survey.status();
    survey_ = new testing::SimulatedSurvey(std::move(*survey));
  }
  static void TearDownTestSuite() {
    delete survey_;
    delete dir_;
    survey_ = nullptr;
    dir_ = nullptr;
  }

  // The loop world has no open space: with the switch raised to 90 beams
  // (of 231), the frames that see less of the corridor's walls count as open
  // space and use visual rotation, which at 160x120 refuses some, so that
  // every source is exercised.
  static OnlineStageOptions Spec() {
    OnlineStageOptions options;
    options.odometry.turn_speed_radps = survey_->turn_speed_radps;
    options.min_near_beams = 90;
    return options;
  }

  static rfs::testing::TempDir* dir_;
  static testing::SimulatedSurvey* survey_;
};

rfs::testing::TempDir* OnlineStageTest::dir_ = nullptr;
testing::SimulatedSurvey* OnlineStageTest::survey_ = nullptr;

// The `odometry` variant is the command-timing dead reckoning sampled at the
// frame times, re-based at the initial pose.
TEST_F(OnlineStageTest, OdometryVariantIsTheDeadReckoning) {
  ASSERT_NE(survey_, nullptr);
  OnlineStageOptions spec = Spec();
  spec.initial_map_T_base = Rigid2d(2, 3, 0.5);
  std::vector<double> fractions;
  const RunHooks hooks{.progress =
                           [&](double f, std::string_view stage) {
                             EXPECT_EQ(stage, "odometry");
                             fractions.push_back(f);
                           },
                       .cancelled = {}};
  auto run = RunDeadReckoning(survey_->survey, spec, hooks);
  ASSERT_TRUE(run.ok()) << run.status();
  const auto dr = DeadReckonCommands(
      survey_->survey.encoder, survey_->survey.commands, spec.odometry);
  ASSERT_TRUE(dr.ok());
  ASSERT_EQ(run->steps.size(), survey_->survey.frames.size());
  const Rigid2d first = *InterpolatePose(dr->poses, run->steps[0].t);
  for (const OnlineStep& step : run->steps) {
    const Rigid2d expected = spec.initial_map_T_base * first.inverse() *
                             *InterpolatePose(dr->poses, step.t);
    EXPECT_NEAR(step.map_T_base.x(), expected.x(), 1e-9);
    EXPECT_NEAR(step.map_T_base.y(), expected.y(), 1e-9);
    EXPECT_NEAR(step.map_T_base.theta(), expected.theta(), 1e-9);
    EXPECT_EQ(step.source, BearingSource::kOdometry);
  }
  EXPECT_EQ(run->summary.variant, "odometry");
  EXPECT_EQ(run->summary.odometry_steps, run->summary.steps);
  EXPECT_FALSE(run->map.has_value());
  ASSERT_FALSE(fractions.empty());
  EXPECT_DOUBLE_EQ(fractions.back(), 1.0);
  EXPECT_TRUE(std::is_sorted(fractions.begin(), fractions.end()));
}

// odometry+bearing: one step per frame, each with its source, the summary's
// counts adding up, the same trajectory for the same seed bit for bit, and a
// different one for another seed.
TEST_F(OnlineStageTest, RecordsSourcesAndIsDeterministic) {
  ASSERT_NE(survey_, nullptr);
  const OnlineStageOptions spec = Spec();
  std::vector<double> fractions;
  const RunHooks hooks{.progress =
                           [&](double f, std::string_view stage) {
                             EXPECT_EQ(stage, "odometry+bearing");
                             fractions.push_back(f);
                           },
                       .cancelled = {}};
  auto run =
      RunOdometryBearing(survey_->survey, survey_->Loader(), spec, hooks);
  ASSERT_TRUE(run.ok()) << run.status();
  std::printf("%s\n", run->summary.ToString().c_str());

  ASSERT_EQ(run->steps.size(), survey_->survey.frames.size());
  const OnlineSummary& s = run->summary;
  EXPECT_EQ(s.steps, static_cast<int64_t>(run->steps.size()));
  EXPECT_EQ(s.visual_steps + s.tinyslam_steps + s.odometry_steps, s.steps);
  EXPECT_GT(s.tinyslam_steps, 0);
  EXPECT_GT(s.visual_steps, 0);
  EXPECT_GT(s.path_m, 5.0);
  EXPECT_GT(s.total_ms, 0);
  ASSERT_TRUE(run->map.has_value());
  for (size_t i = 1; i < run->steps.size(); ++i) {
    const OnlineStep& step = run->steps[i];
    const bool near = step.near_beams >= spec.min_near_beams;
    if (near) {
      EXPECT_EQ(step.source, BearingSource::kTinySlam) << i;
      EXPECT_FALSE(step.visual_yaw_rad.has_value());
    } else {
      EXPECT_NE(step.source, BearingSource::kTinySlam) << i;
      EXPECT_EQ(step.source == BearingSource::kVisual,
                step.visual_yaw_rad.has_value())
          << i;
      if (step.visual_yaw_rad) {
        EXPECT_EQ(step.bearing_change_rad, *step.visual_yaw_rad);
      } else {
        EXPECT_EQ(step.bearing_change_rad, step.odometry_change_rad);
      }
    }
    // The step is the encoder's arc with the chosen heading change.
    const Rigid2d expected = run->steps[i - 1].map_T_base *
                             ArcMotion(step.travel_m, step.bearing_change_rad);
    EXPECT_NEAR(step.map_T_base.x(), expected.x(), 1e-9);
    EXPECT_NEAR(step.map_T_base.theta(), expected.theta(), 1e-9);
  }
  ASSERT_FALSE(fractions.empty());
  EXPECT_DOUBLE_EQ(fractions.back(), 1.0);
  EXPECT_TRUE(std::is_sorted(fractions.begin(), fractions.end()));

  auto again = RunOdometryBearing(survey_->survey, survey_->Loader(), spec);
  ASSERT_TRUE(again.ok());
  ASSERT_EQ(again->steps.size(), run->steps.size());
  for (size_t i = 0; i < run->steps.size(); ++i) {
    ASSERT_EQ(again->steps[i].map_T_base.translation(),
              run->steps[i].map_T_base.translation())
        << i;
    ASSERT_EQ(again->steps[i].map_T_base.theta(),
              run->steps[i].map_T_base.theta())
        << i;
    ASSERT_EQ(again->steps[i].source, run->steps[i].source) << i;
  }
  EXPECT_EQ(again->map->cells(), run->map->cells());
  OnlineStageOptions other = spec;
  other.tinyslam.seed = 1234;
  auto reseeded = RunOdometryBearing(survey_->survey, survey_->Loader(), other);
  ASSERT_TRUE(reseeded.ok());
  EXPECT_NE(reseeded->map->cells(), run->map->cells());
}

TEST_F(OnlineStageTest, RefusesBadInputAndStopsWhenCancelled) {
  ASSERT_NE(survey_, nullptr);
  const OnlineStageOptions spec = Spec();
  const FrameLoader loader = survey_->Loader();

  // No loader, no frames, frames out of order.
  EXPECT_EQ(RunOdometryBearing(survey_->survey, {}, spec).status().code(),
            StatusCode::kInvalidArgument);
  OnlineSurvey no_frames = survey_->survey;
  no_frames.frames.clear();
  EXPECT_EQ(RunOdometryBearing(no_frames, loader, spec).status().code(),
            StatusCode::kInvalidArgument);
  OnlineSurvey swapped = survey_->survey;
  std::swap(swapped.frames[3], swapped.frames[4]);
  const Status order = RunOdometryBearing(swapped, loader, spec).status();
  EXPECT_EQ(order.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(order.context().find("frame 4"), std::string::npos) << order;

  // A loader error stops the run with its frame; so do bytes that are no
  // image.
  const FrameLoader failing =
      [&](size_t i, const RgbdFrameRef& ref) -> StatusOr<EncodedRgbdFrame> {
    if (i == 7) return IoError("disk on fire");
    return loader(i, ref);
  };
  const Status io = RunOdometryBearing(survey_->survey, failing, spec).status();
  EXPECT_EQ(io.code(), StatusCode::kIoError);
  EXPECT_NE(io.context().find("frame 7"), std::string::npos) << io;
  const FrameLoader garbage =
      [&](size_t i, const RgbdFrameRef& ref) -> StatusOr<EncodedRgbdFrame> {
    auto frame = loader(i, ref);
    if (frame.ok() && i == 2) frame->depth = {1, 2, 3};
    return frame;
  };
  const Status bytes =
      RunOdometryBearing(survey_->survey, garbage, spec).status();
  EXPECT_EQ(bytes.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bytes.context().find("frame 2"), std::string::npos) << bytes;
  EXPECT_NE(bytes.context().find("depth"), std::string::npos) << bytes;

  // Wrong sensors: the depth camera does not match the images.
  OnlineSurvey wrong = survey_->survey;
  wrong.sensors.depth_camera.width_px = 640;
  wrong.sensors.depth_camera.height_px = 480;
  EXPECT_EQ(RunOdometryBearing(wrong, loader, spec).status().code(),
            StatusCode::kInvalidArgument);

  // Cancelled after 20 frames.
  int loads = 0;
  const FrameLoader counting =
      [&](size_t i, const RgbdFrameRef& ref) -> StatusOr<EncodedRgbdFrame> {
    ++loads;
    return loader(i, ref);
  };
  const RunHooks hooks{.progress = {},
                       .cancelled = [&] { return loads >= 20; }};
  EXPECT_EQ(RunOdometryBearing(survey_->survey, counting, spec, hooks)
                .status()
                .code(),
            StatusCode::kCancelled);
  EXPECT_EQ(loads, 20);
  const RunHooks stop_now{.progress = {}, .cancelled = [] { return true; }};
  EXPECT_EQ(RunDeadReckoning(survey_->survey, spec, stop_now).status().code(),
            StatusCode::kCancelled);
}

}  // namespace
}  // namespace rfs::slam
