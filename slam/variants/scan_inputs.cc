// The inputs and outputs shared by the scan-matching variants (dpslam,
// graph): the motion input, depth horizon scans or laser scans, and the
// stored trajectory and occupancy grid.
#include "slam/variants/scan_inputs.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <span>
#include <variant>

#include "core/image.h"
#include "slam/horizon_scan.h"
#include "slam/image_io.h"

namespace rfs::slam {

std::string DefaultBySource(const OptionValue& laser,
                            const OptionValue& depth) {
  const auto number = [](const OptionValue& v) {
    return std::holds_alternative<double>(v)
               ? std::get<double>(v)
               : static_cast<double>(std::get<int64_t>(v));
  };
  char buffer[128];
  std::snprintf(buffer,
                sizeof(buffer),
                " -1 (default): %g for laser scans, %g for depth horizon "
                "scans.",
                number(laser),
                number(depth));
  return buffer;
}

namespace {

// The motion input: the named variant run with its default options on the
// same survey and seed; its progress takes [0, span] of the job's.
StatusOr<std::vector<OdometryPose>> MotionInput(const VariantInput& rc,
                                                const std::string& name,
                                                double span,
                                                std::string* summary) {
  const Variant* v = BuiltInVariants().Find(name);
  if (v == nullptr) return InternalError("no built-in variant " + name);
  const OptionValues options = v->options.Defaults();
  const VariantInput inner{
      rc.survey, options, rc.seed, {}, rc.hooks.Within(0, span, name + ": ")};
  RFS_ASSIGN_OR_RETURN(VariantResult r, v->run(inner));
  nlohmann::json s = nlohmann::json::parse(r.summary_json, nullptr, false);
  if (s.is_object() && s.contains("text") && s["text"].is_string()) {
    *summary = s["text"].get<std::string>();
  }
  std::vector<OdometryPose> poses;
  poses.reserve(r.map_poses.size());
  for (const VariantPose& p : r.map_poses) {
    poses.push_back({p.t, p.frame_T_base.ToRigid2()});
  }
  return poses;
}

// Horizon scans of every depth frame (base frame), progress in [from, to].
StatusOr<std::vector<Scan2d>> HorizonScans(const VariantInput& rc,
                                           double from,
                                           double to,
                                           int* empty_scans) {
  const SurveyData& in = rc.survey;
  const RgbdSensor& sensor = *in.rgbd;
  slam::HorizonScanOptions o;
  o.max_range_m = sensor.max_range_m;
  o.min_range_m = sensor.min_range_m;
  RFS_ASSIGN_OR_RETURN(
      slam::HorizonScanner scanner,
      slam::HorizonScanner::Create(
          sensor.depth, sensor.base_T_camera * sensor.camera_T_depth, o));
  std::vector<Scan2d> scans;
  scans.reserve(in.Get<streams::Frames>().size());
  *empty_scans = 0;
  for (size_t i = 0; i < in.Get<streams::Frames>().size(); ++i) {
    if (rc.hooks.Cancelled()) {
      return CancelledError("dpslam cancelled while making horizon scans");
    }
    const RgbdFrameRef& f = in.Get<streams::Frames>()[i];
    const std::string context = "frame " + std::to_string(i);
    StatusOr<std::string> bytes = in.read_image(f.depth_ref);
    if (!bytes.ok()) return bytes.status().WithContext(context);
    StatusOr<DepthImage> depth = slam::DecodeDepth(
        std::span<const uint8_t>(
            reinterpret_cast<const uint8_t*>(bytes->data()), bytes->size()),
        sensor.depth_scale_m_per_unit);
    if (!depth.ok()) return depth.status().WithContext(context + ": depth");
    StatusOr<slam::HorizonScan> h = scanner.Convert(*depth, f.t);
    if (!h.ok()) return h.status().WithContext(context + ": depth");
    if (h->stats.beams_with_return == 0) ++*empty_scans;
    if (!scans.empty() && h->scan.t <= scans.back().t) continue;
    scans.push_back(std::move(h->scan));
    rc.hooks.Report(
        from + (to - from) * static_cast<double>(i + 1) /
                   static_cast<double>(in.Get<streams::Frames>().size()),
        "horizon scans");
  }
  return scans;
}

// The map for viewers: unknown mid grey, free white, walls black.
StatusOr<std::vector<uint8_t>> MapPng(const slam::OccupancyGrid& grid) {
  RgbImage image;
  image.width_px = grid.width_cells;
  image.height_px = grid.height_cells;
  image.bgr.resize(static_cast<size_t>(image.width_px) * image.height_px * 3);
  for (int j = 0; j < grid.height_cells; ++j) {
    for (int i = 0; i < grid.width_cells; ++i) {
      const float p = grid.at(i, j);
      const uint8_t v =
          p < 0 ? 205
                : static_cast<uint8_t>(std::lround(
                      255.0 * (1.0 - std::clamp<double>(p, 0.0, 1.0))));
      // Row j = 0 is the south edge: the image's bottom row.
      uint8_t* px = image.at(i, grid.height_cells - 1 - j);
      px[0] = px[1] = px[2] = v;
    }
  }
  return slam::EncodePng(image);
}

}  // namespace

VariantInputs ScanVariantInputs() {
  return WithOdometryStreams(
      VariantInputs::Of<streams::Frames, streams::Scans>());
}

StatusOr<ScanInputs> LoadScanInputs(const VariantInput& rc,
                                    const slam::ScanInputOptions& options) {
  const SurveyData& in = rc.survey;
  const std::string& motion = options.motion;
  ScanInputs out;
  out.scan_source = options.scans;
  if (out.scan_source == "auto") {
    out.scan_source = in.rgbd && !in.Get<streams::Frames>().empty() ? "depth"
                      : !in.Get<streams::Scans>().empty()           ? "laser"
                                                                    : "";
  }
  if (out.scan_source.empty() ||
      (out.scan_source == "depth" &&
       (!in.rgbd || in.Get<streams::Frames>().empty()))) {
    return FailedPreconditionError(
        "survey '" + in.id + "' has no RGB-D frames for horizon scans" +
        (out.scan_source.empty() ? " and no laser scans" : ""));
  }
  if (out.scan_source == "laser" && in.Get<streams::Scans>().empty()) {
    return FailedPreconditionError("survey '" + in.id + "' has no laser scans");
  }
  // A laser log's robot has no depth frames for the online stage: its
  // motion input is its own odometry.
  out.motion_name = out.scan_source == "laser" ? "odometry" : motion;
  RFS_ASSIGN_OR_RETURN(
      out.motion, MotionInput(rc, out.motion_name, 0.4, &out.motion_summary));
  if (out.motion.size() < 2) {
    return FailedPreconditionError("the motion input (" + out.motion_name +
                                   ") has fewer than two poses");
  }
  if (out.scan_source == "depth") {
    RFS_ASSIGN_OR_RETURN(out.scans,
                         HorizonScans(rc, 0.4, 0.5, &out.empty_scans));
  } else {
    out.scans = in.Get<streams::Scans>();
    if (in.laser) out.base_T_laser = in.laser->base_T_laser;
  }
  return out;
}

Status StoreScanRun(const std::vector<OdometryPose>& trajectory,
                    const slam::OccupancyGrid& map,
                    const std::string& source,
                    VariantResult& r) {
  r.map_poses.reserve(trajectory.size());
  for (const OdometryPose& p : trajectory) {
    if (!r.map_poses.empty() && p.t <= r.map_poses.back().t) continue;
    r.map_poses.push_back({p.t, Rigid3d::FromRigid2(p.odom_T_base), source});
  }
  // occupancy.pgm/.yaml for `rfsurvey export map`; the same grid as
  // map.pgm/.yaml, the names the tiles and the viewer read
  // (server/tiles/occupancy_tiles.h).
  for (const char* stem : {"occupancy", "map"}) {
    slam::Nav2MapOptions nav2;
    nav2.image_file_name = std::string(stem) + ".pgm";
    // Scale mode keeps the probabilities as grey levels: a wall seen a few
    // times from a narrow depth scan stays below the 0.65 threshold that
    // trinary mode would require to draw it at all.
    nav2.mode = slam::Nav2MapMode::kScale;
    RFS_ASSIGN_OR_RETURN(slam::Nav2MapFiles files,
                         slam::EncodeNav2Map(map, nav2));
    r.artifacts.push_back({std::string(stem) + ".pgm",
                           "image/x-portable-graymap",
                           std::move(files.pgm)});
    r.artifacts.push_back({std::string(stem) + ".yaml",
                           "application/yaml",
                           std::move(files.yaml)});
  }
  RFS_ASSIGN_OR_RETURN(std::vector<uint8_t> png, MapPng(map));
  r.artifacts.push_back(
      {"occupancy.png", "image/png", std::string(png.begin(), png.end())});
  return Status::Ok();
}

}  // namespace rfs::slam
