#ifndef RFS_SLAM_VARIANT_OPTIONS_H_
#define RFS_SLAM_VARIANT_OPTIONS_H_

#include <cstdint>
#include <string>

#include "core/options.h"
#include "slam/dpslam.h"
#include "slam/graph_slam.h"
#include "slam/online_stage.h"
#include "slam/pose_graph/qr_registration.h"
#include "slam/qr_detection.h"
#include "slam/qr_pose.h"
#include "slam/rgbd_tracking.h"
#include "slam/wheel_odometry.h"

namespace rfs::slam {

// The options each SLAM variant offers, described once (core/options.h): a
// run spec's "options" are read into these structs, the API's option tables
// and the stored effective options are written from them. Most Include their
// algorithms' own descriptions (X::Schema(), slam/*_options.cc): adding an
// option to an algorithm is one Add() line there.

// `odometry`: dead reckoning from the first odometry the survey has.
struct DeadReckoningVariantOptions {
  // "auto", "commands", "odometry_pose" or "wheel_encoders".
  std::string source = "auto";
  // turn_speed_radps 0 takes the manifest's; drift_rad_per_m also corrects a
  // pose stream.
  CommandOdometryOptions commands = [] {
    CommandOdometryOptions o;
    o.turn_speed_radps = 0;
    return o;
  }();
};
const OptionSchema<DeadReckoningVariantOptions>& DeadReckoningOptionSchema();

// `odometry+bearing`: the online stage's own options.
const OptionSchema<OnlineStageOptions>& OnlineStageOptionSchema();

// `rgbd`.
struct RgbdVariantOptions {
  RgbdTrackingOptions tracking = [] {
    RgbdTrackingOptions o;
    o.cloud.max_voxels = 200000;
    return o;
  }();
  // A step whose vision fails takes the wheel odometry's increment.
  bool odometry_fallback = true;
};
const OptionSchema<RgbdVariantOptions>& RgbdOptionSchema();

// What the scan-matching variants (dpslam, graph) run on.
struct ScanInputOptions {
  std::string motion = "odometry+bearing";  // Or "odometry".
  std::string scans = "auto";               // "depth" or "laser".
};

// `dpslam`. Options marked input_default take the scan source's value
// (LaserLogDpSlamOptions or DepthSurveyDpSlamOptions) at kInputDefault; the
// variant applies the values over that source's defaults.
struct DpSlamVariantOptions {
  ScanInputOptions input;
  DpSlamOptions dpslam = DepthSurveyDpSlamOptions();
};
const OptionSchema<DpSlamVariantOptions>& DpSlamOptionSchema();

// `graph`, likewise over GraphSlamOptions (laser) or
// DepthSurveyGraphSlamOptions.
struct GraphVariantOptions {
  ScanInputOptions input;
  GraphSlamOptions graph;
};
const OptionSchema<GraphVariantOptions>& GraphOptionSchema();

// What every `+qr` variant adds to its base's options.
struct QrVariantOptions {
  // The run whose trajectory is registered; 0 runs the base variant first.
  int64_t source_run = 0;
  QrScheduleOptions schedule;
  // Off: no 2x upscaled retry when nothing decodes (detection's
  // upscale_factors emptied).
  bool upscale = true;
  QrDetectionOptions detection;
  // The variant seeds it from the run's seed.
  QrPoseOptions pose;
  QrRegistrationOptions registration;
  bool use_start_pose = true;
};
const OptionSchema<QrVariantOptions>& QrOptionSchema();

}  // namespace rfs::slam

#endif  // RFS_SLAM_VARIANT_OPTIONS_H_
