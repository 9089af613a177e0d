#include "sim/robot.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <string>
#include <tuple>

#include "core/angle.h"
#include "sim/internal/random.h"

namespace rfs::sim {
namespace {

using Eigen::Vector2d;

// What the navigator makes of one subsampled depth image.
struct Obstacles {
  int near_left = 0;  // Obstacle points nearer than obstacle_distance_m.
  int near_right = 0;
  int within_clear_left = 0;  // Nearer than clear_distance_m.
  int within_clear_right = 0;
};

Obstacles Analyse(const DepthImage& depth,
                  const PinholeCamera& camera,
                  double camera_height_m,
                  const NavigatorOptions& o) {
  Obstacles out;
  for (int v = 0; v < depth.height_px; ++v) {
    const double yn = (v - camera.cy) / camera.fy;
    for (int u = 0; u < depth.width_px; ++u) {
      const uint16_t units = depth.at(u, v);
      if (units == 0) continue;
      const double z = units * depth.scale_m_per_unit;
      const double height = camera_height_m - yn * z;
      if (height < o.min_obstacle_height_m || height > o.max_obstacle_height_m)
        continue;
      const bool left = u < depth.width_px / 2;
      if (z < o.obstacle_distance_m) ++(left ? out.near_left : out.near_right);
      if (z < o.clear_distance_m)
        ++(left ? out.within_clear_left : out.within_clear_right);
    }
  }
  return out;
}

bool Positive(double v) { return v > 0 && std::isfinite(v); }

}  // namespace

Status RobotOptions::Validate() const {
  auto bad = [](const char* field, const char* why) {
    return InvalidArgumentError(why, std::string("robot.") + field);
  };
  if (!(Positive(forward_speed_mps) && forward_speed_mps <= 3))
    return bad("forward_speed_mps", "must be within (0, 3] m/s");
  if (!(Positive(backward_speed_mps) && backward_speed_mps <= 3))
    return bad("backward_speed_mps", "must be within (0, 3] m/s");
  if (!(Positive(turn_speed_radps) && turn_speed_radps <= 6))
    return bad("turn_speed_radps", "must be within (0, 6] rad/s");
  if (!(speed_jitter_fraction >= 0 && speed_jitter_fraction <= 0.3))
    return bad("speed_jitter_fraction", "must be within [0, 0.3]");
  if (!(turn_jitter_fraction >= 0 && turn_jitter_fraction <= 0.3))
    return bad("turn_jitter_fraction", "must be within [0, 0.3]");
  if (!(std::abs(straight_yaw_rate_radps) <= 0.1))
    return bad("straight_yaw_rate_radps", "must be within [-0.1, 0.1] rad/s");
  if (!(left_turn_gain >= 0.5 && left_turn_gain <= 1.5))
    return bad("left_turn_gain", "must be within [0.5, 1.5]");
  if (!(right_turn_gain >= 0.5 && right_turn_gain <= 1.5))
    return bad("right_turn_gain", "must be within [0.5, 1.5]");
  if (!(actuation_latency_s >= 0 && actuation_latency_s <= 2))
    return bad("actuation_latency_s", "must be within [0, 2] s");
  if (!(Positive(radius_m) && radius_m <= 1.5))
    return bad("radius_m", "must be within (0, 1.5] m");
  if (!(physics_step_s >= 0.001 && physics_step_s <= 0.05))
    return bad("physics_step_s", "must be within [0.001, 0.05] s");
  return Status::Ok();
}

Status NavigatorOptions::Validate() const {
  auto bad = [](const char* field, const char* why) {
    return InvalidArgumentError(why, std::string("navigator.") + field);
  };
  if (depth_width_px < 2 || depth_width_px > 640 || depth_width_px % 2 != 0)
    return bad("depth_width_px", "must be even and within [2, 640]");
  if (depth_height_px < 1 || depth_height_px > 480)
    return bad("depth_height_px", "must be within [1, 480]");
  if (!(control_period_s >= 0.01 && control_period_s <= 1))
    return bad("control_period_s", "must be within [0.01, 1] s");
  if (!(Positive(obstacle_distance_m) && obstacle_distance_m <= 5))
    return bad("obstacle_distance_m", "must be within (0, 5] m");
  if (!(clear_distance_m >= obstacle_distance_m && clear_distance_m <= 5.5))
    return bad("clear_distance_m",
               "must be within [obstacle_distance_m, 5.5] m");
  if (!(min_obstacle_height_m >= 0 &&
        min_obstacle_height_m < max_obstacle_height_m))
    return bad("min_obstacle_height_m",
               "must be >= 0 and below max_obstacle_height_m");
  if (min_obstacle_pixels < 1)
    return bad("min_obstacle_pixels", "must be at least 1");
  if (!(corner_turn_rad >= 0 && corner_turn_rad <= 2 * std::numbers::pi))
    return bad("corner_turn_rad", "must be within [0, 2 pi]");
  if (!(avoid_turn_rad >= 0 && avoid_turn_rad <= std::numbers::pi))
    return bad("avoid_turn_rad", "must be within [0, pi]");
  if (preferred_turns.empty())
    return bad("preferred_turns", "must not be empty");
  if (!(backup_s >= 0 && backup_s <= 10))
    return bad("backup_s", "must be within [0, 10] s");
  return Status::Ok();
}

Status DriveOptions::Validate() const {
  RFS_RETURN_IF_ERROR(robot.Validate());
  RFS_RETURN_IF_ERROR(navigator.Validate());
  RFS_RETURN_IF_ERROR(encoder.Validate());
  if (!(odometry_rate_hz >= 1 && odometry_rate_hz <= 1000))
    return InvalidArgumentError("must be within [1, 1000] Hz",
                                "odometry_rate_hz");
  if (navigator.control_period_s < robot.physics_step_s)
    return InvalidArgumentError("must not be shorter than robot.physics_step_s",
                                "navigator.control_period_s");
  return Status::Ok();
}

namespace {

// The reactive navigator's state machine.
class Navigator {
 public:
  explicit Navigator(const NavigatorOptions& o, double turn_speed_radps)
      : o_(o), turn_speed_radps_(turn_speed_radps) {}

  MotorCommandKind Decide(const Obstacles& obs, DriveResult& stats) {
    const int k = o_.min_obstacle_pixels;
    const bool blocked_left = obs.near_left >= k;
    const bool blocked_right = obs.near_right >= k;
    // A wall across the view reaches one half first: count the other half as
    // blocked too when it is within the clear distance.
    const bool ahead = (blocked_left && obs.within_clear_right >= k) ||
                       (blocked_right && obs.within_clear_left >= k);
    const bool clear = obs.within_clear_left < k && obs.within_clear_right < k;
    switch (mode_) {
      case Mode::kForward:
        if (ahead) {
          StartTurn(
              o_.preferred_turns[preference_++ % o_.preferred_turns.size()],
              o_.corner_turn_rad);
          ++stats.corner_turns;
        } else if (blocked_left || blocked_right) {
          StartTurn(blocked_left ? TurnDirection::kRight : TurnDirection::kLeft,
                    o_.avoid_turn_rad);
          ++stats.avoidance_turns;
        } else {
          return MotorCommandKind::kForward;
        }
        break;
      case Mode::kTurn:
        if (turned_rad_ >= required_rad_ && clear) {
          mode_ = Mode::kForward;
          return MotorCommandKind::kForward;
        }
        if (turned_rad_ > required_rad_ + 2 * std::numbers::pi) {
          mode_ = Mode::kBackup;
          backup_left_s_ = o_.backup_s;
          ++stats.backups;
        }
        break;
      case Mode::kBackup:
        if (backup_left_s_ <= 0) StartTurn(direction_, o_.corner_turn_rad);
        break;
    }
    if (mode_ == Mode::kBackup) {
      backup_left_s_ -= o_.control_period_s;
      return MotorCommandKind::kBackward;
    }
    // The robot's only sense of rotation: commanded time at nominal speed.
    turned_rad_ += turn_speed_radps_ * o_.control_period_s;
    return direction_ == TurnDirection::kLeft ? MotorCommandKind::kTurnLeft
                                              : MotorCommandKind::kTurnRight;
  }

 private:
  enum class Mode { kForward, kTurn, kBackup };
  void StartTurn(TurnDirection d, double required_rad) {
    mode_ = Mode::kTurn;
    direction_ = d;
    required_rad_ = required_rad;
    turned_rad_ = 0;
  }

  const NavigatorOptions& o_;
  const double turn_speed_radps_;
  Mode mode_ = Mode::kForward;
  TurnDirection direction_ = TurnDirection::kLeft;
  double required_rad_ = 0;
  double turned_rad_ = 0;
  double backup_left_s_ = 0;
  size_t preference_ = 0;
};

// Follows waypoints with the four commands, steering on the true pose.
class RouteFollower {
 public:
  explicit RouteFollower(const std::vector<Vector2d>& route) : route_(route) {}

  MotorCommandKind Decide(const Rigid2d& pose, MotorCommandKind current) {
    while (next_ < route_.size() &&
           (route_[next_] - pose.translation()).norm() < kReachedM) {
      ++next_;
    }
    if (next_ >= route_.size()) return MotorCommandKind::kStop;
    const Vector2d d = route_[next_] - pose.translation();
    const double error =
        NormalizeAngle(std::atan2(d.y(), d.x()) - pose.theta());
    // Hysteresis: start turning past 6 deg, keep turning until within 1 deg.
    const bool turning = current == MotorCommandKind::kTurnLeft ||
                         current == MotorCommandKind::kTurnRight;
    const double limit = turning ? DegToRad(1.0) : DegToRad(6.0);
    if (std::abs(error) > limit)
      return error > 0 ? MotorCommandKind::kTurnLeft
                       : MotorCommandKind::kTurnRight;
    return MotorCommandKind::kForward;
  }

 private:
  static constexpr double kReachedM = 0.3;
  const std::vector<Vector2d>& route_;
  size_t next_ = 0;
};

struct Actuation {
  int64_t effective_step = 0;
  MotorCommandKind kind = MotorCommandKind::kStop;
  double factor = 1;
};

}  // namespace

StatusOr<DriveResult> SimulateDrive(const World& world,
                                    const RgbdRenderer& sensor,
                                    const DriveOptions& options,
                                    double duration_s,
                                    Time start,
                                    uint64_t seed) {
  RFS_RETURN_IF_ERROR(options.Validate());
  if (!(duration_s > 0 && duration_s <= 24 * 3600))
    return InvalidArgumentError("must be within (0, 86400] s", "duration_s");
  if (options.mode == NavigationMode::kScripted &&
      world.robot_route_m.size() < 2)
    return InvalidArgumentError("the world has no scripted robot route",
                                "navigation");
  const RobotOptions& ro = options.robot;
  const NavigatorOptions& no = options.navigator;
  const double dt = ro.physics_step_s;
  const int64_t steps =
      static_cast<int64_t>(std::floor(duration_s / dt + 1e-9));
  const int64_t control_every =
      std::max<int64_t>(1, std::llround(no.control_period_s / dt));
  const int64_t latency_steps = std::llround(ro.actuation_latency_s / dt);
  const double odometry_period_s = 1.0 / options.odometry_rate_hz;
  const PinholeCamera nav_camera = ScaleCamera(
      sensor.options().depth, no.depth_width_px, no.depth_height_px);
  const double depth_height_m = sensor.options().camera_height_m -
                                sensor.options().depth_origin_in_camera_m.y();

  internal::Rng motion_rng(internal::StreamSeed(seed, "motion"));
  WheelEncoderModel encoder(options.encoder,
                            internal::StreamSeed(seed, "encoder"));
  Navigator navigator(no, ro.turn_speed_radps);
  RouteFollower follower(world.robot_route_m);

  DriveResult result;
  result.truth.reserve(static_cast<size_t>(steps) + 1);
  Rigid2d pose = world.building_T_start;
  MotorCommandKind issued = MotorCommandKind::kStop;
  std::deque<Actuation> pending;
  Actuation active;
  bool was_blocked = false;
  int64_t odometry_index = 0;
  auto t_of = [&](int64_t step) {
    return start + Duration::FromNs(std::llround(step * dt * 1e9));
  };

  for (int64_t step = 0; step <= steps; ++step) {
    const Time t = t_of(step);
    result.truth.push_back({t, pose, result.distance_m});
    while (odometry_index * odometry_period_s <= step * dt + 1e-9) {
      const Time to =
          start + Duration::FromSeconds(odometry_index * odometry_period_s);
      result.odometry.push_back({to, encoder.reading_m()});
      ++odometry_index;
    }
    if (step == steps) break;
    if (step % control_every == 0) {
      MotorCommandKind next = MotorCommandKind::kStop;
      if (options.mode == NavigationMode::kScripted) {
        next = follower.Decide(pose, issued);
      } else {
        const DepthImage depth = sensor.RenderDepthWith(
            nav_camera,
            pose,
            internal::StreamSeed(
                seed, "nav-depth", static_cast<uint64_t>(step)));
        next = navigator.Decide(Analyse(depth, nav_camera, depth_height_m, no),
                                result);
      }
      if (next != issued) {
        issued = next;
        result.commands.push_back({t, next});
        const bool turn = next == MotorCommandKind::kTurnLeft ||
                          next == MotorCommandKind::kTurnRight;
        const double jitter =
            turn ? ro.turn_jitter_fraction : ro.speed_jitter_fraction;
        pending.push_back(
            {step + latency_steps, next, 1 + jitter * motion_rng.Normal()});
      }
    }
    while (!pending.empty() && pending.front().effective_step <= step) {
      active = pending.front();
      pending.pop_front();
    }
    double v = 0;
    double w = 0;
    switch (active.kind) {
      case MotorCommandKind::kForward:
        v = ro.forward_speed_mps * active.factor;
        w = ro.straight_yaw_rate_radps;
        break;
      case MotorCommandKind::kBackward:
        v = -ro.backward_speed_mps * active.factor;
        w = -ro.straight_yaw_rate_radps;
        break;
      case MotorCommandKind::kTurnLeft:
        w = ro.turn_speed_radps * ro.left_turn_gain * active.factor;
        break;
      case MotorCommandKind::kTurnRight:
        w = -ro.turn_speed_radps * ro.right_turn_gain * active.factor;
        break;
      case MotorCommandKind::kStop:
        break;
    }
    const double theta_mid = pose.theta() + 0.5 * w * dt;
    const Vector2d moved =
        pose.translation() +
        v * dt * Vector2d(std::cos(theta_mid), std::sin(theta_mid));
    bool blocked = false;
    if (v != 0 && ClearanceM(world, moved) < ro.radius_m) blocked = true;
    if (blocked && !was_blocked) ++result.collisions;
    was_blocked = blocked;
    const double travelled = blocked ? 0.0 : std::abs(v) * dt;
    pose = Rigid2d(blocked ? pose.translation() : moved, pose.theta() + w * dt);
    result.distance_m += travelled;
    encoder.Advance(travelled);
  }
  if (issued != MotorCommandKind::kStop)
    result.commands.push_back({t_of(steps), MotorCommandKind::kStop});
  return result;
}

namespace {

// The samples around t and how far between them t lies (clamped at the
// ends: the same sample twice).
std::tuple<const TruthSample*, const TruthSample*, double> Bracket(
    const std::vector<TruthSample>& truth, Time t) {
  if (t <= truth.front().t) return {&truth.front(), &truth.front(), 0.0};
  if (t >= truth.back().t) return {&truth.back(), &truth.back(), 0.0};
  const auto it = std::lower_bound(
      truth.begin(), truth.end(), t, [](const TruthSample& s, Time x) {
        return s.t < x;
      });
  const TruthSample& b = *it;
  const TruthSample& a = *(it - 1);
  return {&a, &b, (t - a.t).seconds() / std::max(1e-12, (b.t - a.t).seconds())};
}

}  // namespace

Rigid2d InterpolatePose(const std::vector<TruthSample>& truth, Time t) {
  const auto [a, b, f] = Bracket(truth, t);
  if (a == b) return a->building_T_base;
  return Interpolate(a->building_T_base, b->building_T_base, f);
}

double InterpolateHeight(const std::vector<TruthSample>& truth, Time t) {
  const auto [a, b, f] = Bracket(truth, t);
  return a->z_m + f * (b->z_m - a->z_m);
}

}  // namespace rfs::sim
