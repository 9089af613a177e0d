// The `rgbd` variant (paper section III-C, Henry et al. 2010): SIFT (or ORB)
// + RANSAC/SVD + RGBD-ICP frame-to-keyframe tracking, a failed step falling
// back to the wheel odometry's increment, and the keyframes fused into a
// coloured voxel model (model.ply).
#include <cmath>
#include <mutex>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <vector>

#include "slam/image_io.h"
#include "slam/rgbd_tracking.h"
#include "slam/variants/variants.h"
#include "slam/wheel_odometry.h"

namespace rfs::slam {
namespace {

struct RgbdVariantOptions {
  RgbdTrackingOptions tracking = [] {
    RgbdTrackingOptions o;
    o.cloud.max_voxels = 200000;
    return o;
  }();
  // A step whose vision fails takes the wheel odometry's increment.
  bool odometry_fallback = true;
};

const OptionSchema<RgbdVariantOptions>& RgbdVariantSchema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<RgbdVariantOptions>();
    // The variant always fuses the keyframes (model.ply).
    s->Include(RFS_OPTION_FIELD(tracking), RgbdTrackingOptions::Schema())
        .Exclude({"build_cloud"})
        .Add("odometry_fallback",
             RFS_OPTION_FIELD(odometry_fallback),
             {.doc = "A step whose vision fails takes the wheel odometry's "
                     "increment (marked odometry-fallback); off keeps the "
                     "previous pose (marked unestimated)."});
    return s;
  }();
  return *schema;
}

// The wheel odometry's poses odom_T_base: the front encoder with the motor
// commands (the paper's robot), a planar pose stream, or two wheel encoders,
// the first the survey has; empty without any.
StatusOr<std::vector<OdometryPose>> WheelOdometry(const SurveyData& in,
                                                  std::string* used) {
  if (!in.Get<streams::Odometry>().empty() &&
      !in.Get<streams::Commands>().empty()) {
    *used = "commands";
    slam::CommandOdometryOptions o;
    o.turn_speed_radps = in.motion ? in.motion->turn_speed_radps : 0.46;
    RFS_ASSIGN_OR_RETURN(
        auto r,
        slam::DeadReckonCommands(
            in.Get<streams::Odometry>(), in.Get<streams::Commands>(), o));
    return std::move(r.poses);
  }
  if (!in.Get<streams::OdometryPoses>().empty()) {
    *used = "odometry_pose";
    return slam::DeadReckonPoseStream(in.Get<streams::OdometryPoses>(), {});
  }
  if (!in.Get<streams::WheelEncoders>().empty()) {
    *used = "wheel_encoders";
    slam::DifferentialDriveOptions o;
    if (in.wheels) {
      o.ticks_per_turn = in.wheels->ticks_per_turn;
      o.wheel_radius_m = in.wheels->wheel_radius_m;
      o.half_axle_m = in.wheels->half_axle_m;
      o.left_right_ratio = in.wheels->left_right_ratio;
    }
    return slam::DeadReckonDifferentialDrive(in.Get<streams::WheelEncoders>(),
                                             o);
  }
  *used = "none";
  return std::vector<OdometryPose>{};
}

std::string RunPoseSource(slam::PoseSource s) {
  switch (s) {
    case slam::PoseSource::kFallback:
      return "odometry-fallback";
    case slam::PoseSource::kUnestimated:
      return "unestimated";
    default:
      return "rgbd";
  }
}

nlohmann::json Times(const slam::StageTimes& t) {
  return {{"mean", t.mean_ms}, {"median", t.median_ms}, {"max", t.max_ms}};
}

// Frames read from the survey's images on the tracker's worker threads: one
// read at a time, the decoding (most of a frame's load time) in parallel.
slam::RgbdFrameLoader FrameLoaderOf(const VariantInput& rc,
                                    std::mutex& read_mu) {
  return [&rc, &read_mu](size_t i) -> StatusOr<slam::RgbdTrackingInput> {
    const SurveyData& in = rc.survey;
    if (rc.hooks.Cancelled()) return CancelledError("the run was cancelled");
    const RgbdFrameRef& f = in.Get<streams::Frames>()[i];
    std::string rgb, depth;
    {
      std::lock_guard lock(read_mu);
      RFS_ASSIGN_OR_RETURN(rgb, in.read_image(f.rgb_ref));
      RFS_ASSIGN_OR_RETURN(depth, in.read_image(f.depth_ref));
    }
    const auto bytes = [](const std::string& s) {
      return std::span<const uint8_t>(
          reinterpret_cast<const uint8_t*>(s.data()), s.size());
    };
    const std::string where = "frame " + std::to_string(i);
    slam::RgbdTrackingInput input;
    input.t = f.t;
    auto decoded_rgb = slam::DecodeRgb(bytes(rgb));
    if (!decoded_rgb.ok()) {
      return decoded_rgb.status().WithContext(where + ": rgb");
    }
    input.rgb = std::move(*decoded_rgb);
    auto decoded_depth =
        slam::DecodeDepth(bytes(depth), in.rgbd->depth_scale_m_per_unit);
    if (!decoded_depth.ok()) {
      return decoded_depth.status().WithContext(where + ": depth");
    }
    input.depth = std::move(*decoded_depth);
    return input;
  };
}

nlohmann::json RgbdSummary(const slam::RgbdTrackingResult& t,
                           const std::string& odometry_source,
                           size_t model_points) {
  nlohmann::json reasons = nlohmann::json::object();
  for (size_t i = 0; i < t.failures_by_reason.size(); ++i) {
    if (t.failures_by_reason[i] == 0) continue;
    reasons[std::string(slam::MotionFailureName(
        static_cast<slam::MotionFailure>(i)))] = t.failures_by_reason[i];
  }
  const int steps = static_cast<int>(t.steps.size()) - 1;
  return nlohmann::json{
      {"text", t.Summary()},
      {"frames", t.steps.size()},
      {"keyframes", t.keyframes.size()},
      {"failed_steps", t.failed_steps},
      {"failed_share",
       steps > 0 ? static_cast<double>(t.failed_steps) / steps : 0.0},
      {"fallback_steps", t.fallback_steps},
      {"unestimated_steps", t.unestimated_steps},
      {"retried_steps", t.retried_steps},
      {"failure_reasons", reasons},
      {"odometry_source", odometry_source},
      {"ms_per_frame",
       {{"load", Times(t.load)},
        {"registration", Times(t.registration)},
        {"features", Times(t.features)},
        {"icp_cloud", Times(t.icp_cloud)},
        {"motion", Times(t.motion)},
        {"wall", t.wall_ms_per_frame}}},
      {"threads", t.threads},
      {"model_points", model_points},
      {"model_voxel_size_m", t.cloud_voxel_size_m},
      {"model_memory_bytes", t.cloud_memory_bytes}};
}

// The trajectory and the model in the map frame: the odometry frame when
// there is odometry (the first base pose is the odometry's at that time),
// the first base pose otherwise; either way on the floor, z up, as the
// other variants.
VariantResult RgbdResult(const SurveyData& in,
                         const slam::RgbdTrackingResult& t,
                         const std::vector<OdometryPose>& odometry,
                         const std::string& odometry_source) {
  const Rigid3d& base_T_camera = in.rgbd->base_T_camera;
  const Rigid3d camera_T_base = base_T_camera.inverse();
  Rigid3d map_T_base0;
  if (!odometry.empty()) {
    if (auto p = slam::InterpolatePose(odometry,
                                       in.Get<streams::Frames>().front().t))
      map_T_base0 = Rigid3d::FromRigid2(*p);
  }
  VariantResult r;
  r.map_poses.reserve(t.steps.size());
  for (const slam::RgbdTrackingStep& step : t.steps) {
    if (!r.map_poses.empty() && step.t <= r.map_poses.back().t) continue;
    r.map_poses.push_back(
        {step.t,
         map_T_base0 * base_T_camera * step.map_T_camera * camera_T_base,
         RunPoseSource(step.source)});
  }
  // The tracker's model is in the first camera's frame.
  std::vector<slam::ColoredPoint> cloud = t.cloud;
  const Rigid3d map_T_camera0 = map_T_base0 * base_T_camera;
  for (slam::ColoredPoint& p : cloud) {
    p.position_m = (map_T_camera0 * p.position_m.cast<double>()).cast<float>();
  }
  r.artifacts.push_back({std::string(kRgbdModelArtifact),
                         "application/x-ply",
                         slam::EncodePly(cloud,
                                         slam::PlyFormat::kBinaryLittleEndian,
                                         "rfsurvey rgbd model of survey " +
                                             in.id + ", map frame")});
  r.summary_json = RgbdSummary(t, odometry_source, cloud.size()).dump();
  return r;
}

StatusOr<VariantResult> ExecuteRgbd(const VariantInput& rc) {
  const SurveyData& in = rc.survey;
  if (!in.rgbd) {
    return FailedPreconditionError("survey '" + in.id +
                                   "' has no RGB-D sensor in its manifest");
  }
  if (in.Get<streams::Frames>().empty()) {
    return FailedPreconditionError("survey '" + in.id +
                                   "' has no RGB-D frames");
  }
  const RgbdSensor& sensor = *in.rgbd;
  slam::RgbdCalibration calibration;
  calibration.rgb = sensor.rgb;
  calibration.depth = sensor.depth_registered ? sensor.rgb : sensor.depth;
  calibration.depth_registered = sensor.depth_registered;
  calibration.camera_T_depth = sensor.camera_T_depth;

  RgbdVariantOptions options = RgbdVariantSchema().defaults();
  RgbdVariantSchema().Apply(rc.options, options);
  slam::RgbdTrackingOptions& o = options.tracking;
  o.seed = static_cast<uint64_t>(rc.seed);
  o.build_cloud = true;

  std::string odometry_source = "none";
  std::vector<OdometryPose> odometry;
  if (options.odometry_fallback) {
    RFS_ASSIGN_OR_RETURN(odometry, WheelOdometry(in, &odometry_source));
  }
  const Rigid3d& base_T_camera = sensor.base_T_camera;
  const Rigid3d camera_T_base = base_T_camera.inverse();
  // The odometry's camera motion between two frames: the base's increment
  // seen from the camera.
  slam::MotionFallback fallback;
  if (!odometry.empty()) {
    fallback = [&](size_t from, size_t to) -> std::optional<Rigid3d> {
      const auto a =
          slam::InterpolatePose(odometry, in.Get<streams::Frames>()[from].t);
      const auto b =
          slam::InterpolatePose(odometry, in.Get<streams::Frames>()[to].t);
      if (!a || !b) return std::nullopt;
      return camera_T_base * Rigid3d::FromRigid2(a->inverse() * *b) *
             base_T_camera;
    };
  }
  std::mutex read_mu;
  rc.hooks.Report(0, "tracking");
  auto tracked = slam::TrackRgbd(in.Get<streams::Frames>().size(),
                                 calibration,
                                 FrameLoaderOf(rc, read_mu),
                                 fallback,
                                 o,
                                 rc.hooks);
  if (!tracked.ok()) {
    if (tracked.status().code() == StatusCode::kCancelled ||
        rc.hooks.Cancelled())
      return CancelledError("the run was cancelled");
    return tracked.status();
  }
  VariantResult r = RgbdResult(in, *tracked, odometry, odometry_source);
  rc.hooks.Report(1, "tracking done");
  return r;
}

}  // namespace

Variant RgbdVariant() {
  Variant v;
  v.name = "rgbd";
  v.description =
      "RGB-D odometry (paper section III-C, Henry et al.'s RGB-D Mapping): "
      "SIFT or ORB keypoints, RANSAC over 3-point SVD motions, RGBD-ICP "
      "refinement against keyframes; failed steps take the wheel odometry's "
      "increment; the keyframes fused into a voxel model (model.ply).";
  v.inputs = WithOdometryStreams(VariantInputs::Of<streams::Frames>());
  v.options = RgbdVariantSchema();
  v.run = ExecuteRgbd;
  return v;
}

}  // namespace rfs::slam
