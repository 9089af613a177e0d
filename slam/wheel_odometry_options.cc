// The one description of the dead-reckoning options (core/options.h): the
// ranges Validate() checks, and the names, units and docs a run spec and the
// API's option tables use. The header says why each default is what it is.

#include "slam/wheel_odometry.h"

namespace rfs::slam {

const OptionSchema<CommandOdometryOptions>& CommandOdometryOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<CommandOdometryOptions>();
    s->Add("turn_speed_radps",
           RFS_OPTION_FIELD(turn_speed_radps),
           {.unit = "rad/s",
            .min = 0.01,
            .max = 10,
            .doc = "Commanded on-the-spot turn rate (the paper's robot: 0.46 "
                   "rad/s)."})
        .Add("left_turn_scale",
             RFS_OPTION_FIELD(left_turn_scale),
             {.min = 0.1,
              .max = 10,
              .doc = "True over commanded left-turn rate; raising it makes "
                     "left turns larger."})
        .Add("right_turn_scale",
             RFS_OPTION_FIELD(right_turn_scale),
             {.min = 0.1,
              .max = 10,
              .doc = "True over commanded right-turn rate."})
        .Add("drift_rad_per_m",
             RFS_OPTION_FIELD(drift_rad_per_m),
             {.unit = "rad/m",
              .min = -1,
              .max = 1,
              .doc = "Heading change per metre of travel, counter-clockwise "
                     "positive (the paper's circular drift term; rfsurvey "
                     "calibrate-drift fits it)."})
        .Add("command_latency_s",
             RFS_OPTION_FIELD(command_latency_s),
             {.unit = "s",
              .min = 0,
              .max = 5,
              .doc = "Delay between a command's time stamp and the motion it "
                     "starts; raising it shifts every turn later."})
        .Add("coast_after_stop",
             RFS_OPTION_FIELD(coast_after_stop),
             {.doc = "Encoder distance under stop continues the preceding "
                     "forward or backward motion (off: it is discarded)."});
    return s;
  }();
  return *schema;
}

Status CommandOdometryOptions::Validate() const {
  return Schema().Validate(*this, "CommandOdometryOptions");
}

const OptionSchema<DriftCalibrationOptions>& DriftCalibrationOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<DriftCalibrationOptions>();
    s->Add("fit_turn_scales",
           RFS_OPTION_FIELD(fit_turn_scales),
           {.doc = "Fit the left and right turn scales as well as the drift "
                   "(off: only drift_rad_per_m)."})
        .Add("window_s",
             RFS_OPTION_FIELD(window_s),
             {.unit = "s",
              .min = 0.1,
              .max = 60,
              .doc = "Length of the ground-truth windows, one equation each; "
                     "longer averages more noise but must keep a window's "
                     "turn below 180 degrees."})
        .Include("odometry",
                 RFS_OPTION_FIELD(odometry),
                 CommandOdometryOptions::Schema());
    return s;
  }();
  return *schema;
}

Status DriftCalibrationOptions::Validate() const {
  RFS_RETURN_IF_ERROR(odometry.Validate());
  return Schema().Validate(*this, "DriftCalibrationOptions");
}

const OptionSchema<PoseStreamOptions>& PoseStreamOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<PoseStreamOptions>();
    s->Add("drift_rad_per_m",
           RFS_OPTION_FIELD(drift_rad_per_m),
           {.unit = "rad/m",
            .min = -1,
            .max = 1,
            .doc = "Heading correction per metre of forward travel, "
                   "counter-clockwise positive (0 keeps the stream's shape)."});
    return s;
  }();
  return *schema;
}

Status PoseStreamOptions::Validate() const {
  return Schema().Validate(*this, "PoseStreamOptions");
}

const OptionSchema<DifferentialDriveOptions>&
DifferentialDriveOptions::Schema() {
  // The manifest's sensors.wheels block takes the same ranges.
  static const auto* schema = [] {
    auto* s = new OptionSchema<DifferentialDriveOptions>();
    s->Add("ticks_per_turn",
           RFS_OPTION_FIELD(ticks_per_turn),
           {.min = 1, .max = 1e9, .doc = "Encoder ticks per wheel revolution."})
        .Add("wheel_radius_m",
             RFS_OPTION_FIELD(wheel_radius_m),
             {.unit = "m",
              .min = 0.001,
              .max = 10,
              .doc = "Radius of the right wheel; raising it lengthens every "
                     "step."})
        .Add("half_axle_m",
             RFS_OPTION_FIELD(half_axle_m),
             {.unit = "m",
              .min = 0.001,
              .max = 10,
              .doc = "Half the distance between the wheels; raising it "
                     "shrinks every turn."})
        .Add("left_right_ratio",
             RFS_OPTION_FIELD(left_right_ratio),
             {.min = 0.5,
              .max = 2,
              .doc = "Left wheel radius over the right one."});
    return s;
  }();
  return *schema;
}

Status DifferentialDriveOptions::Validate() const {
  return Schema().Validate(*this, "DifferentialDriveOptions");
}

}  // namespace rfs::slam
