// The online-stage variants (paper section III-A, III-B): `odometry` (dead
// reckoning) and `odometry+bearing`.
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>

#include "slam/online_stage.h"
#include "slam/tinyslam.h"
#include "slam/variants/variants.h"
#include "slam/wheel_odometry.h"

namespace rfs::slam {
namespace {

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

const OptionSchema<DeadReckoningVariantOptions>& DeadReckoningVariantSchema() {
  static const auto* schema = [] {
    // The turn rate is offered with 0, "the manifest's", which the variant
    // replaces before dead reckoning.
    OptionSchema<CommandOdometryOptions> commands =
        CommandOdometryOptions::Schema();
    commands.Exclude({"turn_speed_radps"});
    auto* s = new OptionSchema<DeadReckoningVariantOptions>();
    s->AddChoice("source",
                 RFS_OPTION_FIELD(source),
                 {"auto", "commands", "odometry_pose", "wheel_encoders"},
                 "Which odometry to dead-reckon: the front encoder with the "
                 "motor commands (the paper's robot), a stream of planar "
                 "odometry poses, or two wheel encoders; auto takes the "
                 "first the survey has in that order.")
        .Add("turn_speed_radps",
             RFS_OPTION_FIELD(commands.turn_speed_radps),
             {.unit = "rad/s",
              .min = 0,
              .max = 10,
              .doc = "Commanded on-the-spot turn rate; 0 takes the "
                     "manifest's (the paper's robot: 0.46 rad/s)."})
        .Include(RFS_OPTION_FIELD(commands), commands);
    return s;
  }();
  return *schema;
}

// `odometry+bearing`: the online stage's own options, but for the turn rate
// and the depth range it takes from the manifest.
const OptionSchema<OnlineStageOptions>& OnlineStageVariantSchema() {
  static const auto* schema = [] {
    auto* s =
        new OptionSchema<OnlineStageOptions>(OnlineStageOptions::Schema());
    s->Exclude({"odometry.turn_speed_radps",
                "horizon.min_range_m",
                "horizon.max_range_m"});
    return s;
  }();
  return *schema;
}

StatusOr<std::vector<OdometryPose>> DeadReckon(const VariantInput& rc,
                                               std::string* summary,
                                               std::string* used) {
  const SurveyData& in = rc.survey;
  DeadReckoningVariantOptions options = DeadReckoningVariantSchema().defaults();
  DeadReckoningVariantSchema().Apply(rc.options, options);
  std::string source = options.source;
  const double drift = options.commands.drift_rad_per_m;
  if (source == "auto") {
    source = !in.Get<streams::Odometry>().empty() &&
                     !in.Get<streams::Commands>().empty()
                 ? "commands"
             : !in.Get<streams::OdometryPoses>().empty() ? "odometry_pose"
             : !in.Get<streams::WheelEncoders>().empty() ? "wheel_encoders"
                                                         : "";
    if (source.empty()) {
      return FailedPreconditionError(
          "survey '" + in.id +
          "' has no odometry (odometry.csv with commands.csv, "
          "odometry_pose.csv or wheel_encoders.csv)");
    }
  }
  *used = source;
  if (source == "commands") {
    slam::CommandOdometryOptions o = options.commands;
    if (o.turn_speed_radps == 0) {
      o.turn_speed_radps = in.motion ? in.motion->turn_speed_radps : 0.46;
    }
    RFS_ASSIGN_OR_RETURN(
        auto r,
        slam::DeadReckonCommands(
            in.Get<streams::Odometry>(), in.Get<streams::Commands>(), o));
    *summary = r.Summary();
    return std::move(r.poses);
  }
  if (source == "odometry_pose") {
    slam::PoseStreamOptions o;
    o.drift_rad_per_m = drift;
    RFS_ASSIGN_OR_RETURN(
        auto poses,
        slam::DeadReckonPoseStream(in.Get<streams::OdometryPoses>(), o));
    *summary = "dead reckoning from " + std::to_string(poses.size()) +
               " odometry poses";
    return poses;
  }
  slam::DifferentialDriveOptions o;
  if (in.wheels) {
    o.ticks_per_turn = in.wheels->ticks_per_turn;
    o.wheel_radius_m = in.wheels->wheel_radius_m;
    o.half_axle_m = in.wheels->half_axle_m;
    o.left_right_ratio = in.wheels->left_right_ratio;
  }
  RFS_ASSIGN_OR_RETURN(
      auto poses,
      slam::DeadReckonDifferentialDrive(in.Get<streams::WheelEncoders>(), o));
  *summary = "dead reckoning from " + std::to_string(poses.size()) +
             " wheel-encoder samples";
  return poses;
}

// Drops poses whose time repeats (a command change at an encoder sample's
// time): a trajectory's times increase strictly.
std::vector<VariantPose> ToRunPoses(const std::vector<OdometryPose>& in,
                                    const std::string& source) {
  std::vector<VariantPose> out;
  out.reserve(in.size());
  for (const OdometryPose& p : in) {
    if (!out.empty() && p.t <= out.back().t) {
      out.back().frame_T_base = Rigid3d::FromRigid2(p.odom_T_base);
      continue;
    }
    out.push_back({p.t, Rigid3d::FromRigid2(p.odom_T_base), source});
  }
  return out;
}

}  // namespace

VariantInputs WithOdometryStreams(VariantInputs more) {
  return more.Add(VariantInputs::Of<streams::Commands,
                                    streams::Odometry,
                                    streams::OdometryPoses,
                                    streams::WheelEncoders>());
}

Variant OdometryVariant() {
  Variant v;
  v.name = "odometry";
  v.description =
      "Dead reckoning: encoder translation with the rotation of the motor "
      "commands and the paper's drift term (Fig. 3a).";
  v.inputs = WithOdometryStreams({});
  v.options = DeadReckoningVariantSchema();
  v.run = [](const VariantInput& rc) -> StatusOr<VariantResult> {
    rc.hooks.Report(0, "dead reckoning");
    std::string summary, used;
    RFS_ASSIGN_OR_RETURN(auto poses, DeadReckon(rc, &summary, &used));
    VariantResult r;
    r.map_poses = ToRunPoses(poses, "odometry");
    r.summary_json = nlohmann::json{{"text", summary},
                                    {"odometry_source", used},
                                    {"poses", r.map_poses.size()}}
                         .dump();
    rc.hooks.Report(1, "dead reckoning done");
    return r;
  };
  return v;
}

namespace {

slam::OnlineSensors SensorsOf(const SurveyData& in) {
  slam::OnlineSensors s;
  const RgbdSensor& r = *in.rgbd;
  s.rgb_camera = r.rgb;
  s.depth_camera = r.depth;
  s.depth_scale_m_per_unit = r.depth_scale_m_per_unit;
  s.base_T_camera = r.base_T_camera;
  s.camera_T_depth = r.camera_T_depth;
  return s;
}

}  // namespace

Variant OdometryBearingVariant() {
  Variant v;
  v.name = "odometry+bearing";
  v.description =
      "The paper's online stage (Fig. 3b): encoder translation, bearing from "
      "tinySLAM on the depth horizon scan near obstacles and from visual "
      "rotation in open space (command timing when it refuses).";
  v.inputs = VariantInputs::
      Of<streams::Commands, streams::Odometry, streams::Frames>();
  v.options = OnlineStageVariantSchema();
  v.run = [](const VariantInput& rc) -> StatusOr<VariantResult> {
    const SurveyData& in = rc.survey;
    if (!in.rgbd) {
      return FailedPreconditionError("survey '" + in.id +
                                     "' has no RGB-D sensor in its manifest");
    }
    slam::OnlineStageOptions o;
    OnlineStageVariantSchema().Apply(rc.options, o);
    o.tinyslam.seed = static_cast<uint64_t>(rc.seed);
    o.odometry.turn_speed_radps =
        in.motion ? in.motion->turn_speed_radps : 0.46;
    o.horizon.max_range_m = in.rgbd->max_range_m;
    o.horizon.min_range_m = in.rgbd->min_range_m;

    slam::OnlineSurvey survey;
    survey.encoder = in.Get<streams::Odometry>();
    survey.commands = in.Get<streams::Commands>();
    survey.sensors = SensorsOf(in);
    survey.frames.reserve(in.Get<streams::Frames>().size());
    for (const RgbdFrameRef& f : in.Get<streams::Frames>()) {
      survey.frames.push_back({f.t, f.rgb_ref, f.depth_ref});
    }
    const auto& read = in.read_image;
    const slam::FrameLoader loader =
        [&read](size_t,
                const RgbdFrameRef& ref) -> StatusOr<slam::EncodedRgbdFrame> {
      RFS_ASSIGN_OR_RETURN(std::string rgb, read(ref.rgb_ref));
      RFS_ASSIGN_OR_RETURN(std::string depth, read(ref.depth_ref));
      slam::EncodedRgbdFrame f;
      f.rgb.assign(rgb.begin(), rgb.end());
      f.depth.assign(depth.begin(), depth.end());
      return f;
    };
    RFS_ASSIGN_OR_RETURN(slam::OnlineTrajectory t,
                         slam::RunOdometryBearing(survey, loader, o, rc.hooks));
    VariantResult r;
    for (const slam::OnlineStep& step : t.steps) {
      if (!r.map_poses.empty() && step.t <= r.map_poses.back().t) continue;
      r.map_poses.push_back(
          {step.t,
           Rigid3d::FromRigid2(step.map_T_base),
           std::string(slam::BearingSourceName(step.source))});
    }
    if (t.map) {
      auto png = slam::EncodeHoleMapPng(*t.map);
      if (png.ok()) {
        r.artifacts.push_back({"tinyslam_map.png",
                               "image/png",
                               std::string(png->begin(), png->end())});
      }
    }
    const slam::OnlineSummary& s = t.summary;
    r.summary_json = nlohmann::json{
        {"text", s.ToString()},
        {"steps", s.steps},
        {"visual_steps", s.visual_steps},
        {"tinyslam_steps", s.tinyslam_steps},
        {"odometry_steps", s.odometry_steps},
        {"visual_refusals", s.visual_refusals},
        {"skipped_frames", s.skipped_frames},
        {"path_m", s.path_m},
        {"ms_per_step", s.ms_per_step()},
        {"max_step_ms",
         s.max_step_ms}}.dump();
    return r;
  };
  return v;
}

// The survey's own ground truth as a run: the reference an analyst builds a
// fingerprint map from before any SLAM run is registered (the simulator's
// ground truth is exact), and a row to compare the SLAM variants against.
// Not a SLAM variant: it reads groundtruth.csv and nothing else.
Variant GroundTruthVariant() {
  Variant v;
  v.name = "groundtruth";
  v.description =
      "The survey's ground truth (groundtruth.csv) as a run, for reference "
      "fingerprint maps and comparisons; fails when the survey has none.";
  v.inputs = VariantInputs::Of<streams::GroundTruth>();
  v.run = [](const VariantInput& rc) -> StatusOr<VariantResult> {
    const auto& gt = rc.survey.Get<streams::GroundTruth>();
    if (gt.size() < 2) {
      return FailedPreconditionError("survey '" + rc.survey.id +
                                     "' has no ground truth (groundtruth.csv)");
    }
    const auto& info = rc.survey.groundtruth;
    if (info && info->body != "base") {
      return FailedPreconditionError(
          "the ground truth is of the " + info->body +
          ", not the robot base; a camera trajectory cannot place WiFi "
          "scans without the camera_T_base the bundle lacks");
    }
    VariantResult r;
    for (const GroundTruthPose& p : gt) {
      if (!r.map_poses.empty() && p.t <= r.map_poses.back().t) continue;
      r.map_poses.push_back({p.t, p.reference_T_body, "groundtruth"});
    }
    const std::string frame = info ? info->frame : std::string("building");
    if (frame == "building") r.building_poses = r.map_poses;
    r.summary_json = nlohmann::json{{"poses", r.map_poses.size()},
                                    {"ground_truth_frame", frame},
                                    {"source", info ? info->source : ""}}
                         .dump();
    rc.hooks.Report(1, "ground truth copied");
    return r;
  };
  return v;
}

}  // namespace rfs::slam
