#include "sim/simulator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <set>

#include "core/ordered_prefetch.h"
#include "core/qr_landmark.h"
#include "core/version.h"
#include "ingest/bundle_writer.h"
#include "sim/internal/random.h"

namespace rfs::sim {
namespace {

using internal::StreamSeed;

constexpr int64_t kDayNs = 86'400'000'000'000;

struct EncodedFrame {
  Time t;
  std::string rgb_jpg;
  std::string depth_png;
  Status status;
};

// Frame i rendered and encoded; its noise depends on (seed, i) only, so the
// thread count that renders it never changes a byte.
EncodedFrame RenderFrame(const RgbdRenderer& renderer,
                         Time t,
                         const Rigid2d& pose,
                         size_t i,
                         const SimulationOptions& o) {
  EncodedFrame f;
  f.t = t;
  const RgbImage rgb =
      renderer.RenderRgb(pose, StreamSeed(o.seed, "rgb-frame", i));
  const DepthImage depth =
      renderer.RenderDepth(pose, StreamSeed(o.seed, "depth-frame", i));
  auto jpg = EncodeJpeg(rgb, o.jpeg_quality);
  auto png = EncodeDepthPng(depth, o.png_compression_level);
  if (!jpg.ok()) {
    f.status = jpg.status();
  } else if (!png.ok()) {
    f.status = png.status();
  } else {
    f.rgb_jpg = std::move(*jpg);
    f.depth_png = std::move(*png);
  }
  return f;
}

std::string FormatXy(const Eigen::Vector3d& p) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "(%.1f, %.1f)", p.x(), p.y());
  return buf;
}

// The floor plan a campus survey drives on (the robot's building and floor;
// a walk's ground floor of the first building, for the summary), and the
// building's index (-1 for a walk).
StatusOr<World> CampusFloor(const Campus& campus,
                            const SimulationOptions& o,
                            bool robot,
                            int& building) {
  building = -1;
  if (!robot) return campus.buildings.front().floor_plans.front();
  building = FindCampusBuilding(campus, o.campus_building);
  if (building < 0) {
    std::string names;
    for (const CampusBuilding& b : campus.buildings)
      names += (names.empty() ? "" : ", ") + b.name;
    return InvalidArgumentError("'" + o.campus_building +
                                    "' is not a building of " + campus.name +
                                    " (" + names + ")",
                                "campus_building");
  }
  const CampusBuilding& b = campus.buildings[building];
  if (o.campus_floor >= b.floors) {
    return InvalidArgumentError("building " + b.name + " has floors 0 to " +
                                    std::to_string(b.floors - 1),
                                "campus_floor");
  }
  return b.floor_plans[o.campus_floor];
}

std::string DefaultSurveyId(const SimulationOptions& o) {
  const bool robot = o.kind == SurveyKind::kRobot;
  std::string id = "sim-" + o.world;
  if (IsCampus(o.world) && robot) {
    id += "-" + o.campus_building + "-f" + std::to_string(o.campus_floor);
  }
  id += (robot ? "" : "-walk") + std::string("-s") + std::to_string(o.seed);
  if (o.phone) id += "-" + o.phone->name;
  return id;
}

// What scans a survey: a floor's radio model or a campus's.
struct ScanSource {
  RadioEnvironment env;
  std::optional<RadioModel> floor;
  std::optional<CampusRadioModel> campus;

  WifiScan Scan(Time t,
                const Eigen::Vector3d& receiver_m,
                uint64_t noise_seed,
                const PhoneModel* phone) const {
    return campus ? campus->Scan(t, receiver_m, noise_seed, phone)
                  : floor->Scan(t, receiver_m, noise_seed, phone);
  }
};

StatusOr<ScanSource> MakeScanSource(const World& world,
                                    const Campus* campus,
                                    const SimulationOptions& o) {
  ScanSource source;
  const uint64_t env_seed = o.environment_seed.value_or(o.seed);
  if (campus == nullptr) {
    source.env = MakeRadioEnvironment(world, o);
    RFS_ASSIGN_OR_RETURN(
        source.floor,
        RadioModel::Create(world, source.env.access_points, o.radio, env_seed));
    return source;
  }
  // The AP change as on a floor, over the campus's access points (their
  // positions with absolute heights), carried back to them by BSSID.
  World all;
  all.min_m = campus->min_m;
  all.max_m = campus->max_m;
  for (const CampusAccessPoint& ap : campus->access_points)
    all.access_points.push_back(ap.ap);
  source.env = MakeRadioEnvironment(all, o);
  std::vector<CampusAccessPoint> aps;
  for (const AccessPoint& changed : source.env.access_points) {
    for (const CampusAccessPoint& ap : campus->access_points) {
      if (ap.ap.bssid != changed.bssid) continue;
      aps.push_back(ap);
      aps.back().ap = changed;
    }
  }
  CampusRadioOptions radio = o.campus_radio;
  radio.radio = o.radio;
  radio.radio.shadowing_cell_m = std::max(radio.radio.shadowing_cell_m, 1.0);
  radio.radio.shadowing_correlation_m = std::max(
      radio.radio.shadowing_correlation_m, radio.radio.shadowing_cell_m);
  radio.radio.report_noise = false;
  RFS_ASSIGN_OR_RETURN(
      source.campus,
      CampusRadioModel::Create(*campus, std::move(aps), radio, env_seed));
  return source;
}

void Report(const ProgressFn& progress, double fraction) {
  if (progress) progress(std::clamp(fraction, 0.0, 1.0));
}

// The floor plan a survey runs on, and the campus around it when there is
// one.
struct SurveyWorld {
  std::optional<Campus> campus;
  int campus_building = -1;  // The robot's, on a campus.
  World world;
};

StatusOr<SurveyWorld> MakeSurveyWorld(const SimulationOptions& o, bool robot) {
  SurveyWorld w;
  if (IsCampus(o.world)) {
    RFS_ASSIGN_OR_RETURN(w.campus, MakeCampus(o.world));
    RFS_ASSIGN_OR_RETURN(w.world,
                         CampusFloor(*w.campus, o, robot, w.campus_building));
  } else {
    RFS_ASSIGN_OR_RETURN(w.world, MakeWorld(o.world));
  }
  if (!o.building_T_start && o.poster_texts.empty()) return w;
  if (o.building_T_start) w.world.building_T_start = *o.building_T_start;
  for (const auto& [poster_id, text] : o.poster_texts) {
    // A copy: clang 14 cannot capture a structured binding.
    const auto id = poster_id;
    auto it = std::find_if(
        w.world.posters.begin(), w.world.posters.end(), [&](const Poster& p) {
          return p.landmark.id.value() == id;
        });
    if (it == w.world.posters.end()) {
      return InvalidArgumentError(
          "world '" + w.world.name + "' has no landmark " + std::to_string(id),
          "poster_texts");
    }
    it->printed_text = text;
  }
  RFS_ASSIGN_OR_RETURN(w.world, CompleteWorld(std::move(w.world)));
  return w;
}

// How the survey moved: the robot's drive, with the renderer its frames
// need, or the person's walk (its truth only, in the result).
struct Motion {
  std::unique_ptr<RgbdRenderer> renderer;  // Robot surveys.
  DriveResult drive;                       // Without its truth.
};

StatusOr<Motion> SimulateMotion(const SimulationOptions& o,
                                const SurveyWorld& w,
                                Time t0,
                                const ProgressFn& progress,
                                SimulationResult& result) {
  const bool robot = o.kind == SurveyKind::kRobot;
  SimulationSummary& s = result.summary;
  Motion motion;
  if (robot) {
    RFS_ASSIGN_OR_RETURN(motion.renderer,
                         RgbdRenderer::Create(w.world, o.rgbd));
    Report(progress, 0.02);
    RFS_ASSIGN_OR_RETURN(
        motion.drive,
        SimulateDrive(
            w.world, *motion.renderer, o.drive, o.duration_s, t0, o.seed));
    const DriveResult& drive = motion.drive;
    result.truth = std::move(motion.drive.truth);
    s.distance_m = drive.distance_m;
    s.encoder_distance_m =
        drive.odometry.empty() ? 0 : drive.odometry.back().distance_m;
    s.collisions = drive.collisions;
    s.corner_turns = drive.corner_turns;
    s.avoidance_turns = drive.avoidance_turns;
  } else if (w.campus) {
    RFS_ASSIGN_OR_RETURN(
        result.truth,
        SimulateRouteWalk(
            w.campus->walk_route_m, o.walk, o.duration_s, t0, o.seed));
    s.distance_m = result.truth.back().distance_m;
  } else {
    RFS_ASSIGN_OR_RETURN(
        result.truth, SimulateWalk(w.world, o.walk, o.duration_s, t0, o.seed));
    s.distance_m = result.truth.back().distance_m;
  }
  if (w.campus && robot) {
    for (TruthSample& t : result.truth)
      t.z_m = o.campus_floor * w.campus->floor_height_m;
  }
  Report(progress, robot ? 0.06 : 0.3);
  return motion;
}

// The WiFi scans along the true path, one per scan period with jitter.
StatusOr<std::vector<WifiScan>> SimulateScans(const SimulationOptions& o,
                                              const SurveyWorld& w,
                                              Time t0,
                                              SimulationResult& result) {
  const bool robot = o.kind == SurveyKind::kRobot;
  SimulationSummary& s = result.summary;
  RFS_ASSIGN_OR_RETURN(
      const ScanSource radio,
      MakeScanSource(w.world, w.campus ? &*w.campus : nullptr, o));
  s.changed_bssid = radio.env.changed_bssid;
  s.change_description = radio.env.change_description;
  result.access_points = radio.env.access_points;
  s.access_points = static_cast<int>(radio.env.access_points.size());
  const double antenna_m =
      robot ? o.robot_antenna_height_m : o.walk.laptop_height_m;
  const PhoneModel* phone = o.phone ? &*o.phone : nullptr;
  std::vector<WifiScan> scans;
  internal::Rng timing(
      StreamSeed(o.seed, robot ? "scan-times" : "walk-scan-times"));
  std::set<Bssid> heard;
  for (int64_t k = 0;; ++k) {
    const double ts = 0.5 * o.scan_period_s + k * o.scan_period_s +
                      timing.Uniform(-o.scan_jitter_s, o.scan_jitter_s);
    if (ts > o.duration_s) break;
    const Time t = t0 + Duration::FromSeconds(ts);
    const Rigid2d pose = InterpolatePose(result.truth, t);
    const Eigen::Vector3d rx(
        pose.x(), pose.y(), InterpolateHeight(result.truth, t) + antenna_m);
    WifiScan scan = radio.Scan(
        t,
        rx,
        StreamSeed(
            o.seed, robot ? "wifi" : "walk-wifi", static_cast<uint64_t>(k)),
        phone);
    for (const WifiReading& r : scan.readings) heard.insert(r.bssid);
    s.wifi_readings += static_cast<int64_t>(scan.readings.size());
    scans.push_back(std::move(scan));
  }
  s.wifi_scans = static_cast<int64_t>(scans.size());
  s.access_points_heard = static_cast<int>(heard.size());
  return scans;
}

std::vector<GroundTruthPose> SampleGroundTruth(
    const SimulationOptions& o,
    const std::vector<TruthSample>& truth,
    Time t0) {
  std::vector<GroundTruthPose> groundtruth;
  const double period = 1.0 / o.groundtruth_rate_hz;
  for (int64_t k = 0; k * period <= o.duration_s + 1e-9; ++k) {
    const Time t = t0 + Duration::FromSeconds(k * period);
    Rigid3d pose = Rigid3d::FromRigid2(InterpolatePose(truth, t));
    const double z = InterpolateHeight(truth, t);
    if (z != 0) {
      pose = Rigid3d(
          Eigen::Vector3d(pose.translation().x(), pose.translation().y(), z),
          pose.rotation());
    }
    groundtruth.push_back({t, pose});
  }
  return groundtruth;
}

// `renderer` is null for a walk.
ingest::Manifest SurveyManifest(const SimulationOptions& o,
                                const SurveyWorld& w,
                                const RgbdRenderer* renderer,
                                Time t0,
                                const SimulationSummary& s) {
  const bool robot = o.kind == SurveyKind::kRobot;
  const uint64_t env_seed = o.environment_seed.value_or(o.seed);
  ingest::Manifest m;
  m.survey_id = SurveyId(s.survey_id);
  m.robot_id = robot ? "sim-wheelchair"
                     : (o.phone ? "sim-" + o.phone->name : "sim-laptop");
  m.building = "sim-" + w.world.name;
  m.floor = "3";
  if (w.campus) {
    m.levels = LevelsOf(*w.campus);
    m.building = robot ? w.campus->buildings[w.campus_building].name : "";
    m.floor = robot ? std::to_string(o.campus_floor) : "";
  }
  m.start_time = t0;
  m.created_by = "rfsurvey simulate " + std::string(VersionString()) +
                 " (world " + w.world.name + ", " +
                 std::string(SurveyKindName(o.kind)) + ", seed " +
                 std::to_string(o.seed) + ", environment seed " +
                 std::to_string(env_seed) +
                 (o.ap_change == ApChange::kNone
                      ? std::string()
                      : ", AP " + std::string(ApChangeName(o.ap_change))) +
                 (o.phone ? ", phone " + o.phone->name : std::string()) + ")";
  if (robot) {
    ingest::RgbdSensor rgbd;
    rgbd.rgb = o.rgbd.rgb;
    rgbd.depth = o.rgbd.depth;
    rgbd.depth_scale_m_per_unit = 0.001;
    rgbd.depth_registered = false;
    rgbd.camera_T_depth = renderer->camera_T_depth();
    rgbd.base_T_camera = renderer->base_T_camera();
    rgbd.min_range_m = o.rgbd.depth_noise.min_range_m;
    rgbd.max_range_m = o.rgbd.depth_noise.max_range_m;
    m.rgbd = rgbd;
    ingest::MotionSensor motion;
    motion.encoder_resolution_m = o.drive.encoder.resolution_m;
    motion.forward_speed_mps = o.drive.robot.forward_speed_mps;
    motion.backward_speed_mps = o.drive.robot.backward_speed_mps;
    motion.turn_speed_radps = o.drive.robot.turn_speed_radps;
    m.motion = motion;
    // The robot leaves a known place, as a real one leaves its dock.
    ingest::StartPose start;
    start.building_T_base = w.world.building_T_start;
    m.start_pose = start;
  }
  m.groundtruth = ingest::GroundTruthInfo{"building", "base", "simulation"};
  m.georeference = o.georeference;
  return m;
}

// Every stream but the frames: the robot's landmarks, commands and
// odometry, then the WiFi scans and the ground truth.
Status WriteRecords(const SimulationOptions& o,
                    const World& world,
                    const Motion& motion,
                    const std::vector<WifiScan>& scans,
                    const std::vector<GroundTruthPose>& groundtruth,
                    ingest::BundleWriter& writer,
                    SimulationSummary& s) {
  if (o.kind == SurveyKind::kRobot) {
    std::vector<ingest::LandmarkEntry> landmarks;
    // The registry lists the survey's landmarks; a code of another use
    // (poster_texts with text that is no landmark) is not one of them.
    for (const Poster& p : world.posters) {
      if (!ParseQrLandmark(p.Text()).ok()) continue;
      landmarks.push_back({p.Text(), p.code_side_m});
    }
    RFS_RETURN_IF_ERROR(writer.WriteLandmarks(landmarks));
    s.landmarks = static_cast<int>(landmarks.size());
    RFS_RETURN_IF_ERROR(writer.Write<streams::Commands>(motion.drive.commands));
    RFS_RETURN_IF_ERROR(writer.Write<streams::Odometry>(motion.drive.odometry));
  }
  RFS_RETURN_IF_ERROR(writer.Write<streams::Wifi>(scans));
  return writer.Write<streams::GroundTruth>(groundtruth);
}

// The RGB-D frames, rendered on o.threads threads and written in order;
// returns how many.
StatusOr<int64_t> WriteFrames(const SimulationOptions& o,
                              const RgbdRenderer& renderer,
                              const std::vector<TruthSample>& truth,
                              Time t0,
                              const ProgressFn& progress,
                              ingest::BundleWriter& writer) {
  std::vector<Time> times;
  std::vector<Rigid2d> poses;
  const double period = 1.0 / o.frame_rate_hz;
  for (int64_t k = 0; k * period <= o.duration_s + 1e-9; ++k) {
    times.push_back(t0 + Duration::FromSeconds(k * period));
    poses.push_back(InterpolatePose(truth, times.back()));
  }
  // Rendered on o.threads threads while this one writes them in order.
  OrderedPrefetch<EncodedFrame> pipeline(
      times.size(),
      o.threads,
      static_cast<size_t>(2 * o.threads + 2),
      [&](size_t i, int) {
        return RenderFrame(renderer, times[i], poses[i], i, o);
      });
  for (size_t i = 0; i < times.size(); ++i) {
    EncodedFrame f = pipeline.Take(i);
    RFS_RETURN_IF_ERROR(f.status);
    RFS_RETURN_IF_ERROR(writer.AddFrame(f.t, f.rgb_jpg, "jpg", f.depth_png));
    Report(progress, 0.06 + 0.92 * static_cast<double>(i + 1) / times.size());
  }
  return static_cast<int64_t>(times.size());
}

}  // namespace

std::string_view SurveyKindName(SurveyKind kind) {
  return kind == SurveyKind::kRobot ? "robot" : "next-day";
}

StatusOr<SurveyKind> ParseSurveyKind(std::string_view text) {
  if (text == "robot") return SurveyKind::kRobot;
  if (text == "next-day") return SurveyKind::kNextDayWalk;
  return InvalidArgumentError(
      "'" + std::string(text) + "' is not a survey kind (robot, next-day)",
      "walk");
}

std::string_view ApChangeName(ApChange change) {
  switch (change) {
    case ApChange::kNone:
      return "none";
    case ApChange::kMoved:
      return "moved";
    case ApChange::kOff:
      return "off";
  }
  return "none";
}

StatusOr<ApChange> ParseApChange(std::string_view text) {
  if (text == "none") return ApChange::kNone;
  if (text == "moved") return ApChange::kMoved;
  if (text == "off") return ApChange::kOff;
  return InvalidArgumentError(
      "'" + std::string(text) + "' is not an AP change (none, moved, off)",
      "ap_change");
}

Status SimulationOptions::Validate() const {
  auto bad = [](const char* field, const std::string& why) {
    return InvalidArgumentError(why, field);
  };
  if (!(duration_s >= 1 && duration_s <= 24 * 3600))
    return bad("duration_s", "must be within [1, 86400] s");
  if (!(frame_rate_hz > 0 && frame_rate_hz <= 60))
    return bad("frame_rate_hz", "must be within (0, 60] Hz");
  if (!(groundtruth_rate_hz >= 1 && groundtruth_rate_hz <= 1000))
    return bad("groundtruth_rate_hz", "must be within [1, 1000] Hz");
  if (!(scan_period_s >= 0.2 && scan_period_s <= 60))
    return bad("scan_period_s", "must be within [0.2, 60] s");
  if (!(scan_jitter_s >= 0 && scan_jitter_s < 0.5 * scan_period_s))
    return bad("scan_jitter_s", "must be within [0, scan_period_s / 2)");
  if (!(robot_antenna_height_m > 0 && robot_antenna_height_m < 3))
    return bad("robot_antenna_height_m", "must be within (0, 3) m");
  if (!(ap_move_m > 0 && ap_move_m <= 100))
    return bad("ap_move_m", "must be within (0, 100] m");
  if (jpeg_quality < 1 || jpeg_quality > 100)
    return bad("jpeg_quality", "must be within [1, 100]");
  if (png_compression_level < 0 || png_compression_level > 9)
    return bad("png_compression_level", "must be within [0, 9]");
  if (threads < 1 || threads > 64)
    return bad("threads", "must be within [1, 64]");
  if (start_time.ns() < 0) return bad("start_time", "must not be before 1970");
  if (!survey_id.empty())
    RFS_RETURN_IF_ERROR(ValidateSurveyId(survey_id).WithContext("survey_id"));
  RFS_RETURN_IF_ERROR(rgbd.Validate());
  RFS_RETURN_IF_ERROR(drive.Validate());
  RFS_RETURN_IF_ERROR(radio.Validate());
  RFS_RETURN_IF_ERROR(walk.Validate());
  RFS_RETURN_IF_ERROR(campus_radio.Validate());
  if (phone) RFS_RETURN_IF_ERROR(phone->Validate());
  if (!(campus_floor >= 0 && campus_floor <= 200))
    return bad("campus_floor", "must be within [0, 200]");
  return Status::Ok();
}

RadioEnvironment MakeRadioEnvironment(const World& world,
                                      const SimulationOptions& options) {
  RadioEnvironment env;
  env.access_points = world.access_points;
  if (options.ap_change == ApChange::kNone || env.access_points.empty())
    return env;
  // The changed AP is one inside the floor plan, chosen by the environment
  // seed, so that a walk and its survey agree on which.
  const uint64_t env_seed = options.environment_seed.value_or(options.seed);
  std::vector<size_t> inside;
  for (size_t i = 0; i < env.access_points.size(); ++i) {
    const Eigen::Vector2d p = env.access_points[i].position_m.head<2>();
    if ((p.array() >= world.min_m.array()).all() &&
        (p.array() <= world.max_m.array()).all())
      inside.push_back(i);
  }
  if (inside.empty()) inside.push_back(0);
  internal::Rng rng(StreamSeed(env_seed, "ap-change"));
  const size_t index = inside[rng.Bits() % inside.size()];
  AccessPoint& ap = env.access_points[index];
  env.changed_bssid = ap.bssid;
  if (options.ap_change == ApChange::kOff) {
    env.change_description = ap.bssid.ToString() + " (" + ap.ssid + ") at " +
                             FormatXy(ap.position_m) + " switched off";
    env.access_points.erase(env.access_points.begin() +
                            static_cast<long>(index));
    return env;
  }
  // Moved along x, towards the side with more floor.
  const double mid = 0.5 * (world.min_m.x() + world.max_m.x());
  const double sign = ap.position_m.x() < mid ? 1.0 : -1.0;
  const Eigen::Vector3d from = ap.position_m;
  ap.position_m.x() += sign * options.ap_move_m;
  env.change_description = ap.bssid.ToString() + " (" + ap.ssid +
                           ") moved from " + FormatXy(from) + " to " +
                           FormatXy(ap.position_m);
  return env;
}

StatusOr<SimulationResult> Simulate(const SimulationOptions& o,
                                    const std::filesystem::path& output,
                                    const ProgressFn& progress) {
  const auto wall_start = std::chrono::steady_clock::now();
  RFS_RETURN_IF_ERROR(o.Validate());
  const bool robot = o.kind == SurveyKind::kRobot;
  RFS_ASSIGN_OR_RETURN(const SurveyWorld w, MakeSurveyWorld(o, robot));
  const Time t0 =
      robot ? o.start_time : o.start_time + Duration::FromNs(kDayNs);

  SimulationResult result;
  SimulationSummary& s = result.summary;
  s.world = w.campus && !robot ? w.campus->name : w.world.name;
  s.kind = o.kind;
  s.duration_s = o.duration_s;
  s.survey_id = !o.survey_id.empty() ? o.survey_id : DefaultSurveyId(o);
  RFS_ASSIGN_OR_RETURN(const Motion motion,
                       SimulateMotion(o, w, t0, progress, result));
  RFS_ASSIGN_OR_RETURN(const std::vector<WifiScan> scans,
                       SimulateScans(o, w, t0, result));
  const std::vector<GroundTruthPose> groundtruth =
      SampleGroundTruth(o, result.truth, t0);

  ingest::BundleWriterOptions wo;
  wo.zstd = o.zstd;
  RFS_ASSIGN_OR_RETURN(
      auto writer,
      ingest::BundleWriter::Create(
          output, SurveyManifest(o, w, motion.renderer.get(), t0, s), wo));
  RFS_RETURN_IF_ERROR(
      WriteRecords(o, w.world, motion, scans, groundtruth, *writer, s));
  if (robot) {
    RFS_ASSIGN_OR_RETURN(
        s.frames,
        WriteFrames(o, *motion.renderer, result.truth, t0, progress, *writer));
  }
  RFS_ASSIGN_OR_RETURN(result.manifest, writer->Finish());
  std::error_code ec;
  s.output_bytes = std::filesystem::file_size(output, ec);
  if (ec)
    return IoError("cannot stat the bundle: " + ec.message(), output.string());
  Report(progress, 1.0);
  s.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() -
                                              wall_start)
                    .count();
  return result;
}

}  // namespace rfs::sim
