#include "slam/testing/sim_survey.h"

#include "sim/rgbd_renderer.h"
#include "sim/robot.h"
#include "sim/world.h"
#include "slam/tinyslam.h"
#include "slam/wheel_odometry.h"

namespace rfs::slam::testing {

StatusOr<DepthSurvey> SimulateDepthSurvey(const DepthSurveyOptions& options) {
  RFS_ASSIGN_OR_RETURN(const sim::World world, sim::MakeWorld(options.world));
  const sim::RgbdOptions rgbd;
  RFS_ASSIGN_OR_RETURN(auto renderer, sim::RgbdRenderer::Create(world, rgbd));
  const sim::DriveOptions drive_options;
  const Time t0 = Time::FromNs(1'336'989'600'000'000'000);
  RFS_ASSIGN_OR_RETURN(const sim::DriveResult drive,
                       sim::SimulateDrive(world,
                                          *renderer,
                                          drive_options,
                                          options.duration_s,
                                          t0,
                                          options.seed));
  const PinholeCamera camera = sim::ScaleCamera(
      rgbd.depth, options.depth_width_px, options.depth_height_px);
  const Rigid3d base_T_depth =
      renderer->base_T_camera() * renderer->camera_T_depth();
  RFS_ASSIGN_OR_RETURN(const HorizonScanner scanner,
                       HorizonScanner::Create(camera, base_T_depth));
  DepthSurvey survey;
  survey.distance_m = drive.distance_m;
  const double period = 1.0 / options.frame_rate_hz;
  for (int64_t k = 0; k * period <= options.duration_s + 1e-9; ++k) {
    const Time t = t0 + Duration::FromSeconds(static_cast<double>(k) * period);
    const Rigid2d building_T_base = sim::InterpolatePose(drive.truth, t);
    const DepthImage depth = renderer->RenderDepthWith(
        camera,
        building_T_base,
        options.seed * 1'000'003 + static_cast<uint64_t>(k));
    RFS_ASSIGN_OR_RETURN(HorizonScan scan, scanner.Convert(depth, t));
    survey.scans.push_back(std::move(scan.scan));
    survey.scan_stats.push_back(scan.stats);
    survey.truth.push_back({t, building_T_base});
  }
  CommandOdometryOptions odometry_options;
  odometry_options.turn_speed_radps = drive_options.robot.turn_speed_radps;
  odometry_options.command_latency_s = drive_options.robot.actuation_latency_s;
  RFS_ASSIGN_OR_RETURN(
      const CommandOdometryResult odometry,
      DeadReckonCommands(drive.odometry, drive.commands, odometry_options));
  survey.wheel_odometry = odometry.poses;
  return survey;
}

StatusOr<std::vector<OdometryPose>> WheelOdometryWithTinySlamBearing(
    const std::vector<Scan2d>& scans,
    const std::vector<OdometryPose>& wheel_odometry) {
  TinySlamOptions options;
  options.cell_size_m = 0.05;  // The office is 60 m across.
  options.origin_fraction_y = 0.5;
  RFS_ASSIGN_OR_RETURN(TinySlamRun run,
                       RunTinySlam(scans, wheel_odometry, Rigid2d(), options));
  std::vector<OdometryPose> out;
  out.reserve(run.trajectory.size());
  Rigid2d pose;
  std::optional<Rigid2d> previous_wheel;
  std::optional<double> previous_heading;
  for (const OdometryPose& p : run.trajectory) {
    const std::optional<Rigid2d> wheel = InterpolatePose(wheel_odometry, p.t);
    if (!wheel) continue;
    if (previous_wheel) {
      const Rigid2d step = previous_wheel->inverse() * *wheel;
      pose = pose * Rigid2d(step.x(),
                            step.y(),
                            p.odom_T_base.theta() - *previous_heading);
    }
    previous_wheel = wheel;
    previous_heading = p.odom_T_base.theta();
    out.push_back({p.t, pose});
  }
  return out;
}

}  // namespace rfs::slam::testing
