#include "slam/wheel_odometry.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

namespace rfs::slam {
namespace {

Time Seconds(double s) { return Time::FromSeconds(s); }

// Encoder samples every 0.1 s of a cumulative distance that is linear between
// the given (time, distance) knots, so linear interpolation is exact.
std::vector<OdometrySample> Encoder(
    const std::vector<std::pair<double, double>>& knots, double end_s) {
  std::vector<OdometrySample> out;
  for (int k = 0; k * 0.1 <= end_s + 1e-9; ++k) {
    const double t = k * 0.1;
    double d = knots.back().second;
    for (size_t i = 1; i < knots.size(); ++i) {
      if (t <= knots[i].first + 1e-12) {
        const double f =
            (t - knots[i - 1].first) / (knots[i].first - knots[i - 1].first);
        d = knots[i - 1].second + f * (knots[i].second - knots[i - 1].second);
        break;
      }
    }
    out.push_back({Seconds(t), d});
  }
  return out;
}

// Forward 2 s (0.46 m), left 1 s (0.46 rad; the wheel rolls 0.05 m, which is
// discarded), forward 1 s (0.23 m), stop with 0.01 m of coasting (continues
// forward), backward 1 s (0.15 m), right 2 s (-0.92 rad), stop. By hand: the
// base ends 0.46 m along x plus 0.24 - 0.15 = 0.09 m along heading 0.46 rad,
// i.e. at (0.46 + 0.09 cos 0.46, 0.09 sin 0.46) = (0.540645, 0.039955), with
// heading 0.46 - 0.92 = -0.46 rad.
TEST(CommandOdometryTest, ExactPathFromCommandsAndEncoder) {
  const std::vector<OdometrySample> encoder = Encoder({{0, 0},
                                                       {2, 0.46},
                                                       {3, 0.51},
                                                       {4, 0.74},
                                                       {4.5, 0.75},
                                                       {5, 0.75},
                                                       {6, 0.90},
                                                       {8, 0.90}},
                                                      9);
  const std::vector<MotorCommand> commands = {
      {Seconds(0), MotorCommandKind::kForward},
      {Seconds(2), MotorCommandKind::kTurnLeft},
      {Seconds(3), MotorCommandKind::kForward},
      {Seconds(4), MotorCommandKind::kStop},
      {Seconds(5), MotorCommandKind::kBackward},
      {Seconds(6), MotorCommandKind::kTurnRight},
      {Seconds(8), MotorCommandKind::kStop}};
  auto result = DeadReckonCommands(encoder, commands);
  ASSERT_TRUE(result.ok()) << result.status();
  const Rigid2d& end = result->poses.back().odom_T_base;
  EXPECT_NEAR(end.x(), 0.540645, 1e-6);
  EXPECT_NEAR(end.y(), 0.039955, 1e-6);
  EXPECT_NEAR(end.theta(), -0.46, 1e-9);
  EXPECT_NEAR(result->turn_distance_m, 0.05, 1e-9);
  EXPECT_NEAR(result->translation_m, 0.46 + 0.23 + 0.01 + 0.15, 1e-9);
  EXPECT_NEAR(result->commanded_rotation_rad, 0.46 * 3, 1e-9);
  // At t = 2 s, before the turn: (0.46, 0, 0).
  const auto at2 = InterpolatePose(result->poses, Seconds(2));
  ASSERT_TRUE(at2.has_value());
  EXPECT_NEAR(at2->x(), 0.46, 1e-9);
  EXPECT_NEAR(at2->theta(), 0.0, 1e-12);
  EXPECT_FALSE(result->Summary().empty());

  // Without coasting, the 0.01 m under stop is dropped: 0.08 m net.
  CommandOdometryOptions no_coast;
  no_coast.coast_after_stop = false;
  auto strict = DeadReckonCommands(encoder, commands, no_coast);
  ASSERT_TRUE(strict.ok());
  EXPECT_NEAR(
      strict->poses.back().odom_T_base.x(), 0.46 + 0.08 * std::cos(0.46), 1e-6);
  EXPECT_NEAR(strict->stop_distance_m, 0.01, 1e-9);
}

// A command change between two encoder samples splits their distance in
// proportion to time; the drift term bends the path into a circular arc.
TEST(CommandOdometryTest, SplitsSamplesAndBendsWithDrift) {
  const std::vector<OdometrySample> encoder = {{Seconds(0), 0.0},
                                               {Seconds(1), 1.0}};
  const std::vector<MotorCommand> commands = {
      {Seconds(0), MotorCommandKind::kForward},
      {Seconds(0.25), MotorCommandKind::kTurnLeft}};
  CommandOdometryOptions options;
  options.drift_rad_per_m = 0.4;
  options.turn_speed_radps = 0.5;
  auto result = DeadReckonCommands(encoder, commands, options);
  ASSERT_TRUE(result.ok()) << result.status();
  // 0.25 m forward on an arc of curvature 0.4 (heading +0.1), then a 0.75 s
  // turn (0.375 rad); 0.75 m rolled during the turn are discarded.
  const Rigid2d& end = result->poses.back().odom_T_base;
  EXPECT_NEAR(end.x(), 0.25 * std::sin(0.1) / 0.1, 1e-9);
  EXPECT_NEAR(end.y(), 0.25 * (1 - std::cos(0.1)) / 0.1, 1e-9);
  EXPECT_NEAR(end.theta(), 0.1 + 0.375, 1e-9);
  EXPECT_NEAR(result->turn_distance_m, 0.75, 1e-9);

  // A latency of 0.5 s delays both commands: nothing is in force for the
  // first 0.5 s (0.5 m rolled under the initial stop, not coasting since no
  // motion came before), then 0.25 m forward (heading +0.1) from 0.5 s and a
  // 0.25 s turn (0.125 rad) from 0.75 s.
  options.command_latency_s = 0.5;
  auto late = DeadReckonCommands(encoder, commands, options);
  ASSERT_TRUE(late.ok());
  const auto at1 = InterpolatePose(late->poses, Seconds(1));
  ASSERT_TRUE(at1.has_value());
  EXPECT_NEAR(at1->theta(), 0.4 * 0.25 + 0.5 * 0.25, 1e-9);
  EXPECT_NEAR(late->stop_distance_m, 0.5, 1e-9);
}

TEST(CommandOdometryTest, RefusesBadInput) {
  const std::vector<MotorCommand> none;
  EXPECT_EQ(DeadReckonCommands({}, none).status().code(),
            StatusCode::kInvalidArgument);
  const std::vector<OdometrySample> decreasing = {{Seconds(0), 1.0},
                                                  {Seconds(1), 0.5}};
  auto r = DeadReckonCommands(decreasing, none);
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(r.status().context(), "encoder sample 1");
  CommandOdometryOptions bad;
  bad.turn_speed_radps = 0;
  EXPECT_EQ(DeadReckonCommands({{Seconds(0), 0.0}}, none, bad).status().code(),
            StatusCode::kInvalidArgument);
}

// The defaults lie inside the schemas' ranges; a bad value is named by its
// struct and field, with the range.
TEST(WheelOdometryOptionsTest, DefaultsValidateAndBadValuesNameTheField) {
  EXPECT_TRUE(CommandOdometryOptions().Validate().ok());
  EXPECT_TRUE(PoseStreamOptions().Validate().ok());
  EXPECT_TRUE(DifferentialDriveOptions().Validate().ok());
  DriftCalibrationOptions drift;
  EXPECT_TRUE(drift.Validate().ok());
  drift.window_s = 0;
  EXPECT_EQ(drift.Validate().context(), "DriftCalibrationOptions.window_s");
  EXPECT_EQ(drift.Validate().message(), "out of range [0.1, 60.0]: 0.0");
  drift = DriftCalibrationOptions();
  drift.odometry.left_turn_scale = -1;
  EXPECT_EQ(drift.Validate().context(),
            "CommandOdometryOptions.left_turn_scale");
  PoseStreamOptions stream;
  stream.drift_rad_per_m = std::nan("");
  EXPECT_EQ(stream.Validate().context(), "PoseStreamOptions.drift_rad_per_m");
  DifferentialDriveOptions wheels;
  wheels.left_right_ratio = 3;
  EXPECT_EQ(wheels.Validate().context(),
            "DifferentialDriveOptions.left_right_ratio");
}

// A fine-step simulation of a base with a known drift and known turn-rate
// errors (independent of DeadReckonCommands): the truth, the encoder (1 mm
// ticks, the front wheel also rolling 0.3 m per radian of turn) and the
// ground truth at 100 Hz with 1 mrad yaw noise, over 10 minutes.
struct SyntheticDrive {
  std::vector<OdometrySample> encoder;
  std::vector<MotorCommand> commands;
  std::vector<GroundTruthPose> ground_truth;
};

SyntheticDrive Drive(double drift_rad_per_m,
                     double left_scale,
                     double right_scale,
                     double latency_s,
                     uint64_t seed) {
  SyntheticDrive out;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> yaw_noise(0.0, 0.001);
  double t = 0;
  while (t < 600) {
    const double u = unit(rng);
    MotorCommandKind kind;
    double duration;
    if (u < 0.4) {
      kind = MotorCommandKind::kForward;
      duration = 2 + 6 * unit(rng);
    } else if (u < 0.6) {
      kind = MotorCommandKind::kTurnLeft;
      duration = 0.5 + 2.5 * unit(rng);
    } else if (u < 0.8) {
      kind = MotorCommandKind::kTurnRight;
      duration = 0.5 + 2.5 * unit(rng);
    } else if (u < 0.9) {
      kind = MotorCommandKind::kBackward;
      duration = 1 + 2 * unit(rng);
    } else {
      kind = MotorCommandKind::kStop;
      duration = 0.5 + unit(rng);
    }
    out.commands.push_back({Seconds(t), kind});
    t += duration;
  }
  out.commands.push_back({Seconds(t), MotorCommandKind::kStop});
  const double end_s = t + 1;
  const double dt = 0.001;
  double x = 0, y = 0, theta = 0, rolled = 0;
  size_t next_command = 0;
  MotorCommandKind kind = MotorCommandKind::kStop;
  for (int step = 0; step * dt <= end_s; ++step) {
    const double now = step * dt;
    while (next_command < out.commands.size() &&
           out.commands[next_command].t.seconds() + latency_s <= now + 1e-9) {
      kind = out.commands[next_command].kind;
      ++next_command;
    }
    if (step % 50 == 0) {  // 20 Hz encoder, whole millimetre ticks.
      out.encoder.push_back({Seconds(now), std::floor(rolled * 1000) / 1000});
    }
    if (step % 10 == 0) {  // 100 Hz ground truth.
      const Rigid2d pose(x, y, theta + yaw_noise(rng));
      out.ground_truth.push_back({Seconds(now), Rigid3d::FromRigid2(pose)});
    }
    double v = 0, w = 0;
    switch (kind) {
      case MotorCommandKind::kForward:
        v = 0.23;
        break;
      case MotorCommandKind::kBackward:
        v = -0.15;
        break;
      case MotorCommandKind::kTurnLeft:
        w = 0.46 * left_scale;
        break;
      case MotorCommandKind::kTurnRight:
        w = -0.46 * right_scale;
        break;
      case MotorCommandKind::kStop:
        break;
    }
    w += drift_rad_per_m * v;
    x += v * dt * std::cos(theta);
    y += v * dt * std::sin(theta);
    theta += w * dt;
    rolled += std::abs(v) * dt + 0.3 * std::abs(w - drift_rad_per_m * v) * dt;
  }
  return out;
}

TEST(DriftCalibrationTest, RecoversKnownDriftAndTurnScales) {
  const double drift = -0.03;  // Veers right by 1.7 degrees per metre.
  const SyntheticDrive d = Drive(drift, 1.04, 0.97, 0.1, 7);
  DriftCalibrationOptions options;
  options.odometry.command_latency_s = 0.1;
  auto fit = CalibrateDrift(d.encoder, d.commands, d.ground_truth, options);
  ASSERT_TRUE(fit.ok()) << fit.status();
  EXPECT_NEAR(fit->calibrated.drift_rad_per_m, drift, 0.05 * std::abs(drift))
      << fit->Summary();
  EXPECT_NEAR(fit->calibrated.left_turn_scale, 1.04, 0.01);
  EXPECT_NEAR(fit->calibrated.right_turn_scale, 0.97, 0.01);
  EXPECT_LT(fit->rms_residual_after_rad, 0.2 * fit->rms_residual_before_rad);

  // The calibrated dead reckoning ends far nearer the truth.
  auto raw = DeadReckonCommands(d.encoder, d.commands, options.odometry);
  auto calibrated = DeadReckonCommands(d.encoder, d.commands, fit->calibrated);
  ASSERT_TRUE(raw.ok() && calibrated.ok());
  const Eigen::Vector2d truth_end =
      d.ground_truth.back().reference_T_body.ToRigid2().translation();
  const double raw_error =
      (raw->poses.back().odom_T_base.translation() - truth_end).norm();
  const double calibrated_error =
      (calibrated->poses.back().odom_T_base.translation() - truth_end).norm();
  EXPECT_LT(calibrated_error, 0.1 * raw_error)
      << "raw " << raw_error << " m, calibrated " << calibrated_error << " m";

  // With the turn scales given, the drift alone is fitted.
  DriftCalibrationOptions drift_only = options;
  drift_only.fit_turn_scales = false;
  drift_only.odometry.left_turn_scale = 1.04;
  drift_only.odometry.right_turn_scale = 0.97;
  auto fit2 = CalibrateDrift(d.encoder, d.commands, d.ground_truth, drift_only);
  ASSERT_TRUE(fit2.ok()) << fit2.status();
  EXPECT_NEAR(fit2->calibrated.drift_rad_per_m, drift, 0.05 * std::abs(drift));
  EXPECT_EQ(fit2->calibrated.left_turn_scale, 1.04);
}

TEST(DriftCalibrationTest, RefusesDataThatCannotDetermineIt) {
  // Only turns: no travel to fit a drift on.
  const std::vector<OdometrySample> encoder = {{Seconds(0), 0.0},
                                               {Seconds(10), 0.5}};
  const std::vector<MotorCommand> commands = {
      {Seconds(0), MotorCommandKind::kTurnLeft}};
  std::vector<GroundTruthPose> gt;
  for (int k = 0; k <= 10; ++k) {
    gt.push_back({Seconds(k), Rigid3d::FromRigid2(Rigid2d(0, 0, 0.46 * k))});
  }
  auto fit = CalibrateDrift(encoder, commands, gt);
  EXPECT_EQ(fit.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(fit.status().message().find("travel"), std::string::npos);
}

TEST(PoseStreamTest, RebasesAndCompensatesDrift) {
  std::vector<OdometryPose> stream;
  for (int k = 0; k < 5; ++k) {
    stream.push_back({Seconds(k), Rigid2d(5, 5, 1.0) * Rigid2d(1.0 * k, 0, 0)});
  }
  auto plain = DeadReckonPoseStream(stream);
  ASSERT_TRUE(plain.ok());
  EXPECT_NEAR(plain->front().odom_T_base.x(), 0, 1e-12);
  EXPECT_NEAR(plain->back().odom_T_base.x(), 4, 1e-9);
  EXPECT_NEAR(plain->back().odom_T_base.y(), 0, 1e-9);
  PoseStreamOptions options;
  options.drift_rad_per_m = 0.1;
  auto bent = DeadReckonPoseStream(stream, options);
  ASSERT_TRUE(bent.ok());
  EXPECT_NEAR(bent->back().odom_T_base.theta(), 0.4, 1e-9);
  // Steps of 1 m, each turned 0.1 rad more than the last: headings 0, 0.1,
  // 0.2, 0.3 when the steps are taken.
  double y = 0;
  for (int k = 0; k < 4; ++k) y += std::sin(0.1 * k);
  EXPECT_NEAR(bent->back().odom_T_base.y(), y, 1e-9);
}

TEST(DifferentialDriveTest, StraightAndOnTheSpot) {
  DifferentialDriveOptions options;  // r 0.077 m, R 0.165 m, 2000 ticks.
  const double per_turn = 2 * std::numbers::pi * 0.077;
  const std::vector<WheelEncoderSample> straight = {{Seconds(0), 100, 200},
                                                    {Seconds(1), 2100, 2200}};
  auto s = DeadReckonDifferentialDrive(straight, options);
  ASSERT_TRUE(s.ok());
  EXPECT_NEAR(s->back().odom_T_base.x(), per_turn, 1e-12);
  EXPECT_NEAR(s->back().odom_T_base.theta(), 0, 1e-12);
  // Left wheel back half a turn, right forward half a turn: the base spins
  // by (per_turn / 2 * 2) / (2 R) counter-clockwise, without moving.
  const std::vector<WheelEncoderSample> spin = {{Seconds(0), 0, 0},
                                                {Seconds(1), -1000, 1000}};
  auto p = DeadReckonDifferentialDrive(spin, options);
  ASSERT_TRUE(p.ok());
  EXPECT_NEAR(p->back().odom_T_base.theta(),
              NormalizeAngle(per_turn / (2 * 0.165)),
              1e-12);
  EXPECT_NEAR(p->back().odom_T_base.translation().norm(), 0, 1e-12);
  EXPECT_FALSE(DeadReckonDifferentialDrive({}).ok());
}

}  // namespace
}  // namespace rfs::slam
