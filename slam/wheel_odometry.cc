#include "slam/wheel_odometry.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

namespace rfs::slam {
namespace {

// The state of the command walk at one instant: the pose and the cumulative
// quantities that the drift calibration regresses on.
struct WalkState {
  Time t;
  Rigid2d odom_T_base;
  double signed_travel_m = 0;  // S: forward minus backward travel.
  double left_turn_rad = 0;    // A_left: commanded left turn angle.
  double right_turn_rad = 0;   // A_right: commanded right turn angle.
};

struct WalkTotals {
  double translation_m = 0;
  double turn_distance_m = 0;
  double stop_distance_m = 0;
  double rotation_rad = 0;
  int commands_used = 0;
};

Status ValidateInputs(const std::vector<OdometrySample>& encoder,
                      const std::vector<MotorCommand>& commands) {
  if (encoder.empty()) {
    return InvalidArgumentError("no encoder samples to dead-reckon from");
  }
  for (size_t i = 0; i < encoder.size(); ++i) {
    const std::string where = "encoder sample " + std::to_string(i);
    if (!std::isfinite(encoder[i].distance_m)) {
      return InvalidArgumentError("distance is not finite", where);
    }
    if (i > 0 && !(encoder[i].t > encoder[i - 1].t)) {
      return InvalidArgumentError("time is not after the previous sample's",
                                  where);
    }
    if (i > 0 && encoder[i].distance_m < encoder[i - 1].distance_m) {
      return InvalidArgumentError(
          "cumulative distance decreases (the encoder counts distance rolled, "
          "whichever way)",
          where);
    }
  }
  for (size_t i = 1; i < commands.size(); ++i) {
    if (commands[i].t < commands[i - 1].t) {
      return InvalidArgumentError("time is before the previous command's",
                                  "command " + std::to_string(i));
    }
  }
  return Status::Ok();
}

// The encoder's cumulative distance at t, linear between samples and held
// constant outside them.
class EncoderTrack {
 public:
  explicit EncoderTrack(const std::vector<OdometrySample>& samples)
      : samples_(samples) {}

  double DistanceAt(Time t) {
    if (t <= samples_.front().t) return samples_.front().distance_m;
    if (t >= samples_.back().t) return samples_.back().distance_m;
    while (cursor_ + 1 < samples_.size() && samples_[cursor_ + 1].t <= t) {
      ++cursor_;
    }
    while (cursor_ > 0 && samples_[cursor_].t > t) --cursor_;
    const OdometrySample& a = samples_[cursor_];
    const OdometrySample& b = samples_[cursor_ + 1];
    const double f = (t - a.t).seconds() / (b.t - a.t).seconds();
    return a.distance_m + f * (b.distance_m - a.distance_m);
  }

 private:
  const std::vector<OdometrySample>& samples_;
  size_t cursor_ = 0;
};

// Walks the commands over the encoder and returns the state at every input
// event and at every extra time, in time order. Inputs must be validated.
std::vector<WalkState> Walk(const std::vector<OdometrySample>& encoder,
                            const std::vector<MotorCommand>& commands,
                            const CommandOdometryOptions& options,
                            const std::vector<Time>& extra_times,
                            WalkTotals& totals) {
  const Duration latency = Duration::FromSeconds(options.command_latency_s);
  struct Event {
    Time t;
    int command = -1;  // Index into commands, or -1.
  };
  std::vector<Event> events;
  events.reserve(encoder.size() + commands.size() + extra_times.size());
  for (const OdometrySample& s : encoder) events.push_back({s.t, -1});
  for (size_t i = 0; i < commands.size(); ++i) {
    events.push_back({commands[i].t + latency, static_cast<int>(i)});
  }
  for (Time t : extra_times) events.push_back({t, -1});
  std::stable_sort(events.begin(),
                   events.end(),
                   [](const Event& a, const Event& b) { return a.t < b.t; });

  EncoderTrack track(encoder);
  std::vector<WalkState> states;
  states.reserve(events.size());
  WalkState state;
  state.t = events.front().t;
  MotorCommandKind kind = MotorCommandKind::kStop;
  int coast_direction = 0;  // +1 after forward, -1 after backward, else 0.
  double last_distance = track.DistanceAt(state.t);
  const double kappa = options.drift_rad_per_m;

  auto translate = [&](double s) {
    state.odom_T_base = state.odom_T_base * ArcMotion(s, kappa * s);
    state.signed_travel_m += s;
    totals.translation_m += std::abs(s);
  };

  size_t e = 0;
  while (e < events.size()) {
    const Time t = events[e].t;
    // Advance from state.t to t under the command in force.
    if (t > state.t) {
      const double distance = track.DistanceAt(t);
      const double ds = distance - last_distance;
      const double dt = (t - state.t).seconds();
      last_distance = distance;
      switch (kind) {
        case MotorCommandKind::kForward:
          translate(ds);
          break;
        case MotorCommandKind::kBackward:
          translate(-ds);
          break;
        case MotorCommandKind::kTurnLeft: {
          const double a = options.turn_speed_radps * dt;
          state.left_turn_rad += a;
          state.odom_T_base =
              state.odom_T_base * ArcMotion(0, options.left_turn_scale * a);
          totals.rotation_rad += options.left_turn_scale * a;
          totals.turn_distance_m += ds;
          break;
        }
        case MotorCommandKind::kTurnRight: {
          const double a = options.turn_speed_radps * dt;
          state.right_turn_rad += a;
          state.odom_T_base =
              state.odom_T_base * ArcMotion(0, -options.right_turn_scale * a);
          totals.rotation_rad += options.right_turn_scale * a;
          totals.turn_distance_m += ds;
          break;
        }
        case MotorCommandKind::kStop:
          if (options.coast_after_stop && coast_direction != 0) {
            translate(coast_direction * ds);
          } else {
            totals.stop_distance_m += ds;
          }
          break;
      }
      state.t = t;
    }
    // Every event at this instant: commands take effect in their order.
    while (e < events.size() && events[e].t == t) {
      if (events[e].command >= 0) {
        kind = commands[static_cast<size_t>(events[e].command)].kind;
        ++totals.commands_used;
        switch (kind) {
          case MotorCommandKind::kForward:
            coast_direction = 1;
            break;
          case MotorCommandKind::kBackward:
            coast_direction = -1;
            break;
          case MotorCommandKind::kTurnLeft:
          case MotorCommandKind::kTurnRight:
            coast_direction = 0;
            break;
          case MotorCommandKind::kStop:
            break;
        }
      }
      ++e;
    }
    states.push_back(state);
  }
  return states;
}

}  // namespace

Rigid2d ArcMotion(double distance_m, double dtheta_rad) {
  double sin_term, cos_term;  // sin(d)/d and (1 - cos(d))/d.
  if (std::abs(dtheta_rad) < 1e-4) {
    const double d2 = dtheta_rad * dtheta_rad;
    sin_term = 1.0 - d2 / 6.0;
    cos_term = dtheta_rad * (0.5 - d2 / 24.0);
  } else {
    sin_term = std::sin(dtheta_rad) / dtheta_rad;
    cos_term = (1.0 - std::cos(dtheta_rad)) / dtheta_rad;
  }
  return Rigid2d(distance_m * sin_term, distance_m * cos_term, dtheta_rad);
}

std::string CommandOdometryResult::Summary() const {
  char buffer[256];
  std::snprintf(buffer,
                sizeof(buffer),
                "dead reckoning: %.3f m translation, %.3f rad turned by "
                "command timing, %.3f m rolled in turns (discarded), %.3f m "
                "under stop (discarded), %d commands, %zu poses",
                translation_m,
                commanded_rotation_rad,
                turn_distance_m,
                stop_distance_m,
                commands_used,
                poses.size());
  return buffer;
}

StatusOr<CommandOdometryResult> DeadReckonCommands(
    const std::vector<OdometrySample>& encoder,
    const std::vector<MotorCommand>& commands,
    const CommandOdometryOptions& options) {
  RFS_RETURN_IF_ERROR(options.Validate());
  RFS_RETURN_IF_ERROR(ValidateInputs(encoder, commands));
  WalkTotals totals;
  const std::vector<WalkState> states =
      Walk(encoder, commands, options, {}, totals);
  CommandOdometryResult result;
  result.poses.reserve(states.size());
  for (const WalkState& s : states) {
    result.poses.push_back({s.t, s.odom_T_base});
  }
  result.translation_m = totals.translation_m;
  result.turn_distance_m = totals.turn_distance_m;
  result.stop_distance_m = totals.stop_distance_m;
  result.commanded_rotation_rad = totals.rotation_rad;
  result.commands_used = totals.commands_used;
  return result;
}

std::string DriftCalibrationResult::Summary() const {
  char buffer[384];
  std::snprintf(buffer,
                sizeof(buffer),
                "drift calibration over %d windows (%.2f m travel, %.2f rad "
                "commanded turns): drift_rad_per_m %.6f (%.4f deg/m), "
                "left_turn_scale %.5f, right_turn_scale %.5f; heading residual "
                "rms %.5f rad before, %.5f rad after",
                windows,
                travel_m,
                commanded_turn_rad,
                calibrated.drift_rad_per_m,
                calibrated.drift_rad_per_m * 180.0 / std::numbers::pi,
                calibrated.left_turn_scale,
                calibrated.right_turn_scale,
                rms_residual_before_rad,
                rms_residual_after_rad);
  return buffer;
}

StatusOr<DriftCalibrationResult> CalibrateDrift(
    const std::vector<OdometrySample>& encoder,
    const std::vector<MotorCommand>& commands,
    const std::vector<GroundTruthPose>& ground_truth_base,
    const DriftCalibrationOptions& options) {
  RFS_RETURN_IF_ERROR(options.Validate());
  RFS_RETURN_IF_ERROR(ValidateInputs(encoder, commands));
  if (ground_truth_base.size() < 2) {
    return InvalidArgumentError("need at least 2 ground-truth poses, have " +
                                std::to_string(ground_truth_base.size()));
  }
  for (size_t i = 1; i < ground_truth_base.size(); ++i) {
    if (!(ground_truth_base[i].t > ground_truth_base[i - 1].t)) {
      return InvalidArgumentError("time is not after the previous pose's",
                                  "ground truth pose " + std::to_string(i));
    }
  }
  // Window boundaries on the ground truth, inside the encoder's time span
  // (outside it the travel is unknown).
  const Duration window = Duration::FromSeconds(options.window_s);
  std::vector<size_t> bounds;
  for (size_t i = 0; i < ground_truth_base.size(); ++i) {
    const Time t = ground_truth_base[i].t;
    if (t < encoder.front().t || t > encoder.back().t) continue;
    if (bounds.empty() || t - ground_truth_base[bounds.back()].t >= window) {
      bounds.push_back(i);
    }
  }
  if (bounds.size() < 2) {
    return InvalidArgumentError(
        "the ground truth overlaps the encoder's time span in fewer than 2 "
        "windows of " +
        std::to_string(options.window_s) + " s");
  }
  std::vector<Time> times;
  times.reserve(bounds.size());
  for (size_t b : bounds) times.push_back(ground_truth_base[b].t);
  WalkTotals totals;
  const std::vector<WalkState> states =
      Walk(encoder, commands, options.odometry, times, totals);
  // The walk states at the window times, in order (an encoder sample or a
  // command at the same instant shares the state).
  std::vector<const WalkState*> at;
  at.reserve(times.size());
  {
    size_t k = 0;
    for (const WalkState& s : states) {
      while (k < times.size() && s.t == times[k]) {
        at.push_back(&s);
        ++k;
      }
    }
  }
  const int n = static_cast<int>(bounds.size()) - 1;
  Eigen::MatrixXd a(n, 3);
  Eigen::VectorXd y(n);
  DriftCalibrationResult result;
  for (int w = 0; w < n; ++w) {
    const WalkState& s0 = *at[static_cast<size_t>(w)];
    const WalkState& s1 = *at[static_cast<size_t>(w) + 1];
    const double yaw0 = ground_truth_base[bounds[static_cast<size_t>(w)]]
                            .reference_T_body.yaw_rad();
    const double yaw1 = ground_truth_base[bounds[static_cast<size_t>(w) + 1]]
                            .reference_T_body.yaw_rad();
    y(w) = NormalizeAngle(yaw1 - yaw0);
    a(w, 0) = s1.signed_travel_m - s0.signed_travel_m;
    a(w, 1) = s1.left_turn_rad - s0.left_turn_rad;
    a(w, 2) = -(s1.right_turn_rad - s0.right_turn_rad);
    result.travel_m += std::abs(a(w, 0));
    result.commanded_turn_rad += std::abs(a(w, 1)) + std::abs(a(w, 2));
  }
  const CommandOdometryOptions& in = options.odometry;
  const Eigen::Vector3d before(
      in.drift_rad_per_m, in.left_turn_scale, in.right_turn_scale);
  result.rms_residual_before_rad =
      std::sqrt((a * before - y).squaredNorm() / n);
  if (a.col(0).squaredNorm() < 1e-12) {
    return InvalidArgumentError(
        "the encoder shows no forward or backward travel in the ground "
        "truth's time span: the drift cannot be fitted");
  }
  Eigen::Vector3d x = before;
  if (options.fit_turn_scales) {
    if (a.col(1).squaredNorm() < 1e-12) {
      return InvalidArgumentError(
          "no left turn in the ground truth's time span: its scale cannot be "
          "fitted (set fit_turn_scales off)");
    }
    if (a.col(2).squaredNorm() < 1e-12) {
      return InvalidArgumentError(
          "no right turn in the ground truth's time span: its scale cannot be "
          "fitted (set fit_turn_scales off)");
    }
    Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
    if (qr.rank() < 3) {
      return InvalidArgumentError(
          "travel and turns are confounded in every window (they always "
          "happen together), so drift and turn scales cannot be separated");
    }
    x = qr.solve(y);
  } else {
    const Eigen::VectorXd rest =
        y - a.col(1) * before(1) - a.col(2) * before(2);
    x(0) = a.col(0).dot(rest) / a.col(0).squaredNorm();
  }
  result.calibrated = in;
  result.calibrated.drift_rad_per_m = x(0);
  result.calibrated.left_turn_scale = x(1);
  result.calibrated.right_turn_scale = x(2);
  result.windows = n;
  result.rms_residual_after_rad = std::sqrt((a * x - y).squaredNorm() / n);
  if (!result.calibrated.Validate().ok()) {
    return InvalidArgumentError(
        "the fit gave a turn scale that is not positive (left " +
        std::to_string(x(1)) + ", right " + std::to_string(x(2)) +
        "): the ground truth does not look like this robot's");
  }
  return result;
}

StatusOr<std::vector<OdometryPose>> DeadReckonPoseStream(
    const std::vector<OdometryPose>& stream, const PoseStreamOptions& options) {
  RFS_RETURN_IF_ERROR(options.Validate());
  if (stream.empty()) {
    return InvalidArgumentError("no odometry poses to dead-reckon from");
  }
  std::vector<OdometryPose> out;
  out.reserve(stream.size());
  out.push_back({stream[0].t, Rigid2d::Identity()});
  for (size_t i = 1; i < stream.size(); ++i) {
    if (!(stream[i].t > stream[i - 1].t)) {
      return InvalidArgumentError("time is not after the previous pose's",
                                  "odometry pose " + std::to_string(i));
    }
    const Rigid2d step =
        stream[i - 1].odom_T_base.inverse() * stream[i].odom_T_base;
    const double s =
        step.x() >= 0 ? step.translation().norm() : -step.translation().norm();
    const Rigid2d corrected(step.translation(),
                            step.theta() + options.drift_rad_per_m * s);
    out.push_back({stream[i].t, out.back().odom_T_base * corrected});
  }
  return out;
}

StatusOr<std::vector<OdometryPose>> DeadReckonDifferentialDrive(
    const std::vector<WheelEncoderSample>& samples,
    const DifferentialDriveOptions& options) {
  RFS_RETURN_IF_ERROR(options.Validate());
  if (samples.empty()) {
    return InvalidArgumentError("no wheel encoder samples");
  }
  const double right_m_per_tick =
      2.0 * std::numbers::pi * options.wheel_radius_m / options.ticks_per_turn;
  const double left_m_per_tick = right_m_per_tick * options.left_right_ratio;
  std::vector<OdometryPose> out;
  out.reserve(samples.size());
  out.push_back({samples[0].t, Rigid2d::Identity()});
  for (size_t i = 1; i < samples.size(); ++i) {
    if (!(samples[i].t > samples[i - 1].t)) {
      return InvalidArgumentError("time is not after the previous sample's",
                                  "wheel encoder sample " + std::to_string(i));
    }
    const double dl =
        left_m_per_tick *
        static_cast<double>(samples[i].left_ticks - samples[i - 1].left_ticks);
    const double dr =
        right_m_per_tick * static_cast<double>(samples[i].right_ticks -
                                               samples[i - 1].right_ticks);
    out.push_back({samples[i].t,
                   out.back().odom_T_base *
                       ArcMotion(0.5 * (dl + dr),
                                 (dr - dl) / (2.0 * options.half_axle_m))});
  }
  return out;
}

std::optional<Rigid2d> InterpolatePose(const std::vector<OdometryPose>& poses,
                                       Time t) {
  if (poses.empty() || t < poses.front().t || t > poses.back().t) {
    return std::nullopt;
  }
  const auto it = std::lower_bound(
      poses.begin(), poses.end(), t, [](const OdometryPose& p, Time value) {
        return p.t < value;
      });
  if (it->t == t) return it->odom_T_base;
  const OdometryPose& b = *it;
  const OdometryPose& a = *(it - 1);
  const double f = (t - a.t).seconds() / (b.t - a.t).seconds();
  return Interpolate(a.odom_T_base, b.odom_T_base, f);
}

}  // namespace rfs::slam
