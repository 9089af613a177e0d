#ifndef RFS_SLAM_TESTING_SIM_SURVEY_H_
#define RFS_SLAM_TESTING_SIM_SURVEY_H_

#include <cstdint>
#include <string>
#include <vector>

#include "core/records.h"
#include "core/rigid.h"
#include "core/status.h"
#include "slam/horizon_scan.h"

namespace rfs::slam::testing {

// A simulated robot survey as the depth-based SLAM stages see it, made
// straight from the simulator's parts (sim/robot.h, sim/rgbd_renderer.h)
// without rendering RGB or writing a bundle, so that tests stay fast: the
// paper's wall-following wheelchair drives the office world; at every frame
// the Kinect-like depth image (noise, dropouts, 0.5-5.5 m range) becomes a
// horizon scan (HorizonScanner); the wheel odometry is the drifting front
// encoder plus command timing (DeadReckonCommands, with the simulator's
// 0.1 s latency).
struct DepthSurveyOptions {
  std::string world = "office";
  double duration_s = 240;
  uint64_t seed = 1;
  double frame_rate_hz = 5;
  // The depth camera is rendered at this size (the same field of view as the
  // simulator's 640 x 480); the horizon band is what matters.
  int depth_width_px = 320;
  int depth_height_px = 240;
};

struct DepthSurvey {
  std::vector<Scan2d> scans;  // Base frame.
  std::vector<HorizonScanStats> scan_stats;
  std::vector<OdometryPose> wheel_odometry;  // odom_T_base.
  std::vector<OdometryPose> truth;  // building_T_base at the scan times.
  double distance_m = 0;            // True path length.
};

StatusOr<DepthSurvey> SimulateDepthSurvey(const DepthSurveyOptions& options);

// A light stand-in for the online stage's `odometry+bearing` (the real one,
// slam/online_stage.h, needs RGB frames; tests/dpslam_cli_test.cc compares
// variant dpslam against it through the job code): wheel translation between
// scans with the heading change that tinySLAM finds on the horizon scans (the
// paper's bearing correction near obstacles; in open space tinySLAM has no
// returns to match and keeps the wheel prediction). Poses at the scan times,
// from the identity.
StatusOr<std::vector<OdometryPose>> WheelOdometryWithTinySlamBearing(
    const std::vector<Scan2d>& scans,
    const std::vector<OdometryPose>& wheel_odometry);

}  // namespace rfs::slam::testing

#endif  // RFS_SLAM_TESTING_SIM_SURVEY_H_
