// The online-stage variants (paper section III-A, III-B): `odometry` (dead
// reckoning) and `odometry+bearing`.
#include <cmath>
#include <string>

#include "server/runs/dpslam_variant.h"
#include "server/runs/graph_variant.h"
#include "server/runs/qr_variants.h"
#include "server/runs/rgbd_variant.h"
#include "server/runs/run_job.h"
#include "slam/online_stage.h"
#include "slam/pipeline.h"
#include "slam/tinyslam.h"
#include "slam/wheel_odometry.h"

namespace rfs::server::runs {
namespace {

using Type = OptionSpec::Type;

std::vector<OptionSpec> DeadReckoningOptions() {
  return {
      {"source",
       Type::kString,
       "auto",
       0,
       0,
       {"auto", "commands", "odometry_pose", "wheel_encoders"},
       "Which odometry to dead-reckon: the front encoder with the motor "
       "commands (the paper's robot), a stream of planar odometry poses, or "
       "two wheel encoders; auto takes the first the survey has in that "
       "order."},
      {"drift_rad_per_m",
       Type::kNumber,
       0.0,
       -1,
       1,
       {},
       "Heading change per metre of travel, counter-clockwise positive (the "
       "paper's circular drift term; rfsurvey calibrate-drift fits it)."},
      {"turn_speed_radps",
       Type::kNumber,
       0.0,
       0,
       10,
       {},
       "Commanded on-the-spot turn rate; 0 takes the manifest's (the "
       "paper's robot: 0.46 rad/s)."},
      {"left_turn_scale",
       Type::kNumber,
       1.0,
       0.1,
       10,
       {},
       "True over commanded left-turn rate."},
      {"right_turn_scale",
       Type::kNumber,
       1.0,
       0.1,
       10,
       {},
       "True over commanded right-turn rate."},
      {"command_latency_s",
       Type::kNumber,
       0.0,
       0,
       5,
       {},
       "Delay between a command's time stamp and the motion it starts."},
      {"coast_after_stop",
       Type::kBool,
       true,
       0,
       0,
       {},
       "Encoder distance under stop continues the preceding forward or "
       "backward motion."},
  };
}

StatusOr<std::vector<OdometryPose>> DeadReckon(const RunContext& rc,
                                               std::string* summary,
                                               std::string* used) {
  const SurveyInputs& in = rc.inputs;
  std::string source = OptionTable::Get(rc.options, "source");
  const double drift = OptionTable::Get(rc.options, "drift_rad_per_m");
  if (source == "auto") {
    source = !in.odometry.empty() && !in.commands.empty() ? "commands"
             : !in.odometry_poses.empty()                 ? "odometry_pose"
             : !in.wheel_encoders.empty()                 ? "wheel_encoders"
                                                          : "";
    if (source.empty()) {
      return FailedPreconditionError(
          "survey '" + in.survey.id.value() +
          "' has no odometry (odometry.csv with commands.csv, "
          "odometry_pose.csv or wheel_encoders.csv)");
    }
  }
  *used = source;
  if (source == "commands") {
    slam::CommandOdometryOptions o;
    o.turn_speed_radps = OptionTable::Get(rc.options, "turn_speed_radps");
    if (o.turn_speed_radps == 0) {
      o.turn_speed_radps =
          in.manifest.motion ? in.manifest.motion->turn_speed_radps : 0.46;
    }
    o.left_turn_scale = OptionTable::Get(rc.options, "left_turn_scale");
    o.right_turn_scale = OptionTable::Get(rc.options, "right_turn_scale");
    o.drift_rad_per_m = drift;
    o.command_latency_s = OptionTable::Get(rc.options, "command_latency_s");
    o.coast_after_stop = OptionTable::Get(rc.options, "coast_after_stop");
    RFS_ASSIGN_OR_RETURN(auto r,
                         slam::DeadReckonCommands(in.odometry, in.commands, o));
    *summary = r.Summary();
    return std::move(r.poses);
  }
  if (source == "odometry_pose") {
    slam::PoseStreamOptions o;
    o.drift_rad_per_m = drift;
    RFS_ASSIGN_OR_RETURN(auto poses,
                         slam::DeadReckonPoseStream(in.odometry_poses, o));
    *summary = "dead reckoning from " + std::to_string(poses.size()) +
               " odometry poses";
    return poses;
  }
  slam::DifferentialDriveOptions o;
  if (in.manifest.wheels) {
    o.ticks_per_turn = in.manifest.wheels->ticks_per_turn;
    o.wheel_radius_m = in.manifest.wheels->wheel_radius_m;
    o.half_axle_m = in.manifest.wheels->half_axle_m;
    o.left_right_ratio = in.manifest.wheels->left_right_ratio;
  }
  RFS_ASSIGN_OR_RETURN(auto poses,
                       slam::DeadReckonDifferentialDrive(in.wheel_encoders, o));
  *summary = "dead reckoning from " + std::to_string(poses.size()) +
             " wheel-encoder samples";
  return poses;
}

// Drops poses whose time repeats (a command change at an encoder sample's
// time): a trajectory's times increase strictly.
std::vector<storage::RunPose> ToRunPoses(const std::vector<OdometryPose>& in,
                                         const std::string& source) {
  std::vector<storage::RunPose> out;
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

VariantDefinition OdometryVariant() {
  VariantDefinition v;
  v.name = "odometry";
  v.description =
      "Dead reckoning: encoder translation with the rotation of the motor "
      "commands and the paper's drift term (Fig. 3a).";
  v.options = OptionTable(DeadReckoningOptions());
  v.execute = [](RunContext& rc) -> StatusOr<storage::RunResults> {
    rc.progress(0, "dead reckoning");
    std::string summary, used;
    RFS_ASSIGN_OR_RETURN(auto poses, DeadReckon(rc, &summary, &used));
    storage::RunResults r;
    r.map_poses = ToRunPoses(poses, "odometry");
    r.summary_json = nlohmann::json{{"text", summary},
                                    {"odometry_source", used},
                                    {"poses", r.map_poses.size()}}
                         .dump();
    rc.progress(1, "dead reckoning done");
    return r;
  };
  return v;
}

std::vector<OptionSpec> OnlineStageOptionSpecs() {
  const slam::OnlineStageOptions d;
  return {
      {"open_space_range_m",
       Type::kNumber,
       d.open_space_range_m,
       0.5,
       20,
       {},
       "The paper's switch: tinySLAM when an obstacle is nearer than this "
       "(metres) in the horizon scan, visual rotation otherwise (5 m)."},
      {"min_near_beams",
       Type::kInteger,
       d.min_near_beams,
       1,
       2000,
       {},
       "Beams that must see such an obstacle; more ignores a lone return."},
      {"odometry.drift_rad_per_m",
       Type::kNumber,
       d.odometry.drift_rad_per_m,
       -1,
       1,
       {},
       "The paper's circular drift term, counter-clockwise positive "
       "(rfsurvey calibrate-drift fits it)."},
      {"odometry.left_turn_scale",
       Type::kNumber,
       d.odometry.left_turn_scale,
       0.1,
       10,
       {},
       "True over commanded left-turn rate."},
      {"odometry.right_turn_scale",
       Type::kNumber,
       d.odometry.right_turn_scale,
       0.1,
       10,
       {},
       "True over commanded right-turn rate."},
      {"odometry.command_latency_s",
       Type::kNumber,
       d.odometry.command_latency_s,
       0,
       5,
       {},
       "Delay between a command's time stamp and its motion."},
      {"visual.max_features",
       Type::kInteger,
       d.visual.max_features,
       10,
       5000,
       {},
       "Shi-Tomasi corners tracked between frames."},
      {"visual.max_abs_yaw_rad",
       Type::kNumber,
       d.visual.max_abs_yaw_rad,
       0.01,
       1.5,
       {},
       "Largest yaw change a frame pair may show."},
      {"horizon.band_half_height_px",
       Type::kInteger,
       d.horizon.band_half_height_px,
       0,
       200,
       {},
       "Rows above and below the horizon whose nearest return makes the "
       "scan."},
      {"tinyslam.cell_size_m",
       Type::kNumber,
       d.tinyslam.cell_size_m,
       0.005,
       0.5,
       {},
       "Hole-map resolution (the map spans map_size_cells cells)."},
      {"tinyslam.hole_width_m",
       Type::kNumber,
       d.tinyslam.hole_width_m,
       0.05,
       2,
       {},
       "Width of the hole drawn behind each obstacle point."},
      {"tinyslam.map_quality",
       Type::kInteger,
       d.tinyslam.map_quality,
       1,
       255,
       {},
       "How fast the map follows new scans (tinySLAM's quality)."},
      {"tinyslam.search.sigma_xy_m",
       Type::kNumber,
       d.tinyslam.search.sigma_xy_m,
       0.001,
       2,
       {},
       "Monte-Carlo search spread in position (tinySLAM: 0.1 m)."},
      {"tinyslam.search.sigma_theta_rad",
       Type::kNumber,
       d.tinyslam.search.sigma_theta_rad,
       0.001,
       1.5,
       {},
       "Monte-Carlo search spread in heading (tinySLAM: 20 deg)."},
      {"tinyslam.search.stop_count",
       Type::kInteger,
       d.tinyslam.search.stop_count,
       10,
       100000,
       {},
       "Draws without improvement before the search stops (tinySLAM: 1000)."},
  };
}

slam::OnlineSensors SensorsOf(const SurveyInputs& in) {
  slam::OnlineSensors s;
  const ingest::RgbdSensor& r = *in.manifest.rgbd;
  s.rgb_camera = r.rgb;
  s.depth_camera = r.depth;
  s.depth_scale_m_per_unit = r.depth_scale_m_per_unit;
  s.base_T_camera = r.base_T_camera;
  s.camera_T_depth = r.camera_T_depth;
  return s;
}

VariantDefinition OdometryBearingVariant() {
  VariantDefinition v;
  v.name = "odometry+bearing";
  v.description =
      "The paper's online stage (Fig. 3b): encoder translation, bearing from "
      "tinySLAM on the depth horizon scan near obstacles and from visual "
      "rotation in open space (command timing when it refuses).";
  v.options = OptionTable(OnlineStageOptionSpecs());
  v.execute = [](RunContext& rc) -> StatusOr<storage::RunResults> {
    const SurveyInputs& in = rc.inputs;
    if (!in.manifest.rgbd) {
      return FailedPreconditionError("survey '" + in.survey.id.value() +
                                     "' has no RGB-D sensor in its manifest");
    }
    const auto get = [&](const char* name) -> const nlohmann::json& {
      return OptionTable::Get(rc.options, name);
    };
    slam::PipelineSpec spec;
    spec.variant = slam::PipelineVariant::kOdometryBearing;
    spec.seed = static_cast<uint64_t>(rc.seed);
    slam::OnlineStageOptions& o = spec.online;
    o.open_space_range_m = get("open_space_range_m");
    o.min_near_beams = get("min_near_beams");
    o.odometry.turn_speed_radps =
        in.manifest.motion ? in.manifest.motion->turn_speed_radps : 0.46;
    o.odometry.drift_rad_per_m = get("odometry.drift_rad_per_m");
    o.odometry.left_turn_scale = get("odometry.left_turn_scale");
    o.odometry.right_turn_scale = get("odometry.right_turn_scale");
    o.odometry.command_latency_s = get("odometry.command_latency_s");
    o.visual.max_features = get("visual.max_features");
    o.visual.max_abs_yaw_rad = get("visual.max_abs_yaw_rad");
    o.horizon.band_half_height_px = get("horizon.band_half_height_px");
    o.horizon.max_range_m = in.manifest.rgbd->max_range_m;
    o.horizon.min_range_m = in.manifest.rgbd->min_range_m;
    o.tinyslam.cell_size_m = get("tinyslam.cell_size_m");
    o.tinyslam.hole_width_m = get("tinyslam.hole_width_m");
    o.tinyslam.map_quality = get("tinyslam.map_quality");
    o.tinyslam.search.sigma_xy_m = get("tinyslam.search.sigma_xy_m");
    o.tinyslam.search.sigma_theta_rad = get("tinyslam.search.sigma_theta_rad");
    o.tinyslam.search.stop_count = get("tinyslam.search.stop_count");

    slam::OnlineSurvey survey;
    survey.encoder = in.odometry;
    survey.commands = in.commands;
    survey.sensors = SensorsOf(in);
    survey.frames.reserve(in.frames.size());
    for (const storage::StoredFrame& f : in.frames) {
      survey.frames.push_back({f.t, f.rgb_sha256, f.depth_sha256});
    }
    storage::FrameStore& frames = rc.frames;
    const slam::FrameLoader loader =
        [&frames](size_t,
                  const RgbdFrameRef& ref) -> StatusOr<slam::EncodedRgbdFrame> {
      RFS_ASSIGN_OR_RETURN(std::string rgb, frames.Get(ref.rgb_ref));
      RFS_ASSIGN_OR_RETURN(std::string depth, frames.Get(ref.depth_ref));
      slam::EncodedRgbdFrame f;
      f.rgb.assign(rgb.begin(), rgb.end());
      f.depth.assign(depth.begin(), depth.end());
      return f;
    };
    slam::OnlineRunHooks hooks;
    hooks.progress = rc.progress;
    hooks.cancelled = rc.stop_requested;
    RFS_ASSIGN_OR_RETURN(slam::OnlineTrajectory t,
                         slam::RunPipeline(spec, survey, loader, hooks));
    storage::RunResults r;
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

}  // namespace

namespace {

// The survey's own ground truth as a run: the reference an analyst builds a
// fingerprint map from before any SLAM run is registered (the simulator's
// ground truth is exact), and a row to compare the SLAM variants against.
// Not a SLAM variant: it reads groundtruth.csv and nothing else.
VariantDefinition GroundTruthVariant() {
  VariantDefinition v;
  v.name = "groundtruth";
  v.description =
      "The survey's ground truth (groundtruth.csv) as a run, for reference "
      "fingerprint maps and comparisons; fails when the survey has none.";
  v.options = OptionTable({});
  v.execute = [](RunContext& rc) -> StatusOr<storage::RunResults> {
    const auto& gt = rc.inputs.ground_truth;
    if (gt.size() < 2) {
      return FailedPreconditionError("survey '" + rc.inputs.survey.id.value() +
                                     "' has no ground truth (groundtruth.csv)");
    }
    const auto& info = rc.inputs.manifest.groundtruth;
    if (info && info->body != "base") {
      return FailedPreconditionError(
          "the ground truth is of the " + info->body +
          ", not the robot base; a camera trajectory cannot place WiFi "
          "scans without the camera_T_base the bundle lacks");
    }
    storage::RunResults r;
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
    rc.progress(1, "ground truth copied");
    return r;
  };
  return v;
}

}  // namespace

const VariantCatalog& BuiltInVariants() {
  static const VariantCatalog* catalog = [] {
    auto* c = new VariantCatalog;
    for (VariantDefinition v : {OdometryVariant(),
                                OdometryBearingVariant(),
                                GroundTruthVariant(),
                                RgbdVariant(),
                                DpSlamVariant(),
                                GraphVariant()}) {
      // A failure is a programmer error: the names are fixed here.
      if (!c->Add(std::move(v)).ok()) std::abort();
    }
    // Every base variant named here also has its `+qr` variant.
    for (const char* base :
         {"odometry", "odometry+bearing", "rgbd", "dpslam", "graph"}) {
      const VariantDefinition* b = c->Find(base);
      if (b == nullptr || !c->Add(MakeQrVariant(*b)).ok()) std::abort();
    }
    return c;
  }();
  return *catalog;
}

}  // namespace rfs::server::runs
