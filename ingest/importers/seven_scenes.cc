#include "ingest/importers/seven_scenes.h"

#include <Eigen/Core>
#include <Eigen/SVD>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <vector>

#include "ingest/importers/internal/fields.h"
#include "ingest/importers/internal/import_writer.h"
#include "ingest/importers/internal/line_reader.h"

namespace rfs::ingest {
namespace {

using internal::FieldError;
using internal::LineError;
using internal::LineReader;
using internal::TextPlace;

struct FrameFiles {
  std::filesystem::path color, depth, pose;
};

// "inf", "-inf", "nan", "Infinity": how 7-Scenes-style datasets mark a pose
// that tracking lost.
bool IsNonFiniteToken(std::string_view token) {
  if (!token.empty() && (token[0] == '-' || token[0] == '+'))
    token.remove_prefix(1);
  if (token.size() < 3) return false;
  std::string head(token.substr(0, 3));
  for (char& c : head) c = static_cast<char>(std::tolower(c));
  return head == "inf" || head == "nan";
}

// A whitespace-separated matrix file with `rows` lines of `cols` numbers.
// nullopt when a value is non-finite (an invalid pose).
struct MatrixFile {
  std::optional<Eigen::MatrixXd> value;
  int64_t lines = 0;
};

StatusOr<MatrixFile> ReadMatrixFile(const std::filesystem::path& path,
                                    int rows,
                                    int cols) {
  RFS_ASSIGN_OR_RETURN(auto reader, LineReader::Open(path));
  MatrixFile out;
  Eigen::MatrixXd m(rows, cols);
  int row = 0;
  bool non_finite = false;
  while (true) {
    RFS_ASSIGN_OR_RETURN(std::optional<std::string_view> line, reader->Next());
    if (!line) break;
    ++out.lines;
    const TextPlace at{reader->name(), reader->line_number()};
    const auto f = internal::SplitBlanks(*line);
    if (f.empty()) continue;
    if (row == rows) {
      return LineError(at,
                       "extra line after the " + std::to_string(rows) + "x" +
                           std::to_string(cols) + " matrix");
    }
    RFS_RETURN_IF_ERROR(internal::ExpectFieldCount(
        at,
        f.size(),
        static_cast<size_t>(cols),
        "one matrix row of " + std::to_string(cols) + " numbers"));
    for (int c = 0; c < cols; ++c) {
      const std::string field = "m" + std::to_string(row) + std::to_string(c);
      if (IsNonFiniteToken(f[c])) {
        non_finite = true;
        continue;
      }
      RFS_ASSIGN_OR_RETURN(m(row, c), internal::ParseDoubleAt(at, field, f[c]));
    }
    ++row;
  }
  if (row < rows) {
    return LineError({reader->name(), reader->line_number()},
                     "holds " + std::to_string(row) +
                         " matrix rows, expected " + std::to_string(rows) +
                         "; the file looks truncated");
  }
  if (!non_finite) out.value = m;
  return out;
}

StatusOr<Rigid3d> PoseFromMatrix(const std::string& name,
                                 const Eigen::MatrixXd& m) {
  const Eigen::Matrix4d t = m;
  const TextPlace last_row{name, 4};
  if (t.row(3).cwiseAbs().head<3>().maxCoeff() > 1e-9 ||
      std::abs(t(3, 3) - 1.0) > 1e-9) {
    return LineError(last_row,
                     "the last row of a rigid transform must be 0 0 0 1");
  }
  const Eigen::Matrix3d r = t.topLeftCorner<3, 3>();
  // KinectFusion's rotations are orthonormal only to about 1.5e-4 (redkitchen
  // frames 0..119), so 1e-2 refuses only matrices that are not rotations.
  const double orthonormal_error =
      (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (orthonormal_error > 1e-2 || r.determinant() < 0) {
    return InvalidArgumentError(
        "the top-left 3x3 block is not a rotation (|R^T R - I| = " +
            std::to_string(orthonormal_error) + ")",
        name + ":1-3");
  }
  // The nearest rotation (U V^T of the SVD), so the quaternion does not
  // depend on which entries carry the rounding.
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(
      r, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d rotation = svd.matrixU() * svd.matrixV().transpose();
  return Rigid3d(t.topRightCorner<3, 1>(), Eigen::Quaterniond(rotation));
}

StatusOr<PinholeCamera> IntrinsicsFromMatrix(const std::string& name,
                                             const MatrixFile& file) {
  if (!file.value)
    return InvalidArgumentError("holds a non-finite value", name);
  const Eigen::MatrixXd& k = *file.value;
  if (k(0, 1) != 0 || k(1, 0) != 0 || k(2, 0) != 0 || k(2, 1) != 0 ||
      k(2, 2) != 1) {
    return InvalidArgumentError(
        "expected a camera matrix [fx 0 cx; 0 fy cy; 0 0 1]", name);
  }
  PinholeCamera c = SevenScenesDepthCamera();
  c.fx = k(0, 0);
  c.fy = k(1, 1);
  c.cx = k(0, 2);
  c.cy = k(1, 2);
  Status s = c.Validate();
  if (!s.ok()) return s.WithContext(name);
  return c;
}

// Splits "frame-000012.color.jpg" into 12 and "color.jpg".
std::optional<std::pair<int64_t, std::string>> ParseFrameFileName(
    const std::string& name) {
  constexpr std::string_view kPrefix = "frame-";
  if (!name.starts_with(kPrefix)) return std::nullopt;
  size_t i = kPrefix.size();
  int64_t index = 0;
  const size_t digits_start = i;
  while (i < name.size() && std::isdigit(static_cast<unsigned char>(name[i])) &&
         i - digits_start < 12) {
    index = index * 10 + (name[i] - '0');
    ++i;
  }
  if (i == digits_start || i >= name.size() || name[i] != '.')
    return std::nullopt;
  return std::make_pair(index, name.substr(i + 1));
}

Status CheckInput(const std::filesystem::path& dir,
                  const SevenScenesImportOptions& options) {
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec))
    return NotFoundError("not a 7-Scenes sequence folder", dir.string());
  if (!std::isfinite(options.frame_rate_hz) || options.frame_rate_hz <= 0 ||
      options.frame_rate_hz > 1e6) {
    return InvalidArgumentError("must be within (0, 1e6] Hz",
                                "7-Scenes import frame_rate_hz");
  }
  if (options.start_time.ns() < 0)
    return InvalidArgumentError("must not be negative",
                                "7-Scenes import start_time");
  return Status::Ok();
}

struct SequenceFiles {
  std::map<int64_t, FrameFiles> frames;  // By frame index.
  bool have_intrinsics = false;
};

// Directory order is arbitrary: the frame files are collected by index
// before any is read.
StatusOr<SequenceFiles> ListSequence(const std::filesystem::path& dir,
                                     ImportSummary& summary) {
  SequenceFiles out;
  std::error_code ec;
  // Incremented with an error code: the throwing ++ of a range-for would let
  // a filesystem error escape as an exception.
  std::filesystem::directory_iterator it(dir, ec);
  for (; !ec && it != std::filesystem::directory_iterator(); it.increment(ec)) {
    const std::filesystem::directory_entry& entry = *it;
    const std::string name = entry.path().filename().string();
    std::error_code type_ec;
    if (!entry.is_regular_file(type_ec)) continue;
    if (name == "camera-intrinsics.txt") {
      out.have_intrinsics = true;
      continue;
    }
    if (name == "gravity-direction.txt") {
      summary.AddSkipped(
          "gravity-direction.txt not imported (no bundle field for it)", name);
      continue;
    }
    const auto parsed = ParseFrameFileName(name);
    if (parsed &&
        (parsed->second == "color.png" || parsed->second == "color.jpg")) {
      out.frames[parsed->first].color = entry.path();
    } else if (parsed && parsed->second == "depth.png") {
      out.frames[parsed->first].depth = entry.path();
    } else if (parsed && parsed->second == "pose.txt") {
      out.frames[parsed->first].pose = entry.path();
    } else {
      summary.AddSkipped("files that are not part of a 7-Scenes frame", name);
    }
  }
  if (ec) return IoError("cannot list: " + ec.message(), dir.string());
  return out;
}

StatusOr<RgbdSensor> ReadSensor(const std::filesystem::path& dir,
                                bool have_intrinsics,
                                ImportSummary& summary) {
  RgbdSensor sensor;
  sensor.rgb = SevenScenesRgbCamera();
  if (have_intrinsics) {
    // Read in place: moving the matrix out of the StatusOr makes GCC 12 warn
    // (-Wmaybe-uninitialized, a false positive) once these steps inline.
    const StatusOr<MatrixFile> k =
        ReadMatrixFile(dir / "camera-intrinsics.txt", 3, 3);
    if (!k.ok()) return k.status();
    summary.lines_read += k->lines;
    RFS_ASSIGN_OR_RETURN(sensor.depth,
                         IntrinsicsFromMatrix("camera-intrinsics.txt", *k));
  } else {
    sensor.depth = SevenScenesDepthCamera();
    summary.AddAdjusted(
        "camera-intrinsics.txt absent: depth intrinsics are 7-Scenes' "
        "documented defaults (585, 585, 320, 240)",
        dir.string());
  }
  sensor.depth_registered = false;
  // The depth-to-colour extrinsics are unknown (7-Scenes is uncalibrated).
  // Identity stands for "unknown" (docs/importers.md); the two Kinect lenses
  // are about 2.5 cm apart, so it is off by about that much.
  sensor.camera_T_depth = Rigid3d::Identity();
  sensor.base_T_camera = Rigid3d::Identity();
  sensor.depth_scale_m_per_unit = 0.001;
  return sensor;
}

// Poses are a few hundred bytes each: reading and checking them all before
// any image is copied makes a bad pose fail the import early, and tells
// whether the bundle will hold ground truth at all.
StatusOr<std::map<int64_t, Rigid3d>> ReadPoses(
    const std::map<int64_t, FrameFiles>& frames, ImportSummary& summary) {
  std::map<int64_t, Rigid3d> poses;
  for (const auto& [index, files] : frames) {
    if (files.pose.empty() || files.color.empty() || files.depth.empty())
      continue;
    // In place, as in ReadSensor.
    const StatusOr<MatrixFile> pose = ReadMatrixFile(files.pose, 4, 4);
    if (!pose.ok()) return pose.status();
    summary.lines_read += pose->lines;
    const std::string pose_name = files.pose.filename().string();
    if (!pose->value) {
      summary.AddSkipped("poses marked invalid (non-finite values)", pose_name);
      continue;
    }
    RFS_ASSIGN_OR_RETURN(poses[index], PoseFromMatrix(pose_name, *pose->value));
  }
  return poses;
}

// The first frame's image sizes go into the manifest, before the writer
// opens with it; every later depth image must have the first one's size.
Status CheckImageSizes(const FrameFiles& files,
                       bool first,
                       internal::ImportWriter& writer) {
  const std::string depth_name = files.depth.filename().string();
  RFS_ASSIGN_OR_RETURN(internal::PngInfo depth_png,
                       internal::ReadPngInfo(files.depth));
  if (depth_png.bit_depth != 16 || depth_png.color_type != 0) {
    return InvalidArgumentError("not a 16-bit grey PNG (depth in mm)",
                                depth_name);
  }
  RgbdSensor& s = *writer.manifest().rgbd;
  if (!first) {
    if (depth_png.width_px == s.depth.width_px &&
        depth_png.height_px == s.depth.height_px) {
      return Status::Ok();
    }
    return InvalidArgumentError("is " + std::to_string(depth_png.width_px) +
                                    "x" + std::to_string(depth_png.height_px) +
                                    ", unlike the first depth image",
                                depth_name);
  }
  internal::ImageSize rgb_size;
  if (files.color.extension() == ".png") {
    RFS_ASSIGN_OR_RETURN(internal::PngInfo png,
                         internal::ReadPngInfo(files.color));
    rgb_size = {png.width_px, png.height_px};
  } else {
    RFS_ASSIGN_OR_RETURN(rgb_size, internal::ReadJpegSize(files.color));
  }
  s.rgb.width_px = rgb_size.width_px;
  s.rgb.height_px = rgb_size.height_px;
  s.depth.width_px = depth_png.width_px;
  s.depth.height_px = depth_png.height_px;
  return Status::Ok();
}

Status WriteFrames(const std::map<int64_t, FrameFiles>& frames,
                   const std::map<int64_t, Rigid3d>& poses,
                   const SevenScenesImportOptions& options,
                   internal::ImportWriter& writer,
                   ImportSummary& summary) {
  bool sized = false;
  for (const auto& [index, files] : frames) {
    char stem[32];
    std::snprintf(
        stem, sizeof(stem), "frame-%06lld", static_cast<long long>(index));
    if (files.color.empty() || files.depth.empty()) {
      summary.AddSkipped("frames without both a colour and a depth image",
                         stem);
      continue;
    }
    RFS_RETURN_IF_ERROR(CheckImageSizes(files, !sized, writer));
    sized = true;
    const Time t =
        options.start_time + Duration::FromSeconds(static_cast<double>(index) /
                                                   options.frame_rate_hz);
    RFS_RETURN_IF_ERROR(writer.AddFrameFiles(t, files.color, files.depth));
    if (files.pose.empty()) {
      summary.AddSkipped("frames without a pose.txt (no ground truth)", stem);
      continue;
    }
    const auto pose = poses.find(index);
    if (pose != poses.end())
      RFS_RETURN_IF_ERROR(writer.AddGroundTruth({t, pose->second}));
  }
  return Status::Ok();
}

// A 640 x 480 camera of 7-Scenes: principal point (320, 240), square pixels
// of `focal_px`, no distortion.
PinholeCamera SevenScenesCamera(double focal_px) {
  PinholeCamera c;
  c.width_px = 640;
  c.height_px = 480;
  c.fx = c.fy = focal_px;
  c.cx = 320.0;
  c.cy = 240.0;
  c.distortion = {};
  return c;
}

}  // namespace

PinholeCamera SevenScenesDepthCamera() {
  // The 7-Scenes page (Microsoft Research, "RGB-D Dataset 7-Scenes"): "In the
  // KinectFusion pipeline we used the following default intrinsics for the
  // depth camera: Principle point (320,240), Focal length (585,585)."
  return SevenScenesCamera(585.0);
}

PinholeCamera SevenScenesRgbCamera() {
  // 7-Scenes states that its RGB and depth cameras are not calibrated and
  // gives intrinsics for depth only. The colour values are the Kinect v1
  // colour-camera default that 7-Scenes tooling uses: focal_length = 525.0
  // with the principal point at the image centre in the 7-Scenes setup
  // script of DSAC* (vislearn/dsacstar, datasets/setup_7scenes.py) and of
  // Sattler et al.'s visloc_pseudo_gt_limitations; it is also the "ROS
  // default" focal length the TUM benchmark lists for uncalibrated Kinects.
  return SevenScenesCamera(525.0);
}

StatusOr<ImportSummary> ImportSevenScenes(
    const std::filesystem::path& dir,
    const std::filesystem::path& out_bundle,
    const SevenScenesImportOptions& options) {
  RFS_RETURN_IF_ERROR(CheckInput(dir, options));
  RFS_ASSIGN_OR_RETURN(SurveyId survey_id,
                       internal::ChooseSurveyId(options.survey_id, dir, false));
  ImportSummary summary;
  summary.kind = "7scenes";
  summary.input = dir;
  RFS_ASSIGN_OR_RETURN(const SequenceFiles files, ListSequence(dir, summary));
  Manifest manifest;
  manifest.survey_id = survey_id;
  manifest.created_by = "rfsurvey import 7scenes";
  RFS_ASSIGN_OR_RETURN(manifest.rgbd,
                       ReadSensor(dir, files.have_intrinsics, summary));
  RFS_ASSIGN_OR_RETURN(const auto poses, ReadPoses(files.frames, summary));
  if (!poses.empty())
    manifest.groundtruth = GroundTruthInfo{"world", "camera", "KinectFusion"};
  internal::ImportWriter writer(
      out_bundle, std::move(manifest), options.bundle, summary);
  RFS_RETURN_IF_ERROR(
      WriteFrames(files.frames, poses, options, writer, summary));
  if (summary.frames == 0) {
    return InvalidArgumentError(
        "no frame-NNNNNN.color.png|jpg with its depth.png found", dir.string());
  }
  RFS_RETURN_IF_ERROR(writer.Finish());
  return summary;
}

}  // namespace rfs::ingest
