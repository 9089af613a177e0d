#ifndef RFS_SIM_ROBOT_H_
#define RFS_SIM_ROBOT_H_

#include <cstdint>
#include <numbers>
#include <vector>

#include "core/records.h"
#include "core/rigid.h"
#include "core/status.h"
#include "core/time.h"
#include "sim/encoder.h"
#include "sim/rgbd_renderer.h"
#include "sim/world.h"

namespace rfs::sim {

enum class TurnDirection { kLeft, kRight };

// The wheelchair base (paper section II-B): four motion commands at fixed
// speeds, and the ways the real base departs from them. The robot knows its
// rotation only from command timing at the nominal turn speed, so every
// departure below becomes dead-reckoning drift.
struct RobotOptions {
  double forward_speed_mps = 0.23;
  double backward_speed_mps = 0.15;
  double turn_speed_radps = 0.46;  // On the spot.
  // Std of a random factor on the speed, drawn for each command.
  double speed_jitter_fraction = 0.02;
  double turn_jitter_fraction = 0.02;
  // True yaw rate while driving straight, counter-clockwise positive: the base
  // veers left, so odometry that assumes straight lines drifts to the right of
  // the truth, as the paper's did. Raising it makes the drift faster.
  double straight_yaw_rate_radps = 0.0015;
  // True over commanded turn rate, per direction. Left above 1 and right below
  // 1 also drift dead reckoning to the right.
  double left_turn_gain = 1.01;
  double right_turn_gain = 0.99;
  // Delay between a command and the motion it starts.
  double actuation_latency_s = 0.1;
  // The base's footprint for collisions, a circle around the base centre.
  double radius_m = 0.35;
  // Integration step; lowering it costs time and changes nothing visible.
  double physics_step_s = 0.01;

  Status Validate() const;
};

// The paper's reactive navigation: the depth image is subsampled to 80x30; an
// obstacle nearer than obstacle_distance_m in the left (right) half makes the
// robot turn right (left) on the spot until both halves are clear; when both
// halves are blocked it turns in its preferred direction ("mouse in a maze"
// wall following), at least corner_turn_rad by command timing. A full turn
// without finding a way out makes it back up.
struct NavigatorOptions {
  int depth_width_px = 80;
  int depth_height_px = 30;
  double control_period_s = 0.1;  // How often it looks and decides.
  // Raising it keeps the robot farther from walls and makes it turn earlier.
  double obstacle_distance_m = 1.0;
  // A turn ends when no obstacle is nearer than this in either half; raising
  // it makes turns longer and paths straighter.
  double clear_distance_m = 1.3;
  // Depth points count as obstacles between these heights (not the floor,
  // not the ceiling).
  double min_obstacle_height_m = 0.1;
  double max_obstacle_height_m = 1.8;
  // Points an image half needs to count as blocked (ignores lone noisy ones).
  int min_obstacle_pixels = 2;
  double corner_turn_rad = 0.5 * std::numbers::pi;
  // Least rotation away from a one-sided obstacle.
  double avoid_turn_rad = 0.1;
  // Preferred directions, used in turn at successive two-sided blocks.
  std::vector<TurnDirection> preferred_turns = {TurnDirection::kLeft};
  double backup_s = 2.0;

  Status Validate() const;
};

enum class NavigationMode {
  kAutonomous,  // The reactive navigator above.
  // Follows World::robot_route_m with the four commands, steering on the true
  // pose (an oracle: for repeatable test routes, not a robot behaviour).
  kScripted,
};

struct DriveOptions {
  RobotOptions robot;
  NavigatorOptions navigator;
  EncoderOptions encoder;
  NavigationMode mode = NavigationMode::kAutonomous;
  double odometry_rate_hz = 20;  // Encoder samples per second.

  Status Validate() const;
};

// The true pose of the base and its cumulative path length.
struct TruthSample {
  Time t;
  Rigid2d building_T_base;
  double distance_m = 0;
  // Height of the base above the ground floor (campus worlds: its floor's
  // height, or between two on stairs); 0 on one floor.
  double z_m = 0;
};

struct DriveResult {
  std::vector<MotorCommand> commands;    // As issued, ending with a stop.
  std::vector<OdometrySample> odometry;  // The encoder.
  std::vector<TruthSample> truth;        // Every physics step.
  double distance_m = 0;                 // True path length.
  int collisions = 0;       // Times a wall stopped the base (0 when sound).
  int corner_turns = 0;     // Two-sided blocks.
  int avoidance_turns = 0;  // One-sided blocks.
  int backups = 0;
};

// Drives the robot through `world` for duration_s from `start`, the navigator
// looking through `sensor`'s depth camera. Deterministic in `seed`.
// InvalidArgument naming the field when options are bad.
StatusOr<DriveResult> SimulateDrive(const World& world,
                                    const RgbdRenderer& sensor,
                                    const DriveOptions& options,
                                    double duration_s,
                                    Time start,
                                    uint64_t seed);

// The true pose at t, interpolated between samples (clamped at the ends).
// `truth` must be non-empty and sorted by time.
Rigid2d InterpolatePose(const std::vector<TruthSample>& truth, Time t);
// The same for the height z_m.
double InterpolateHeight(const std::vector<TruthSample>& truth, Time t);

}  // namespace rfs::sim

#endif  // RFS_SIM_ROBOT_H_
