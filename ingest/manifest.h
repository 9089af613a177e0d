#ifndef RFS_INGEST_MANIFEST_H_
#define RFS_INGEST_MANIFEST_H_

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/camera.h"
#include "core/ids.h"
#include "core/rigid.h"
#include "core/sensors.h"
#include "core/status.h"
#include "core/time.h"
#include "ingest/validation.h"

namespace rfs::ingest {

inline constexpr std::string_view kBundleFormatName = "rfsurvey-bundle";
inline constexpr int kBundleFormatVersion = 1;

// The sensors a manifest describes have their home in core/sensors.h (the
// SLAM variants read them too).
using rfs::GroundTruthInfo;
using rfs::LaserSensor;
using rfs::MotionSensor;
using rfs::RgbdSensor;
using rfs::StartPose;
using rfs::WheelSensor;

// One member of the bundle as the manifest declares it.
struct ManifestFile {
  std::string path;  // Relative, '/'-separated: "wifi.csv", "rgb/000001.jpg".
  uint64_t size_bytes = 0;
  std::string sha256;  // 64 lower-case hex digits.
};

// The building frame's place on Earth, for GeoJSON and /locate answers in
// WGS84.
struct Georeference {
  double latitude_deg = 0;
  double longitude_deg = 0;
  double height_m = 0;
  // Heading of the building x axis, degrees clockwise from true north.
  double heading_deg = 0;
};

// The buildings and floors of a campus the survey's frame spans, so that a
// ground-truth pose names its building and floor (a walk that changes
// floors and buildings): a pose is in the building whose footprint (an
// axis-aligned box of the frame) holds it, on floor round(z /
// floor_height_m) when z lies within 0.5 m of that floor's height (the
// body's z is its height above the campus ground floor), and in none
// outdoors or on a staircase between floors.
struct CampusLevels {
  struct Building {
    std::string name;  // As the surveys' `building` names it.
    double min_x_m = 0, min_y_m = 0, max_x_m = 0, max_y_m = 0;
    int floors = 1;  // Floors 0 .. floors - 1.
  };
  double floor_height_m = 3.5;
  std::vector<Building> buildings;
};

// Where a ground-truth position is, by CampusLevels.
struct Level {
  std::string building;
  int floor = 0;
};
std::optional<Level> LevelAt(const CampusLevels& levels,
                             double x_m,
                             double y_m,
                             double z_m);

// manifest.json, the first member of every bundle. Parsing checks types, ranges
// and the format version; `files` lists every other member with its size and
// SHA-256.
struct Manifest {
  std::string format = std::string(kBundleFormatName);
  int format_version = kBundleFormatVersion;
  SurveyId survey_id;
  std::string robot_id;
  std::string building;
  std::string floor;
  Time start_time;
  std::string created_by;  // The program that wrote the bundle.
  std::optional<RgbdSensor> rgbd;
  std::optional<MotionSensor> motion;
  std::optional<LaserSensor> laser;
  std::optional<WheelSensor> wheels;
  std::optional<double> wifi_noise_floor_dbm;  // When the scanner reports none.
  std::optional<Georeference> georeference;
  std::optional<StartPose> start_pose;
  std::optional<GroundTruthInfo> groundtruth;
  std::optional<CampusLevels> levels;
  std::vector<ManifestFile> files;

  // The entry of `files` with this path, or null. O(log n) after a first call
  // that sorts an index (a 5,000-frame bundle looks up 10,000 members); that
  // first call is not safe to race with another on the same object.
  const ManifestFile* FindFile(std::string_view path) const;

 private:
  mutable std::vector<uint32_t>
      by_path_;  // Indices of `files` sorted by path; built lazily.
};

// Parses manifest.json. Every problem goes into `report` (file "manifest.json",
// the field path such as "sensors.rgbd.rgb.fx"); the result is an error when
// any was found. Unknown keys are refused, as a typo in a recorder must not
// pass silently.
StatusOr<Manifest> ParseManifest(std::string_view json,
                                 ValidationReport& report);

// Pretty-printed JSON with keys in a fixed order, so equal manifests give equal
// bytes.
std::string ManifestToJson(const Manifest& manifest);

// Checks a member path: relative, '/'-separated, no "..", ".", empty or
// absolute components, no backslash or control characters, at most 255 bytes.
// InvalidArgument naming the problem.
Status ValidateMemberPath(std::string_view path);

}  // namespace rfs::ingest

#endif  // RFS_INGEST_MANIFEST_H_
