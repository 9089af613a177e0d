#ifndef RFS_SLAM_WHEEL_ODOMETRY_H_
#define RFS_SLAM_WHEEL_ODOMETRY_H_

#include <optional>
#include <string>
#include <vector>

#include "core/options.h"
#include "core/records.h"
#include "core/rigid.h"
#include "core/status.h"
#include "core/time.h"

namespace rfs::slam {

// The motion along a circular arc of signed length `distance_m` over which
// the heading turns by `dtheta_rad`, in the frame of its start: exact for any
// curvature (a straight segment when dtheta is 0, a turn on the spot when the
// distance is 0).
Rigid2d ArcMotion(double distance_m, double dtheta_rad);

// Dead reckoning of the paper's wheelchair (section III-A): translation from
// the single front-wheel encoder, rotation from motor-command timing.
//
// The encoder measures distance rolled, never direction or rotation, so:
//  - under "forward" the encoder distance moves the base forward, under
//    "backward" backward;
//  - under "left"/"right" the base turns on the spot at the commanded rate
//    (times a calibrated scale) for as long as the command is in force. The
//    front wheel still rolls during such a turn (it sits off the rotation
//    centre and sweeps a circle around it), but that distance is not a
//    translation of the base: it is DISCARDED and only counted in the
//    result's summary (`turn_distance_m`);
//  - under "stop" the wheelchair coasts: distance rolled right after a forward
//    or backward command continues that motion; after a turn it is discarded
//    like turn distance.
// The drift compensation of the paper is a circular rotation term per metre:
// every metre of translation also turns the heading by drift_rad_per_m, the
// base following a circular arc (ArcMotion), as the real base does when one
// side runs faster.
struct CommandOdometryOptions {
  // The commanded on-the-spot turn rate (paper: 0.46 rad/s).
  double turn_speed_radps = 0.46;
  // True over commanded turn rate, per direction (calibrated by
  // CalibrateDrift). Raising one makes that direction's turns larger.
  double left_turn_scale = 1.0;
  double right_turn_scale = 1.0;
  // Heading change per metre of signed travel, counter-clockwise positive: a
  // base that veers left while driving straight has a positive value (its
  // uncorrected odometry drifts to the right of the truth, as the paper's
  // did). 0 disables the compensation; CalibrateDrift fits it.
  double drift_rad_per_m = 0.0;
  // Delay between a command's time stamp and the motion it starts. Raising it
  // shifts every turn and direction change later.
  double command_latency_s = 0.0;
  // Whether encoder distance under "stop" continues the preceding forward or
  // backward motion (coasting). Off: it is discarded.
  bool coast_after_stop = true;

  // The options with their ranges (wheel_odometry_options.cc).
  static const OptionSchema<CommandOdometryOptions>& Schema();
  // InvalidArgument naming the field and the bad value
  // ("CommandOdometryOptions.turn_speed_radps").
  Status Validate() const;
};

// Where the encoder distance went, for the summary.
struct CommandOdometryResult {
  // odom_T_base at every encoder sample and every (latency-shifted) command
  // change, in time order, starting at the identity.
  std::vector<OdometryPose> poses;
  double translation_m = 0;           // Signed-travel magnitude applied.
  double turn_distance_m = 0;         // Rolled during turns: discarded.
  double stop_distance_m = 0;         // Rolled under stop and not coasting.
  double commanded_rotation_rad = 0;  // Sum of |turn| applied.
  int commands_used = 0;

  // "dead reckoning: 42.1 m translation, 12.3 rad turned, 1.2 m rolled in
  // turns (discarded), 0.1 m under stop, 512 poses".
  std::string Summary() const;
};

// Dead-reckons the base from the cumulative encoder and the motor commands.
// Encoder distance between samples is interpolated linearly in time, so a
// command change between two samples splits the distance proportionally.
// Commands before the first encoder sample and after the last one still turn
// the base (rotation needs no encoder). Errors: InvalidArgument when the
// options are bad, the encoder is empty, a time does not increase, or the
// cumulative distance decreases or is not finite.
StatusOr<CommandOdometryResult> DeadReckonCommands(
    const std::vector<OdometrySample>& encoder,
    const std::vector<MotorCommand>& commands,
    const CommandOdometryOptions& options = {});

// Least-squares calibration of the drift term (and optionally the turn-rate
// scales) against a ground-truth trajectory of the base. The ground truth is
// cut into windows of at least window_s; over each window the heading change
// of the ground truth must equal
//   drift_rad_per_m * s + left_turn_scale * a_left - right_turn_scale * a_right
// where s is the signed encoder travel and a_left, a_right the commanded turn
// angles (turn speed times time) in the window, computed exactly as
// DeadReckonCommands does. The unknowns enter linearly, so the fit is one
// linear least-squares solve (column-pivoted Householder QR).
struct DriftCalibrationOptions {
  // Turn speed, latency and coasting used to compute s and a; the fitted
  // fields start from these values when not fitted.
  CommandOdometryOptions odometry;
  // Fit left and right turn scales as well as the drift. Off: only
  // drift_rad_per_m is fitted, the scales stay as given.
  bool fit_turn_scales = true;
  // Window length. Raising it averages more ground-truth noise per equation
  // but must keep each window's true heading change below pi (0.46 rad/s
  // turns allow up to 6 s).
  double window_s = 1.0;

  // Every option, the odometry's under "odometry.".
  static const OptionSchema<DriftCalibrationOptions>& Schema();
  Status Validate() const;
};

struct DriftCalibrationResult {
  // The odometry options with the fitted values in place.
  CommandOdometryOptions calibrated;
  int windows = 0;
  double travel_m = 0;            // |s| summed over the windows.
  double commanded_turn_rad = 0;  // |a| summed over the windows.
  // RMS heading residual per window before (with the input options) and after
  // the fit.
  double rms_residual_before_rad = 0;
  double rms_residual_after_rad = 0;

  std::string Summary() const;
};

// Errors: InvalidArgument for bad options or inputs (as DeadReckonCommands),
// fewer than 2 ground-truth poses, or data that cannot determine the unknowns
// (no travel for the drift, no left or right turns when fitting their scales:
// the message names what is missing).
StatusOr<DriftCalibrationResult> CalibrateDrift(
    const std::vector<OdometrySample>& encoder,
    const std::vector<MotorCommand>& commands,
    const std::vector<GroundTruthPose>& ground_truth_base,
    const DriftCalibrationOptions& options = {});

// Dead reckoning from a stream of full planar odometry poses
// (odometry_pose.csv): the relative motions between consecutive poses are
// chained from the identity, each one's heading corrected by drift_rad_per_m
// times its signed forward travel (the same compensation as above; 0 leaves
// the stream's shape unchanged and only re-bases it).
struct PoseStreamOptions {
  double drift_rad_per_m = 0.0;
  static const OptionSchema<PoseStreamOptions>& Schema();
  Status Validate() const;
};
// Errors: InvalidArgument for an empty stream, times that do not increase, or
// bad options.
StatusOr<std::vector<OdometryPose>> DeadReckonPoseStream(
    const std::vector<OdometryPose>& stream,
    const PoseStreamOptions& options = {});

// A differential-drive base's two wheel encoders (the tinySLAM logs):
// wheel distances d = 2 pi r ticks / ticks_per_turn, forward travel
// (d_left + d_right) / 2 and heading change (d_right - d_left) / (2 R) per
// sample step, integrated along circular arcs (tinySLAM's own
// ts_iterative_map_building uses the same v and psi but a straight step at
// the old heading; the difference is second order in the step).
struct DifferentialDriveOptions {
  double ticks_per_turn = 2000;   // test_loop_closing.c: inc = 2000.
  double wheel_radius_m = 0.077;  // r, of the right wheel.
  double half_axle_m = 0.165;     // R, half the distance between the wheels.
  // Left wheel radius over right (the manifest's left_right_ratio): the left
  // wheel's radius is wheel_radius_m times this.
  double left_right_ratio = 1.0;
  // The ranges of the manifest's sensors.wheels block.
  static const OptionSchema<DifferentialDriveOptions>& Schema();
  Status Validate() const;
};
// Poses odom_T_base at every sample, from the identity. Errors:
// InvalidArgument for an empty stream, times that do not increase, or bad
// options.
StatusOr<std::vector<OdometryPose>> DeadReckonDifferentialDrive(
    const std::vector<WheelEncoderSample>& samples,
    const DifferentialDriveOptions& options = {});

// The pose of a time-ordered pose stream at t, interpolated between the two
// samples around it (Interpolate on Rigid2d); nullopt outside the stream's
// time span or for an empty stream.
std::optional<Rigid2d> InterpolatePose(const std::vector<OdometryPose>& poses,
                                       Time t);

}  // namespace rfs::slam

#endif  // RFS_SLAM_WHEEL_ODOMETRY_H_
