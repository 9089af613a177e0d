// rfsurvey calibrate camera: Zhang's chessboard calibration of the
// RGB camera, written as the sensors block of a bundle manifest.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <vector>

#include "cli/app.h"
#include "cli/commands.h"
#include "ingest/manifest.h"
#include "ingest/validation.h"
#include "slam/camera_calibration.h"
#include "slam/image_io.h"

namespace rfs::cli {
namespace {

struct CalibrateCameraArgs {
  std::vector<std::string> images;
  std::string board = "9x6";
  double square_m = 0.025;
  std::string output;
  std::string base_manifest;
  double depth_scale = 0.001;
  double max_view_error_px = slam::CameraCalibrationOptions{}.max_view_error_px;
  bool fix_k3 = false;
  bool fix_aspect = false;
  bool zero_tangential = false;
};

StatusOr<std::string> ReadFile(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    return NotFoundError("no such file", path);
  std::ifstream in(path, std::ios::binary);
  if (!in) return IoError("cannot open for reading", path);
  std::string bytes((std::istreambuf_iterator<char>(in)), {});
  if (in.bad()) return IoError("read failed", path);
  return bytes;
}

// The RGB-D sensor block to start from: the base manifest's, or a Kinect
// with registered depth (OpenNI registration) whose units are depth_scale.
StatusOr<ingest::Manifest> BaseManifest(const CalibrateCameraArgs& args) {
  ingest::Manifest manifest;
  if (!args.base_manifest.empty()) {
    RFS_ASSIGN_OR_RETURN(std::string json, ReadFile(args.base_manifest));
    ingest::ValidationReport report;
    auto parsed = ingest::ParseManifest(json, report);
    if (!parsed.ok()) {
      std::fprintf(stderr, "%s", report.ToString().c_str());
      return parsed.status().WithContext(args.base_manifest);
    }
    manifest = std::move(*parsed);
  }
  if (!manifest.rgbd) {
    ingest::RgbdSensor sensor;
    sensor.depth_registered = true;
    if (!(args.depth_scale > 0) || args.depth_scale > 1)
      return InvalidArgumentError("must be within (0, 1] m per unit",
                                  "--depth-scale");
    sensor.depth_scale_m_per_unit = args.depth_scale;
    manifest.rgbd = sensor;
  }
  if (manifest.survey_id.value().empty())
    manifest.survey_id = SurveyId("calibration");
  return manifest;
}

int RunCalibrateCamera(const CalibrateCameraArgs& args) {
  auto board = slam::ParseBoardSize(args.board, args.square_m);
  if (!board.ok()) return ReportError(board.status());
  slam::CameraCalibrationOptions options;
  options.board = *board;
  options.max_view_error_px = args.max_view_error_px;
  options.fix_k3 = args.fix_k3;
  options.fix_aspect_ratio = args.fix_aspect;
  options.zero_tangential = args.zero_tangential;
  if (Status s = options.Validate(); !s.ok()) return ReportError(s);
  auto manifest = BaseManifest(args);
  if (!manifest.ok()) return ReportError(manifest.status());

  std::vector<RgbImage> images;
  for (const std::string& path : args.images) {
    auto bytes = ReadFile(path);
    if (!bytes.ok()) return ReportError(bytes.status());
    auto image = slam::DecodeRgb(std::span<const uint8_t>(
        reinterpret_cast<const uint8_t*>(bytes->data()), bytes->size()));
    if (!image.ok()) return ReportError(image.status().WithContext(path));
    images.push_back(std::move(*image));
  }
  auto result = slam::CalibrateCamera(images, options);
  if (!result.ok()) return ReportError(result.status());
  for (const slam::CalibrationView& v : result->views) {
    const std::string& path = args.images[static_cast<size_t>(v.index)];
    if (v.used) {
      std::fprintf(stderr,
                   "view %s: %zu corners, reprojection error %.3f px\n",
                   path.c_str(),
                   v.corners_px.size(),
                   v.rms_error_px);
    } else {
      std::fprintf(
          stderr, "view %s: rejected: %s\n", path.c_str(), v.rejection.c_str());
    }
  }
  std::fprintf(stderr, "%s\n", result->Summary().c_str());

  ingest::RgbdSensor& sensor = *manifest->rgbd;
  sensor.rgb = result->camera;
  if (sensor.depth_registered) sensor.depth = result->camera;
  // The sensors block exactly as the bundle writer renders it.
  nlohmann::ordered_json full =
      nlohmann::ordered_json::parse(ingest::ManifestToJson(*manifest));
  nlohmann::ordered_json out;
  out["sensors"] = full["sensors"];
  out["calibration"] = {{"views", result->views.size()},
                        {"views_used", result->views_used},
                        {"rms_error_px", result->rms_error_px},
                        {"mean_view_error_px", result->mean_view_error_px},
                        {"board", args.board},
                        {"square_m", args.square_m}};
  const std::string text = out.dump(2) + "\n";
  if (args.output.empty()) {
    std::fputs(text.c_str(), stdout);
    return kExitOk;
  }
  std::ofstream file(args.output, std::ios::binary | std::ios::trunc);
  if (!file)
    return ReportError(IoError("cannot open for writing", args.output));
  file << text;
  file.close();
  if (!file) return ReportError(IoError("write failed", args.output));
  std::fprintf(stderr, "wrote %s\n", args.output.c_str());
  return kExitOk;
}

}  // namespace

void RegisterCalibrateCommands(CommandRegistry& registry) {
  CLI::App* calibrate = registry.AddGroup(
      "calibrate", "Calibrate sensors from recordings of known targets");
  auto args = std::make_shared<CalibrateCameraArgs>();
  CLI::App* c = registry.Add(
      calibrate,
      "camera",
      "Zhang's chessboard calibration of the RGB camera (intrinsics and "
      "distortion); prints the manifest's sensors block as JSON",
      [args] { return RunCalibrateCamera(*args); });
  c->add_option("images", args->images, "Photos of the chessboard")->required();
  c->add_option("--board",
                args->board,
                "Inner corners along x and y, COLSxROWS (default 9x6)");
  c->add_option(
      "--square", args->square_m, "Square size in metres (default 0.025)");
  c->add_option(
      "-o,--output", args->output, "Write the JSON here instead of stdout");
  c->add_option("--base-manifest",
                args->base_manifest,
                "A manifest.json whose sensors block is updated (its depth "
                "camera, extrinsics and ranges are kept)");
  c->add_option("--depth-scale",
                args->depth_scale,
                "Metres per depth unit when there is no base manifest "
                "(default 0.001, Kinect via OpenNI)");
  c->add_option("--max-view-error",
                args->max_view_error_px,
                "Reject views whose reprojection error exceeds this many "
                "pixels (and 3x the median view; default 2)");
  c->add_flag("--fix-k3", args->fix_k3, "Keep k3 = 0");
  c->add_flag("--fix-aspect", args->fix_aspect, "Keep fx = fy");
  c->add_flag("--zero-tangential",
              args->zero_tangential,
              "Keep the tangential coefficients p1 = p2 = 0");
}

}  // namespace rfs::cli
