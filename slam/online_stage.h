#ifndef RFS_SLAM_ONLINE_STAGE_H_
#define RFS_SLAM_ONLINE_STAGE_H_

#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/camera.h"
#include "core/options.h"
#include "core/progress.h"
#include "core/records.h"
#include "core/rigid.h"
#include "core/status.h"
#include "core/time.h"
#include "slam/horizon_scan.h"
#include "slam/tinyslam.h"
#include "slam/visual_rotation.h"
#include "slam/wheel_odometry.h"

namespace rfs::slam {

// The paper's online stage (Mirowski et al., TePRA 2012, sections III-A and
// III-B), variant `odometry+bearing`: the robot's translation comes from the
// front-wheel encoder, and its bearing from one of three sources at every
// RGB-D frame:
//  - tinySLAM on the depth horizon scan when the scan sees an obstacle
//    nearer than 5 m (corridors, rooms): the heading of the pose tinySLAM's
//    Monte-Carlo search finds around the odometry prediction;
//  - visual rotation (Grimes and LeCun) between the previous and this RGB
//    image when nothing is within 5 m (open halls, where a 5.5 m depth scan
//    has nothing to match);
//  - the motor-command timing of the wheel odometry when visual rotation
//    refuses (too few agreeing tracks).
// Each step moves the base along the circular arc of the encoder's signed
// travel whose heading change is the chosen source's. tinySLAM runs as its
// own SLAM on every horizon scan (its map drawn at its own poses); where
// another source steers, tinySLAM's pose follows that step, so the output's
// heading is tinySLAM's heading throughout and its map is ready when the
// robot comes back near obstacles.
//
// The stage streams: frames are asked for one at a time, in order, through a
// FrameLoader, and only the previous RGB image and the map are kept.

// Which source gave a step's heading change.
enum class BearingSource { kVisual, kTinySlam, kOdometry };
// "visual", "tinyslam", "odometry".
std::string_view BearingSourceName(BearingSource source);

// The RGB-D sensor as the survey's manifest describes it (sensors.rgbd).
struct OnlineSensors {
  PinholeCamera rgb_camera;
  PinholeCamera depth_camera;
  // Metres per unit of the 16-bit depth images (manifest
  // depth_scale_m_per_unit).
  double depth_scale_m_per_unit = 0.001;
  // The RGB optical frame on the base, and the depth optical frame in the
  // RGB one (identity when depth is registered to RGB). Visual rotation
  // takes the yaw about the RGB camera's vertical axis as the base's, which
  // holds for the level camera of the paper's robot.
  Rigid3d base_T_camera;
  Rigid3d camera_T_depth;

  Rigid3d base_T_depth() const { return base_T_camera * camera_T_depth; }
  // InvalidArgument naming the field ("rgb_camera.fx", ...).
  Status Validate() const;
};

// tinySLAM's options for depth horizon scans: the original's defaults except
// where a Kinect scan differs from a Hokuyo one (see the comments in
// OnlineStageOptions::tinyslam).
TinySlamOptions OnlineTinySlamDefaults();
// Visual rotation's options for the online stage (see
// OnlineStageOptions::visual).
VisualRotationOptions OnlineVisualDefaults();

struct OnlineStageOptions {
  // Dead reckoning from encoder and command timing. The job runner fills
  // turn_speed_radps from the manifest's motion block (as calibrate-drift
  // does), and drift_rad_per_m / turn scales from a calibration if there is
  // one; only the `odometry` bearing source uses the rotation part.
  CommandOdometryOptions odometry;
  // OnlineVisualDefaults(): histogram bins of 0.05 degrees instead of 0.1.
  // Forward motion adds parallax that spreads the votes of near features
  // to one side; a narrower peak window lets less of that spread into the
  // median (over the 318 frames of the simulated office's hall the summed
  // heading error fell from -1.45 to -0.75 degrees; docs/algorithms.md).
  VisualRotationOptions visual = OnlineVisualDefaults();
  HorizonScanOptions horizon;
  // OnlineTinySlamDefaults(), where a Kinect horizon scan (57 degrees, about
  // 100 returns in a corridor, 2-4 cm of range noise at 4 m) differs from
  // the original's 240-degree Hokuyo scan:
  //  - 2 cm cells in a 4096-cell map (82 m square, 32 MiB; the original's
  //    1 cm cells span 20 m): against a map drawn at the true poses the
  //    match's heading error was 0.12 degrees rms at 2 cm and 0.24 at 5 cm;
  //  - the map origin at the centre of the grid;
  //  - map_quality 20 instead of 50: the map remembers about 13 scans
  //    instead of 5, which halved the per-step heading noise;
  //  - no free rays for beams without a return (no_return_range_m 0): a
  //    Kinect pixel reads 0 on dark or grazing surfaces as well as beyond
  //    its range, so "no return" is not free space;
  //  - the interpolated score and the refinement and quadratic fit after
  //    the Monte-Carlo search (MonteCarloSearchOptions): without them the
  //    search returns the odometry's prediction whenever that is already
  //    close, and tinySLAM inherits the command timing's drift.
  // tinyslam.seed seeds the Monte-Carlo search (the run's seed).
  TinySlamOptions tinyslam = OnlineTinySlamDefaults();
  // The paper's switch: tinySLAM when the horizon scan has returns nearer
  // than `open_space_range_m` (5 m, the paper's), visual rotation otherwise.
  // "Returns" means at least `min_near_beams` beams (20: 5 degrees of the
  // view): a scan with a handful of returns (the edge of a doorway, the
  // end of a wall as the robot enters a hall) cannot fix a heading, and
  // matching one made tinySLAM jump by 50 degrees on the simulated office.
  // 1 is the literal rule.
  double open_space_range_m = 5.0;
  int min_near_beams = 20;
  // The first step's pose in the map frame (identity: the map frame starts
  // at the robot's first pose).
  Rigid2d initial_map_T_base;

  // Every option but the start pose and tinyslam.seed, each algorithm's
  // nested under its name ("tinyslam.search.stop_count"; online_options.cc).
  static const OptionSchema<OnlineStageOptions>& Schema();
  // InvalidArgument whose context names the sub-options and the field
  // ("tinyslam: TinySlamOptions.cell_size_m",
  // "OnlineStageOptions.min_near_beams").
  Status Validate() const;
};

// One RGB-D frame's encoded images as stored (JPEG/PNG RGB, 16-bit PNG
// depth); the stage decodes them (slam/image_io.h).
struct EncodedRgbdFrame {
  std::vector<uint8_t> rgb;
  std::vector<uint8_t> depth;
};
// Loads frame `index` (its position in OnlineSurvey::frames; called once per
// frame, in increasing order, and only by the variants that need images). An
// error stops the run with that error, its context prefixed with the frame.
using FrameLoader = std::function<StatusOr<EncodedRgbdFrame>(
    size_t index, const RgbdFrameRef& ref)>;

// A survey's typed records, as the job runner loads them from storage.
struct OnlineSurvey {
  std::vector<OdometrySample> encoder;  // odometry.csv
  std::vector<MotorCommand> commands;   // commands.csv
  std::vector<RgbdFrameRef> frames;     // frames.csv, in time order
  OnlineSensors sensors;
};

// One step: one frame (the `odometry` variant without frames: one encoder
// sample).
struct OnlineStep {
  Time t;
  Rigid2d map_T_base;
  BearingSource source = BearingSource::kOdometry;
  // Heading change applied at this step and the one the command-timing
  // odometry gave (equal for kOdometry).
  double bearing_change_rad = 0;
  double odometry_change_rad = 0;
  // Signed encoder travel since the previous step (negative backwards).
  double travel_m = 0;
  // Horizon-scan beams with a return nearer than open_space_range_m (-1 when
  // the variant does not look at depth).
  int near_beams = -1;
  // Visual rotation, when it was asked (open space): its yaw (nullopt when
  // it refused) and confidence.
  std::optional<double> visual_yaw_rad;
  double visual_confidence = 0;
  // tinySLAM, when it gave the bearing: obstacle points matched, and the
  // search's score at the prediction and at the pose found (lower is
  // better).
  int tinyslam_points = 0;
  int64_t tinyslam_start_distance = 0;
  int64_t tinyslam_distance = 0;
  double elapsed_ms = 0;  // The whole step, frame decoding included.
};

struct OnlineSummary {
  std::string variant;  // "odometry" or "odometry+bearing".
  int64_t steps = 0;
  int64_t visual_steps = 0;
  int64_t tinyslam_steps = 0;
  int64_t odometry_steps = 0;
  // Open-space steps where visual rotation refused (counted in
  // odometry_steps).
  int64_t visual_refusals = 0;
  // Frames outside the encoder's time span (not stepped).
  int64_t skipped_frames = 0;
  double path_m = 0;    // Along the output trajectory.
  double total_ms = 0;  // All steps.
  double max_step_ms = 0;
  // Of total_ms: decoding the images, the horizon scans, visual rotation
  // and tinySLAM (search and map update).
  double decode_ms = 0;
  double scan_ms = 0;
  double visual_ms = 0;
  double tinyslam_ms = 0;

  double ms_per_step() const { return steps > 0 ? total_ms / steps : 0.0; }
  // "odometry+bearing: 1801 steps (tinyslam 1490, visual 290, odometry 21 of
  // which 20 visual refusals), 78.1 m, 11.2 ms per step (decode 6.1, scan
  // 0.8, visual 0.9, tinySLAM 3.3), max 25 ms".
  std::string ToString() const;
};

struct OnlineTrajectory {
  std::vector<OnlineStep> steps;
  OnlineSummary summary;
  // tinySLAM's hole map drawn at the output poses (odometry+bearing only;
  // EncodeHoleMapPng draws it).
  std::optional<HoleMap> map;

  // map_T_base per step, for evaluation and export (TrajectoryFromPoses2d).
  std::vector<OdometryPose> Poses() const;
};

// Variant `odometry+bearing`. Errors: InvalidArgument for bad options or
// sensors, an empty encoder or frame list, frames out of time order, or
// images that do not decode or match the cameras (context "frame 12 (t
// 1336989602.400000000 s)"); the loader's errors; Cancelled when
// hooks.cancelled() said so; InvalidArgument when no frame lies inside the
// encoder's time span.
StatusOr<OnlineTrajectory> RunOdometryBearing(const OnlineSurvey& survey,
                                              const FrameLoader& load_frame,
                                              const OnlineStageOptions& options,
                                              const RunHooks& hooks = {});

// Variant `odometry`: dead reckoning from encoder and command timing only
// (options.odometry), sampled at the frame times so that both variants have
// the same steps (at the encoder's samples when the survey has no frames).
// Every step's source is kOdometry. Errors: as DeadReckonCommands; Cancelled.
StatusOr<OnlineTrajectory> RunDeadReckoning(const OnlineSurvey& survey,
                                            const OnlineStageOptions& options,
                                            const RunHooks& hooks = {});

}  // namespace rfs::slam

#endif  // RFS_SLAM_ONLINE_STAGE_H_
