// The `*+qr` variants (paper section III-E): any variant's trajectory
// registered to the building with the survey's QR landmark sightings.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "slam/image_io.h"
#include "slam/pose_graph/graph_io.h"
#include "slam/pose_graph/qr_registration.h"
#include "slam/qr_detection.h"
#include "slam/qr_pose.h"
#include "slam/variants/variants.h"

namespace rfs::slam {
namespace {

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

const OptionSchema<QrVariantOptions>& QrVariantSchema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<QrVariantOptions>();
    s->Add("source_run",
           RFS_OPTION_FIELD(source_run),
           {.min = 0,
            .max = 9.2e18,
            .doc = "The run whose map-frame trajectory is registered (a run "
                   "of the base variant of this survey; the new run links "
                   "to it). 0 runs the base variant first, in this job, "
                   "with these options and seed."})
        .Include("qr", RFS_OPTION_FIELD(schedule), QrScheduleOptions::Schema())
        .Add("qr.upscale",
             RFS_OPTION_FIELD(upscale),
             {.doc = "Try a 2x upscaled frame when nothing decodes at native "
                     "resolution (reads codes from 4-7 m, about 10 times the "
                     "cost on such frames)."})
        .Include(
            "qr", RFS_OPTION_FIELD(detection), QrDetectionOptions::Schema())
        .Include("qr", RFS_OPTION_FIELD(pose), QrPoseOptions::Schema())
        .Include("qr",
                 RFS_OPTION_FIELD(registration),
                 QrRegistrationOptions::Schema())
        .Add("qr.use_start_pose",
             RFS_OPTION_FIELD(use_start_pose),
             {.doc = "Hold the run's first pose at the manifest's start_pose "
                     "(where the robot left, with its stated std) beside the "
                     "codes, when the bundle gives one: the stretch before "
                     "the first code is then fixed at both ends instead of "
                     "extrapolated."});
    return s;
  }();
  return *schema;
}

// The registered pose at t, interpolated between the poses around it
// (clamped at the ends).
Rigid2d PoseAt(const std::vector<OdometryPose>& poses, Time t) {
  auto it = std::lower_bound(
      poses.begin(), poses.end(), t, [](const OdometryPose& p, Time v) {
        return p.t < v;
      });
  if (it == poses.begin()) return poses.front().odom_T_base;
  if (it == poses.end()) return poses.back().odom_T_base;
  const OdometryPose& b = *it;
  const OdometryPose& a = *(it - 1);
  const double f = b.t == a.t ? 0.0
                              : static_cast<double>((t - a.t).ns()) /
                                    static_cast<double>((b.t - a.t).ns());
  return Interpolate(a.odom_T_base, b.odom_T_base, f);
}

double Round(double x, double unit) { return std::round(x / unit) * unit; }

// What the QR stage found in the frames.
struct QrScan {
  std::vector<slam::QrAbsoluteObservation> observations;
  std::vector<Rigid2d> base_T_qr;  // Per observation.
  int sightings = 0;               // Decoded codes, landmark or not.
  int frames_examined = 0;
  int frames_with_codes = 0;
  double detection_ms = 0;
  // Text that is no landmark: count per text, and the codec's message.
  std::map<std::string, std::pair<int, std::string>> warnings;
  // Landmark sightings whose relative pose failed: count per reason.
  std::map<std::string, int> pose_failures;
};

StatusOr<QrScan> ScanSurvey(
    const VariantInput& rc,
    const QrVariantOptions& qr,
    const std::function<void(double, std::string_view)>& progress) {
  const SurveyData& in = rc.survey;
  const RgbdSensor& sensor = *in.rgbd;
  slam::RgbdGeometry geometry;
  geometry.rgb = sensor.rgb;
  geometry.depth = sensor.depth;
  geometry.camera_T_depth = sensor.camera_T_depth;
  geometry.base_T_camera = sensor.base_T_camera;
  const std::map<int64_t, double>& printed_side_m = in.landmark_side_m;
  slam::QrDetectionOptions detection = qr.detection;
  if (!qr.upscale) detection.upscale_factors.clear();
  slam::QrPoseOptions pose_options = qr.pose;
  pose_options.seed = static_cast<uint64_t>(rc.seed) + 1;
  const slam::QrScheduleOptions& schedule = qr.schedule;

  QrScan scan;
  const auto load = [&rc](const std::string& sha) -> StatusOr<std::string> {
    return rc.survey.read_image(sha);
  };
  const auto bytes = [](const std::string& s) {
    return std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(s.data()),
                                    s.size());
  };
  const auto detect = [&](size_t i) -> StatusOr<slam::QrFrameDetections> {
    if (rc.hooks.Cancelled()) {
      return CancelledError("the run was stopped");
    }
    const RgbdFrameRef& f = in.Get<streams::Frames>()[i];
    const std::string where = "frames[" + std::to_string(i) + "]";
    RFS_ASSIGN_OR_RETURN(const std::string rgb_bytes, load(f.rgb_ref));
    auto rgb = slam::DecodeRgb(bytes(rgb_bytes));
    if (!rgb.ok()) return rgb.status().WithContext(where + ".rgb");
    RFS_ASSIGN_OR_RETURN(slam::QrDetectionResult found,
                         slam::DetectQrCodes(*rgb, detection));
    scan.detection_ms += found.elapsed_ms;
    slam::QrFrameDetections out;
    out.sightings = found.sightings;
    out.candidates = found.candidates;
    if (found.sightings.empty()) return out;
    ++scan.frames_with_codes;
    std::optional<DepthImage> depth;
    for (const slam::QrSighting& q : found.sightings) {
      ++scan.sightings;
      if (!q.landmark) {
        auto& w = scan.warnings[q.text];
        ++w.first;
        w.second = q.warning;
        continue;
      }
      if (!depth && !f.depth_ref.empty()) {
        RFS_ASSIGN_OR_RETURN(const std::string d, load(f.depth_ref));
        auto decoded =
            slam::DecodeDepth(bytes(d), sensor.depth_scale_m_per_unit);
        if (!decoded.ok()) {
          return decoded.status().WithContext(where + ".depth");
        }
        depth = std::move(*decoded);
      }
      const auto side = printed_side_m.find(q.landmark->id.value());
      auto relative = slam::EstimateQrRelativePose(
          q,
          depth ? &*depth : nullptr,
          geometry,
          side == printed_side_m.end() ? std::nullopt
                                       : std::optional<double>(side->second),
          pose_options);
      if (!relative.ok()) {
        if (relative.status().code() == StatusCode::kInvalidArgument) {
          return relative.status().WithContext(where);
        }
        ++scan.pose_failures[relative.status().message()];
        continue;
      }
      RFS_ASSIGN_OR_RETURN(slam::QrAbsoluteObservation o,
                           slam::AbsoluteFromSighting(
                               *q.landmark, *relative, f.t, pose_options));
      o.text = q.text;
      scan.observations.push_back(std::move(o));
      scan.base_T_qr.push_back(relative->base_T_qr);
    }
    return out;
  };
  RFS_ASSIGN_OR_RETURN(
      slam::QrScanResult result,
      slam::ScanFramesForQr(
          in.Get<streams::Frames>().size(), {}, detect, schedule, progress));
  scan.frames_examined = result.frames_examined;
  // ScanFramesForQr examines frames wave by wave; the registration wants
  // the observations in time order (stable: one frame's codes keep theirs).
  std::vector<size_t> order(scan.observations.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return scan.observations[a].t < scan.observations[b].t;
  });
  QrScan sorted = scan;
  for (size_t i = 0; i < order.size(); ++i) {
    sorted.observations[i] = scan.observations[order[i]];
    sorted.base_T_qr[i] = scan.base_T_qr[order[i]];
  }
  return sorted;
}

// Per landmark, after the solve: where the registered run puts the code
// (the registered pose at each sighting times base_T_qr) against where its
// text says it is, and the robot-pose residuals of its sightings.
nlohmann::json LandmarkResiduals(const QrScan& scan,
                                 const slam::QrRegistration& reg) {
  struct Acc {
    std::string text;
    int sightings = 0, used = 0, rejected = 0;
    double sum_res2 = 0, max_res = 0, sum_white2 = 0, sum_weight = 0;
    Eigen::Vector2d sum_code = Eigen::Vector2d::Zero();
    Eigen::Vector2d text_xy = Eigen::Vector2d::Zero();
  };
  std::map<int64_t, Acc> by_id;
  for (const slam::QrFactorReport& r : reg.factors) {
    const slam::QrAbsoluteObservation& o = scan.observations[r.observation];
    Acc& a = by_id[o.landmark_id.value()];
    a.text = o.text;
    ++a.sightings;
    const Rigid2d registered = PoseAt(reg.building_T_base, o.t);
    // The code's position the text gives: building_T_base * base_T_qr of
    // the observation itself.
    a.text_xy =
        (o.building_T_base * scan.base_T_qr[r.observation]).translation();
    a.sum_code += (registered * scan.base_T_qr[r.observation]).translation();
    if (r.rejected) ++a.rejected;
    if (!r.used) continue;
    ++a.used;
    const double res =
        (registered.translation() - o.building_T_base.translation()).norm();
    a.sum_res2 += res * res;
    a.max_res = std::max(a.max_res, res);
    a.sum_white2 += r.whitened_error * r.whitened_error;
    a.sum_weight += r.weight;
  }
  nlohmann::json out = nlohmann::json::array();
  for (const auto& [id, a] : by_id) {
    const Eigen::Vector2d code = a.sum_code / a.sightings;
    nlohmann::json j = {
        {"landmark", id},
        {"text", a.text},
        {"sightings", a.sightings},
        {"used", a.used},
        {"rejected", a.rejected},
        {"code_offset_m", Round((code - a.text_xy).norm(), 1e-4)},
    };
    if (a.used > 0) {
      j["rms_pose_residual_m"] = Round(std::sqrt(a.sum_res2 / a.used), 1e-4);
      j["max_pose_residual_m"] = Round(a.max_res, 1e-4);
      j["rms_whitened_error"] = Round(std::sqrt(a.sum_white2 / a.used), 1e-4);
      j["mean_weight"] = Round(a.sum_weight / a.used, 1e-4);
    }
    out.push_back(std::move(j));
  }
  return out;
}

// The trajectory to register: the source run's, or the base variant's run
// first (its progress the first half of this run's).
struct SourceTrajectory {
  std::vector<VariantPose> poses;
  nlohmann::json json;  // What it came from, for the summary.
  double progress_after = 0;
};

StatusOr<SourceTrajectory> TrajectoryToRegister(const Variant& base,
                                                const VariantInput& rc,
                                                const QrVariantOptions& qr) {
  SourceTrajectory out;
  out.poses = rc.source_map_poses;
  if (out.poses.empty()) {
    const VariantInput sub{
        rc.survey, rc.options, rc.seed, {}, rc.hooks.Within(0, 0.5)};
    RFS_ASSIGN_OR_RETURN(VariantResult b, base.run(sub));
    out.poses = std::move(b.map_poses);
    const nlohmann::json bs =
        nlohmann::json::parse(b.summary_json, nullptr, false);
    out.json = {{"variant", base.name},
                {"run", nullptr},
                {"summary", bs.is_discarded() ? nlohmann::json() : bs}};
    out.progress_after = 0.5;
  } else {
    // Any run of the survey may be the source (its variant is in its own
    // record; the run links to it).
    out.json = {{"run", qr.source_run}};
  }
  if (out.poses.size() < 2) {
    return FailedPreconditionError("the " + base.name +
                                   " trajectory has fewer than two poses");
  }
  return out;
}

// The manifest's start pose as a prior on the first pose, when asked for.
std::optional<slam::KnownStart> StartPrior(const SurveyData& in,
                                           const QrVariantOptions& qr) {
  if (!in.start_pose || !qr.use_start_pose) return std::nullopt;
  const StartPose& p = *in.start_pose;
  const double sp = p.position_std_m;
  const double sh = p.heading_std_deg * std::numbers::pi / 180;
  return slam::KnownStart{
      p.building_T_base,
      Eigen::Vector3d(sp * sp, sp * sp, sh * sh).asDiagonal()};
}

nlohmann::json QrSummary(const SurveyData& in,
                         const QrScan& scan,
                         const slam::QrRegistration& reg,
                         const nlohmann::json& source,
                         bool start_pose_used) {
  std::map<std::string, int> why_not;
  for (const slam::QrFactorReport& f : reg.factors) {
    if (!f.used && !f.rejected) ++why_not[f.why_not];
  }
  nlohmann::json warnings = nlohmann::json::array();
  for (const auto& [text, w] : scan.warnings) {
    warnings.push_back(
        {{"text", text}, {"sightings", w.first}, {"warning", w.second}});
  }
  nlohmann::json not_used = nlohmann::json::object();
  for (const auto& [why, n] : why_not) not_used[why] = n;
  for (const auto& [why, n] : scan.pose_failures) {
    not_used["no relative pose: " + why] = n;
  }
  const slam::PoseGraphSummary& s = reg.summary;
  const Rigid2d& bm = reg.building_T_map;
  return nlohmann::json{
      {"text", reg.Summary()},
      {"source", source},
      {"frames_examined", scan.frames_examined},
      {"frames", in.Get<streams::Frames>().size()},
      {"frames_with_codes", scan.frames_with_codes},
      {"detection_ms", Round(scan.detection_ms, 0.1)},
      {"sightings",
       {{"found", scan.sightings},
        {"landmark_sightings_with_pose", scan.observations.size()},
        {"used", reg.sightings_used},
        {"rejected", reg.sightings_rejected},
        {"not_used", not_used},
        {"landmarks_used", reg.landmarks_used}}},
      {"warnings", warnings},
      {"qr_residuals", LandmarkResiduals(scan, reg)},
      {"start_pose_used", start_pose_used},
      {"keyframes", reg.keyframes.size()},
      {"building_T_map",
       {{"x_m", bm.translation().x()},
        {"y_m", bm.translation().y()},
        {"theta_rad", bm.theta()}}},
      {"solver",
       {{"text", s.Summary()},
        {"optimizer", slam::PoseGraphOptimizerName(s.optimizer)},
        {"nodes", s.nodes},
        {"edges", s.edges},
        {"priors", s.priors},
        {"iterations", s.iterations},
        {"initial_cost", s.initial_cost},
        {"final_cost", s.final_cost},
        {"termination", s.termination},
        {"usable", s.usable},
        {"solve_s", s.solve_s}}}};
}

StatusOr<VariantResult> RunQr(const Variant& base, const VariantInput& rc) {
  const SurveyData& in = rc.survey;
  if (!in.rgbd) {
    return FailedPreconditionError("survey '" + in.id +
                                   "' has no RGB-D sensor in its manifest: "
                                   "no frames to read QR codes from");
  }
  // The base's options come first, then the QR ones.
  QrVariantOptions qr = QrVariantSchema().defaults();
  QrVariantSchema().Apply(rc.options, qr, base.options.size());
  RFS_RETURN_IF_ERROR(qr.registration.Validate().WithContext("qr"));
  RFS_ASSIGN_OR_RETURN(const SourceTrajectory source,
                       TrajectoryToRegister(base, rc, qr));
  std::vector<OdometryPose> map_T_base;
  map_T_base.reserve(source.poses.size());
  for (const VariantPose& p : source.poses) {
    map_T_base.push_back({p.t, p.frame_T_base.ToRigid2()});
  }

  const double from = source.progress_after;
  rc.hooks.Report(from, "reading QR codes");
  RFS_ASSIGN_OR_RETURN(
      QrScan scan, ScanSurvey(rc, qr, rc.hooks.Within(from, 0.95).progress));
  if (rc.hooks.Cancelled()) return CancelledError("the run was stopped");

  rc.hooks.Report(0.95, "optimising the pose graph");
  const std::optional<slam::KnownStart> start = StartPrior(in, qr);
  auto registered = slam::RegisterTrajectoryWithQr(
      map_T_base, scan.observations, qr.registration, start);
  if (!registered.ok()) {
    return Status(
        registered.status().code(),
        registered.status().message() + " (" + std::to_string(scan.sightings) +
            " codes decoded in " + std::to_string(scan.frames_examined) +
            " frames examined, " + std::to_string(scan.observations.size()) +
            " landmark sightings with a pose)",
        registered.status().context());
  }
  const slam::QrRegistration& reg = *registered;
  VariantResult r;
  const Rigid2d map_T_building = reg.building_T_map.inverse();
  for (size_t i = 0; i < source.poses.size(); ++i) {
    const VariantPose& p = source.poses[i];
    const Rigid2d& b = reg.building_T_base[i].odom_T_base;
    r.building_poses.push_back({p.t, Rigid3d::FromRigid2(b), p.source});
    r.map_poses.push_back(
        {p.t, Rigid3d::FromRigid2(map_T_building * b), p.source});
  }
  RFS_ASSIGN_OR_RETURN(
      std::string g2o,
      slam::FormatPoseGraph(reg.graph, slam::PoseGraphFormat::kG2o));
  r.artifacts.push_back({"graph.g2o", "text/plain", std::move(g2o)});
  r.summary_json =
      QrSummary(in, scan, reg, source.json, start.has_value()).dump();
  rc.hooks.Report(1, "registered to the building");
  return r;
}

}  // namespace

Variant MakeQrVariant(const Variant& base) {
  Variant v;
  v.name = base.name + "+qr";
  v.description = "The " + base.name +
                  " trajectory registered to the building with the QR "
                  "landmarks of the survey's frames in a pose graph (paper "
                  "section III-E, Fig. 3c/d); from the run named by "
                  "source_run, or the " +
                  base.name + " variant run first.";
  v.inputs = base.inputs;
  v.inputs.Add(VariantInputs::Of<streams::Frames>()).WithLandmarks();
  v.options = base.options.Concat(QrVariantSchema());
  v.run = [base](const VariantInput& rc) { return RunQr(base, rc); };
  return v;
}

}  // namespace rfs::slam
