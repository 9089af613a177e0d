#include "ingest/manifest.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <numbers>
#include <set>

#include "core/angle.h"
#include "core/text.h"
#include "ingest/bundle_format.h"

namespace rfs::ingest {
namespace {

using nlohmann::json;
using nlohmann::ordered_json;

constexpr const char* kManifestFile = "manifest.json";

// Reads one JSON object, reporting missing, mistyped, out-of-range and unknown
// keys under a dotted path. Every getter records the key as known so that
// Finish() can refuse the rest.
class ObjectReader {
 public:
  ObjectReader(const json& object, std::string path, ValidationReport& report)
      : object_(object), path_(std::move(path)), report_(report) {}

  bool Has(const std::string& key) {
    known_.insert(key);
    return object_.contains(key) && !object_.at(key).is_null();
  }

  std::optional<std::string> String(const std::string& key, bool required) {
    const json* v = Get(key, required);
    if (v == nullptr) return std::nullopt;
    if (!v->is_string()) return Fail(key, "must be a string");
    return v->get<std::string>();
  }

  std::optional<double> Number(const std::string& key,
                               bool required,
                               double min,
                               double max) {
    const json* v = Get(key, required);
    if (v == nullptr) return std::nullopt;
    if (!v->is_number()) return Fail(key, "must be a number");
    const double d = v->get<double>();
    if (!std::isfinite(d) || d < min || d > max) {
      return Fail(key,
                  std::to_string(d) + " is outside [" + std::to_string(min) +
                      ", " + std::to_string(max) + "]");
    }
    return d;
  }

  std::optional<int64_t> Integer(const std::string& key,
                                 bool required,
                                 int64_t min,
                                 int64_t max) {
    const json* v = Get(key, required);
    if (v == nullptr) return std::nullopt;
    if (!v->is_number_integer()) return Fail(key, "must be an integer");
    // Values past int64 arrive as unsigned; compare in that domain first.
    if (v->is_number_unsigned() &&
        v->get<uint64_t>() > static_cast<uint64_t>(INT64_MAX)) {
      return Fail(key, "is too large");
    }
    const int64_t i = v->get<int64_t>();
    if (i < min || i > max) {
      return Fail(key,
                  std::to_string(i) + " is outside [" + std::to_string(min) +
                      ", " + std::to_string(max) + "]");
    }
    return i;
  }

  std::optional<bool> Bool(const std::string& key, bool required) {
    const json* v = Get(key, required);
    if (v == nullptr) return std::nullopt;
    if (!v->is_boolean()) return Fail(key, "must be true or false");
    return v->get<bool>();
  }

  // The nested object at key, or null (reported when required or mistyped).
  const json* Object(const std::string& key, bool required) {
    const json* v = Get(key, required);
    if (v == nullptr) return nullptr;
    if (!v->is_object()) {
      Fail(key, "must be an object");
      return nullptr;
    }
    return v;
  }

  const json* Array(const std::string& key, bool required) {
    const json* v = Get(key, required);
    if (v == nullptr) return nullptr;
    if (!v->is_array()) {
      Fail(key, "must be an array");
      return nullptr;
    }
    return v;
  }

  // Reports every key that no getter asked for.
  void Finish() {
    for (const auto& [key, value] : object_.items()) {
      if (!known_.contains(key)) {
        report_.AddError(kManifestFile, 0, Path(key), "unknown key");
      }
    }
  }

  std::string Path(const std::string& key) const {
    return path_.empty() ? key : path_ + "." + key;
  }
  ValidationReport& report() { return report_; }

  std::nullopt_t Fail(const std::string& key, const std::string& message) {
    report_.AddError(kManifestFile, 0, Path(key), message);
    return std::nullopt;
  }

 private:
  const json* Get(const std::string& key, bool required) {
    known_.insert(key);
    auto it = object_.find(key);
    if (it == object_.end() || it->is_null()) {
      if (required) Fail(key, "is required");
      return nullptr;
    }
    return &*it;
  }

  const json& object_;
  std::string path_;
  ValidationReport& report_;
  std::set<std::string> known_;
};

PinholeCamera ReadCamera(const json& j,
                         const std::string& path,
                         ValidationReport& report) {
  ObjectReader r(j, path, report);
  PinholeCamera c;
  c.width_px =
      static_cast<int>(r.Integer("width_px", true, 1, 16384).value_or(640));
  c.height_px =
      static_cast<int>(r.Integer("height_px", true, 1, 16384).value_or(480));
  c.fx = r.Number("fx", true, 1e-3, 1e6).value_or(525);
  c.fy = r.Number("fy", true, 1e-3, 1e6).value_or(525);
  c.cx = r.Number("cx", true, -1e5, 1e5).value_or(319.5);
  c.cy = r.Number("cy", true, -1e5, 1e5).value_or(239.5);
  if (const json* d = r.Array("distortion", false)) {
    if (d->size() != 5) {
      r.Fail("distortion", "must hold 5 numbers k1, k2, p1, p2, k3");
    } else {
      double k[5];
      bool good = true;
      for (int i = 0; i < 5; ++i) {
        good =
            good && (*d)[i].is_number() && std::isfinite((*d)[i].get<double>());
        k[i] = good ? (*d)[i].get<double>() : 0;
      }
      if (!good) r.Fail("distortion", "must hold finite numbers");
      c.distortion = {k[0], k[1], k[2], k[3], k[4]};
    }
  }
  r.Finish();
  return c;
}

Rigid3d ReadRigid3(const json& j,
                   const std::string& path,
                   ValidationReport& report) {
  ObjectReader r(j, path, report);
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  auto read_vec = [&](const std::string& key, int n, double* out) {
    const json* a = r.Array(key, true);
    if (a == nullptr) return;
    if (static_cast<int>(a->size()) != n) {
      r.Fail(key, "must hold " + std::to_string(n) + " numbers");
      return;
    }
    for (int i = 0; i < n; ++i) {
      if (!(*a)[i].is_number() || !std::isfinite((*a)[i].get<double>())) {
        r.Fail(key, "must hold finite numbers");
        return;
      }
      out[i] = (*a)[i].get<double>();
    }
  };
  double tv[3] = {0, 0, 0}, qv[4] = {0, 0, 0, 1};
  read_vec("translation_m", 3, tv);
  read_vec("rotation_xyzw", 4, qv);
  const double norm =
      std::sqrt(qv[0] * qv[0] + qv[1] * qv[1] + qv[2] * qv[2] + qv[3] * qv[3]);
  if (std::abs(norm - 1.0) > 1e-3) {
    r.Fail("rotation_xyzw",
           "must be a unit quaternion (norm " + std::to_string(norm) + ")");
  } else {
    q = Eigen::Quaterniond(qv[3], qv[0], qv[1], qv[2]);
  }
  t = Eigen::Vector3d(tv[0], tv[1], tv[2]);
  r.Finish();
  return Rigid3d(t, q);
}

// The manifest's text as a JSON object, or nullopt with the reason reported
// (too deep, not JSON, not an object).
std::optional<json> ParseJsonObject(std::string_view text,
                                    ValidationReport& report) {
  if (JsonNestingDepth(text, kMaxJsonDepth) > kMaxJsonDepth) {
    report.AddError(kManifestFile,
                    0,
                    "",
                    "nests arrays and objects deeper than " +
                        std::to_string(kMaxJsonDepth) + " levels");
    return std::nullopt;
  }
  json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) {
    // Re-parse with exceptions only to get nlohmann's byte position for the
    // message (without the library's own "[json.exception...]" tag).
    std::string where = "not valid JSON";
    try {
      const json ignored = json::parse(text);
      (void)ignored;
    } catch (const json::parse_error& e) {
      std::string what = e.what();
      if (const size_t tag = what.find("] ");
          what.starts_with("[json.") && tag != std::string::npos) {
        what.erase(0, tag + 2);
      }
      where = "not valid JSON: " + what;
    }
    report.AddError(kManifestFile, 0, "", where);
    return std::nullopt;
  }
  if (!j.is_object()) {
    report.AddError(kManifestFile, 0, "", "must be a JSON object");
    return std::nullopt;
  }
  return j;
}

// The top level's scalar keys: format, survey, robot, building, start time.
void ReadIdentity(ObjectReader& r, Manifest& m) {
  m.format = r.String("format", true).value_or("");
  if (!m.format.empty() && m.format != kBundleFormatName) {
    r.Fail(
        "format",
        "'" + m.format + "' is not '" + std::string(kBundleFormatName) + "'");
  }
  if (auto v = r.Integer("format_version", true, 1, 1000)) {
    m.format_version = static_cast<int>(*v);
    if (*v != kBundleFormatVersion) {
      r.Fail("format_version",
             "version " + std::to_string(*v) +
                 " is not supported (this build reads version " +
                 std::to_string(kBundleFormatVersion) + ")");
    }
  }
  if (auto id = r.String("survey_id", true)) {
    Status s = ValidateSurveyId(*id);
    if (!s.ok()) r.Fail("survey_id", s.message());
    m.survey_id = SurveyId(*id);
  }
  m.robot_id = r.String("robot_id", false).value_or("");
  m.building = r.String("building", false).value_or("");
  m.floor = r.String("floor", false).value_or("");
  m.created_by = r.String("created_by", false).value_or("");
  m.start_time =
      Time::FromNs(r.Integer("start_time_ns", true, 0, INT64_MAX).value_or(0));
  if (r.Has("wifi_noise_floor_dbm")) {
    m.wifi_noise_floor_dbm = r.Number("wifi_noise_floor_dbm", false, -150, 0);
  }
}

RgbdSensor ReadRgbdSensor(const json& j, ValidationReport& report) {
  ObjectReader c(j, "sensors.rgbd", report);
  RgbdSensor sensor;
  if (const json* rgb = c.Object("rgb", true))
    sensor.rgb = ReadCamera(*rgb, "sensors.rgbd.rgb", report);
  sensor.depth_registered = c.Bool("depth_registered", true).value_or(true);
  if (const json* depth = c.Object("depth", !sensor.depth_registered)) {
    sensor.depth = ReadCamera(*depth, "sensors.rgbd.depth", report);
  } else {
    sensor.depth = sensor.rgb;
  }
  sensor.depth_scale_m_per_unit =
      c.Number("depth_scale_m_per_unit", true, 1e-6, 1.0).value_or(0.001);
  if (const json* t = c.Object("camera_T_depth", false)) {
    sensor.camera_T_depth =
        ReadRigid3(*t, "sensors.rgbd.camera_T_depth", report);
  }
  if (const json* t = c.Object("base_T_camera", false)) {
    sensor.base_T_camera = ReadRigid3(*t, "sensors.rgbd.base_T_camera", report);
  }
  sensor.min_range_m =
      c.Number("min_range_m", false, 0, 100).value_or(sensor.min_range_m);
  sensor.max_range_m =
      c.Number("max_range_m", false, 0, 100).value_or(sensor.max_range_m);
  if (sensor.max_range_m <= sensor.min_range_m) {
    c.Fail("max_range_m", "must be larger than min_range_m");
  }
  c.Finish();
  return sensor;
}

MotionSensor ReadMotionSensor(const json& j, ValidationReport& report) {
  ObjectReader c(j, "sensors.motion", report);
  MotionSensor ms;
  ms.encoder_resolution_m = c.Number("encoder_resolution_m", false, 1e-9, 1.0)
                                .value_or(ms.encoder_resolution_m);
  ms.forward_speed_mps = c.Number("forward_speed_mps", false, 0, 10)
                             .value_or(ms.forward_speed_mps);
  ms.backward_speed_mps = c.Number("backward_speed_mps", false, 0, 10)
                              .value_or(ms.backward_speed_mps);
  ms.turn_speed_radps =
      c.Number("turn_speed_radps", false, 0, 10).value_or(ms.turn_speed_radps);
  c.Finish();
  return ms;
}

WheelSensor ReadWheelSensor(const json& j, ValidationReport& report) {
  ObjectReader c(j, "sensors.wheels", report);
  WheelSensor w;
  w.ticks_per_turn =
      c.Number("ticks_per_turn", true, 1, 1e9).value_or(w.ticks_per_turn);
  w.wheel_radius_m =
      c.Number("wheel_radius_m", true, 1e-3, 10).value_or(w.wheel_radius_m);
  w.half_axle_m =
      c.Number("half_axle_m", true, 1e-3, 10).value_or(w.half_axle_m);
  w.left_right_ratio =
      c.Number("left_right_ratio", false, 0.5, 2).value_or(w.left_right_ratio);
  c.Finish();
  return w;
}

LaserSensor ReadLaserSensor(const json& j, ValidationReport& report) {
  ObjectReader c(j, "sensors.laser", report);
  LaserSensor ls;
  const double x = c.Number("x_m", false, -100, 100).value_or(0);
  const double y = c.Number("y_m", false, -100, 100).value_or(0);
  const double th = c.Number("theta_rad", false, -10, 10).value_or(0);
  ls.base_T_laser = Rigid2d(x, y, th);
  c.Finish();
  return ls;
}

void ReadSensors(const json& j, ValidationReport& report, Manifest& m) {
  ObjectReader s(j, "sensors", report);
  if (const json* rgbd = s.Object("rgbd", false))
    m.rgbd = ReadRgbdSensor(*rgbd, report);
  if (const json* motion = s.Object("motion", false))
    m.motion = ReadMotionSensor(*motion, report);
  if (const json* wheels = s.Object("wheels", false))
    m.wheels = ReadWheelSensor(*wheels, report);
  if (const json* laser = s.Object("laser", false))
    m.laser = ReadLaserSensor(*laser, report);
  s.Finish();
}

Georeference ReadGeoreference(const json& j, ValidationReport& report) {
  ObjectReader c(j, "georeference", report);
  Georeference g;
  g.latitude_deg = c.Number("latitude_deg", true, -90, 90).value_or(0);
  g.longitude_deg = c.Number("longitude_deg", true, -180, 180).value_or(0);
  g.height_m = c.Number("height_m", false, -1000, 10000).value_or(0);
  g.heading_deg = c.Number("heading_deg", false, -360, 360).value_or(0);
  c.Finish();
  return g;
}

StartPose ReadStartPose(const json& j, ValidationReport& report) {
  ObjectReader c(j, "start_pose", report);
  StartPose p;
  const double x = c.Number("x_m", true, -1e5, 1e5).value_or(0);
  const double y = c.Number("y_m", true, -1e5, 1e5).value_or(0);
  const double theta = c.Number("theta_deg", true, -360, 360).value_or(0);
  p.building_T_base = Rigid2d(x, y, theta * std::numbers::pi / 180.0);
  p.position_std_m =
      c.Number("position_std_m", false, 1e-4, 100).value_or(p.position_std_m);
  p.heading_std_deg =
      c.Number("heading_std_deg", false, 1e-3, 180).value_or(p.heading_std_deg);
  c.Finish();
  return p;
}

GroundTruthInfo ReadGroundTruth(const json& j, ValidationReport& report) {
  ObjectReader c(j, "groundtruth", report);
  GroundTruthInfo g;
  g.frame = c.String("frame", true).value_or("building");
  g.body = c.String("body", true).value_or("base");
  g.source = c.String("source", false).value_or("");
  if (g.body != "base" && g.body != "camera")
    c.Fail("body", "must be 'base' or 'camera'");
  c.Finish();
  return g;
}

CampusLevels::Building ReadLevelBuilding(const json& j,
                                         const std::string& path,
                                         ValidationReport& report) {
  ObjectReader b(j, path, report);
  CampusLevels::Building x;
  x.name = b.String("name", true).value_or("");
  x.min_x_m = b.Number("min_x_m", true, -1e5, 1e5).value_or(0);
  x.min_y_m = b.Number("min_y_m", true, -1e5, 1e5).value_or(0);
  x.max_x_m = b.Number("max_x_m", true, -1e5, 1e5).value_or(0);
  x.max_y_m = b.Number("max_y_m", true, -1e5, 1e5).value_or(0);
  x.floors = static_cast<int>(b.Integer("floors", true, 1, 200).value_or(1));
  if (x.name.empty()) b.Fail("name", "must not be empty");
  if (!(x.min_x_m < x.max_x_m) || !(x.min_y_m < x.max_y_m))
    b.Fail("max_x_m", "the footprint needs min < max on both axes");
  b.Finish();
  return x;
}

CampusLevels ReadLevels(const json& j, ValidationReport& report) {
  ObjectReader c(j, "levels", report);
  CampusLevels l;
  l.floor_height_m =
      c.Number("floor_height_m", true, 1, 20).value_or(l.floor_height_m);
  if (const json* buildings = c.Array("buildings", true)) {
    for (size_t i = 0; i < buildings->size(); ++i) {
      const std::string path = "levels.buildings[" + std::to_string(i) + "]";
      if (!(*buildings)[i].is_object()) {
        report.AddError(kManifestFile, 0, path, "must be an object");
        continue;
      }
      l.buildings.push_back(ReadLevelBuilding((*buildings)[i], path, report));
    }
  }
  c.Finish();
  return l;
}

// One entry of the file list; `seen` holds the paths of the entries before
// it, so that a path listed twice is reported at its second place.
ManifestFile ReadFileEntry(const json& entry,
                           const std::string& path,
                           std::set<std::string>& seen,
                           ValidationReport& report) {
  ObjectReader f(entry, path, report);
  ManifestFile mf;
  mf.path = f.String("path", true).value_or("");
  if (auto size = f.Integer("size_bytes", true, 0, INT64_MAX))
    mf.size_bytes = static_cast<uint64_t>(*size);
  mf.sha256 = f.String("sha256", true).value_or("");
  f.Finish();
  if (!mf.path.empty()) {
    Status s = ValidateMemberPath(mf.path);
    if (!s.ok()) report.AddError(kManifestFile, 0, path + ".path", s.message());
    if (mf.path == kManifestFile) {
      report.AddError(
          kManifestFile, 0, path + ".path", "the manifest cannot list itself");
    }
    if (!seen.insert(mf.path).second) {
      report.AddError(kManifestFile,
                      0,
                      path + ".path",
                      "'" + mf.path + "' is listed twice");
    }
  }
  bool hex = mf.sha256.size() == 64;
  for (char ch : mf.sha256)
    hex = hex && ((ch >= '0' && ch <= '9') || (ch >= 'a' && ch <= 'f'));
  if (!mf.sha256.empty() && !hex) {
    report.AddError(
        kManifestFile, 0, path + ".sha256", "must be 64 lower-case hex digits");
  }
  return mf;
}

std::vector<ManifestFile> ReadFiles(const json& files,
                                    ValidationReport& report) {
  std::set<std::string> seen;
  std::vector<ManifestFile> out;
  out.reserve(files.size());
  for (size_t i = 0; i < files.size(); ++i) {
    const std::string path = "files[" + std::to_string(i) + "]";
    const json& entry = files[i];
    if (!entry.is_object()) {
      report.AddError(kManifestFile, 0, path, "must be an object");
      continue;
    }
    out.push_back(ReadFileEntry(entry, path, seen, report));
  }
  return out;
}

ordered_json Rigid3ToJson(const Rigid3d& p) {
  const auto& t = p.translation();
  const auto& q = p.rotation();
  return {{"translation_m", {t.x(), t.y(), t.z()}},
          {"rotation_xyzw", {q.x(), q.y(), q.z(), q.w()}}};
}

ordered_json CameraToJson(const PinholeCamera& c) {
  const auto& d = c.distortion;
  return {{"width_px", c.width_px},
          {"height_px", c.height_px},
          {"fx", c.fx},
          {"fy", c.fy},
          {"cx", c.cx},
          {"cy", c.cy},
          {"distortion", {d.k1, d.k2, d.p1, d.p2, d.k3}}};
}

}  // namespace

const ManifestFile* Manifest::FindFile(std::string_view path) const {
  if (by_path_.size() != files.size()) {
    by_path_.resize(files.size());
    for (uint32_t i = 0; i < by_path_.size(); ++i) by_path_[i] = i;
    std::sort(by_path_.begin(), by_path_.end(), [&](uint32_t a, uint32_t b) {
      return files[a].path < files[b].path;
    });
  }
  auto it = std::lower_bound(
      by_path_.begin(),
      by_path_.end(),
      path,
      [&](uint32_t i, std::string_view p) { return files[i].path < p; });
  if (it == by_path_.end() || files[*it].path != path) return nullptr;
  return &files[*it];
}

Status ValidateMemberPath(std::string_view path) {
  if (path.empty()) return InvalidArgumentError("empty member path");
  if (path.size() > 255)
    return InvalidArgumentError("member path longer than 255 bytes");
  if (path.front() == '/')
    return InvalidArgumentError("absolute member path '" + std::string(path) +
                                "'");
  for (char c : path) {
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f || c == '\\') {
      return InvalidArgumentError("member path '" + std::string(path) +
                                  "' holds a control character or backslash");
    }
  }
  size_t start = 0;
  while (start <= path.size()) {
    size_t end = path.find('/', start);
    if (end == std::string_view::npos) end = path.size();
    const std::string_view part = path.substr(start, end - start);
    if (part.empty() || part == "." || part == "..") {
      return InvalidArgumentError("member path '" + std::string(path) +
                                  "' has an empty, '.' or '..' component");
    }
    start = end + 1;
  }
  return Status::Ok();
}

StatusOr<Manifest> ParseManifest(std::string_view text,
                                 ValidationReport& report) {
  const int64_t errors_before = report.error_count();
  const std::optional<json> j = ParseJsonObject(text, report);
  if (!j) return report.ToStatus();
  Manifest m;
  ObjectReader r(*j, "", report);
  ReadIdentity(r, m);
  if (const json* sensors = r.Object("sensors", false))
    ReadSensors(*sensors, report, m);
  if (const json* geo = r.Object("georeference", false))
    m.georeference = ReadGeoreference(*geo, report);
  if (const json* start = r.Object("start_pose", false))
    m.start_pose = ReadStartPose(*start, report);
  if (const json* gt = r.Object("groundtruth", false))
    m.groundtruth = ReadGroundTruth(*gt, report);
  if (const json* levels = r.Object("levels", false))
    m.levels = ReadLevels(*levels, report);
  if (const json* files = r.Array("files", true))
    m.files = ReadFiles(*files, report);
  r.Finish();
  if (report.error_count() > errors_before) return report.ToStatus();
  return m;
}

std::string ManifestToJson(const Manifest& m) {
  ordered_json j;
  j["format"] = m.format;
  j["format_version"] = m.format_version;
  j["survey_id"] = m.survey_id.value();
  if (!m.robot_id.empty()) j["robot_id"] = m.robot_id;
  if (!m.building.empty()) j["building"] = m.building;
  if (!m.floor.empty()) j["floor"] = m.floor;
  j["start_time_ns"] = m.start_time.ns();
  if (!m.created_by.empty()) j["created_by"] = m.created_by;
  if (m.wifi_noise_floor_dbm)
    j["wifi_noise_floor_dbm"] = *m.wifi_noise_floor_dbm;
  ordered_json sensors = ordered_json::object();
  if (m.rgbd) {
    const RgbdSensor& s = *m.rgbd;
    ordered_json rgbd;
    rgbd["rgb"] = CameraToJson(s.rgb);
    rgbd["depth_registered"] = s.depth_registered;
    if (!s.depth_registered) rgbd["depth"] = CameraToJson(s.depth);
    rgbd["depth_scale_m_per_unit"] = s.depth_scale_m_per_unit;
    rgbd["camera_T_depth"] = Rigid3ToJson(s.camera_T_depth);
    rgbd["base_T_camera"] = Rigid3ToJson(s.base_T_camera);
    rgbd["min_range_m"] = s.min_range_m;
    rgbd["max_range_m"] = s.max_range_m;
    sensors["rgbd"] = rgbd;
  }
  if (m.motion) {
    sensors["motion"] = {
        {"encoder_resolution_m", m.motion->encoder_resolution_m},
        {"forward_speed_mps", m.motion->forward_speed_mps},
        {"backward_speed_mps", m.motion->backward_speed_mps},
        {"turn_speed_radps", m.motion->turn_speed_radps}};
  }
  if (m.laser) {
    sensors["laser"] = {{"x_m", m.laser->base_T_laser.x()},
                        {"y_m", m.laser->base_T_laser.y()},
                        {"theta_rad", m.laser->base_T_laser.theta()}};
  }
  if (m.wheels) {
    sensors["wheels"] = {{"ticks_per_turn", m.wheels->ticks_per_turn},
                         {"wheel_radius_m", m.wheels->wheel_radius_m},
                         {"half_axle_m", m.wheels->half_axle_m},
                         {"left_right_ratio", m.wheels->left_right_ratio}};
  }
  if (!sensors.empty()) j["sensors"] = sensors;
  if (m.georeference) {
    j["georeference"] = {{"latitude_deg", m.georeference->latitude_deg},
                         {"longitude_deg", m.georeference->longitude_deg},
                         {"height_m", m.georeference->height_m},
                         {"heading_deg", m.georeference->heading_deg}};
  }
  if (m.start_pose) {
    j["start_pose"] = {
        {"x_m", m.start_pose->building_T_base.x()},
        {"y_m", m.start_pose->building_T_base.y()},
        {"theta_deg",
         m.start_pose->building_T_base.theta() * 180.0 / std::numbers::pi},
        {"position_std_m", m.start_pose->position_std_m},
        {"heading_std_deg", m.start_pose->heading_std_deg}};
  }
  if (m.groundtruth) {
    ordered_json gt = {{"frame", m.groundtruth->frame},
                       {"body", m.groundtruth->body}};
    if (!m.groundtruth->source.empty()) gt["source"] = m.groundtruth->source;
    j["groundtruth"] = gt;
  }
  if (m.levels) {
    ordered_json buildings = ordered_json::array();
    for (const auto& b : m.levels->buildings) {
      buildings.push_back({{"name", b.name},
                           {"min_x_m", b.min_x_m},
                           {"min_y_m", b.min_y_m},
                           {"max_x_m", b.max_x_m},
                           {"max_y_m", b.max_y_m},
                           {"floors", b.floors}});
    }
    j["levels"] = {{"floor_height_m", m.levels->floor_height_m},
                   {"buildings", std::move(buildings)}};
  }
  // Built in place: nlohmann's initializer lists copy every value, which for a
  // 5,000-frame manifest was the largest allocation of an ingest.
  ordered_json& files = j["files"] = ordered_json::array();
  for (const auto& f : m.files) {
    ordered_json& entry = files.emplace_back(ordered_json::object());
    entry["path"] = f.path;
    entry["size_bytes"] = f.size_bytes;
    entry["sha256"] = f.sha256;
  }
  return j.dump(2) + "\n";
}

std::optional<Level> LevelAt(const CampusLevels& levels,
                             double x_m,
                             double y_m,
                             double z_m) {
  for (const CampusLevels::Building& b : levels.buildings) {
    if (x_m < b.min_x_m || x_m > b.max_x_m || y_m < b.min_y_m ||
        y_m > b.max_y_m)
      continue;
    const double f = z_m / levels.floor_height_m;
    const int floor = static_cast<int>(std::lround(f));
    if (std::abs(z_m - floor * levels.floor_height_m) > 0.5 || floor < 0 ||
        floor >= b.floors)
      return std::nullopt;
    return Level{b.name, floor};
  }
  return std::nullopt;
}

}  // namespace rfs::ingest
