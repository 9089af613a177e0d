#ifndef RFS_SIM_SIMULATOR_H_
#define RFS_SIM_SIMULATOR_H_

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/rigid.h"
#include "core/status.h"
#include "core/time.h"
#include "ingest/manifest.h"
#include "sim/campus.h"
#include "sim/radio.h"
#include "sim/rgbd_renderer.h"
#include "sim/robot.h"
#include "sim/walk.h"
#include "sim/world.h"

namespace rfs::sim {

enum class SurveyKind {
  // The robot's survey: RGB-D frames, encoder, commands, WiFi, ground truth.
  kRobot,
  // A person with a laptop on another route the next day: WiFi and ground
  // truth only.
  kNextDayWalk,
};

// A change of the radio environment, for robustness tests of fingerprint maps.
enum class ApChange {
  kNone,
  kMoved,  // One access point stands ap_move_m elsewhere.
  kOff,    // One access point is switched off.
};

// "robot", "next-day"; "none", "moved", "off".
std::string_view SurveyKindName(SurveyKind kind);
StatusOr<SurveyKind> ParseSurveyKind(std::string_view text);
std::string_view ApChangeName(ApChange change);
StatusOr<ApChange> ParseApChange(std::string_view text);

// Everything a simulated survey depends on. The same options give a
// byte-identical bundle.
struct SimulationOptions {
  // A name MakeWorld knows, or a campus's (MakeCampus).
  std::string world = "office";
  // On a campus: the building (its name) and floor the robot surveys; a
  // next-day walk crosses every building and floor.
  std::string campus_building;
  int campus_floor = 0;
  // On a campus: the losses of floors and outer walls (its `radio` is
  // `radio` below, with 1 m shadowing cells at least and, as phones and
  // today's scanners do, no noise level reported).
  CampusRadioOptions campus_radio;
  // The phone that scans a next-day walk (its offset, gain and detection
  // threshold); unset, the survey's own scanner.
  std::optional<PhoneModel> phone;
  SurveyKind kind = SurveyKind::kRobot;
  double duration_s = 360;
  // Seeds every random stream of the run (sensor noise, motion, scan timing).
  uint64_t seed = 1;
  // Seeds the radio environment (shadowing fields); unset, the run seed. Give
  // a robot survey and a next-day walk the same one to survey and then walk
  // the same building.
  std::optional<uint64_t> environment_seed;
  ApChange ap_change = ApChange::kNone;
  double ap_move_m = 8.0;  // How far a moved AP goes.
  // RGB-D frames per second (robot surveys); raising it costs time and bytes
  // in proportion.
  double frame_rate_hz = 5;
  double groundtruth_rate_hz = 20;
  // WiFi scans: period and uniform jitter of each scan time.
  double scan_period_s = 1.0;
  double scan_jitter_s = 0.05;
  // The robot's WiFi antenna above the floor (the walker's is
  // walk.laptop_height_m).
  double robot_antenna_height_m = 0.8;
  RgbdOptions rgbd;
  DriveOptions drive;
  RadioOptions radio;
  WalkOptions walk;
  // Encoding: JPEG quality of RGB frames (raising it gives larger, cleaner
  // images) and zlib level of depth PNGs (raising it gives smaller, slower).
  int jpeg_quality = 90;
  int png_compression_level = 1;
  bool zstd = false;  // Compress the bundle (.tar.zst).
  // Threads that render and encode frames; the bundle is the same for any
  // count.
  int threads = 2;
  // The robot survey's start (a next-day walk starts 24 h later).
  Time start_time =
      Time::FromNs(1'336'989'600'000'000'000);  // 2012-05-14 10:00Z
  // Empty: "sim-<world>-s<seed>" or "sim-<world>-walk-s<seed>" (on a
  // campus "sim-campus-<building>-f<floor>-s<seed>"; a phone's walk ends in
  // "-<phone>").
  std::string survey_id;
  // The robot's start instead of the world's (e.g. facing a QR code, the
  // procedure that registers a survey from its first seconds).
  std::optional<Rigid2d> building_T_start;
  // Landmark id -> the text printed on that poster instead of its own (a
  // code posted at the wrong place, or text that is no landmark); the
  // manifest's registry lists what is printed when it is a landmark.
  std::map<int, std::string> poster_texts;
  // Written to the manifest: where the building frame sits on Earth.
  std::optional<ingest::Georeference> georeference;

  // InvalidArgument naming the field ("frame_rate_hz",
  // "radio.sensitivity_dbm").
  Status Validate() const;
};

// What a simulated survey holds.
struct SimulationSummary {
  std::string survey_id;
  std::string world;
  SurveyKind kind = SurveyKind::kRobot;
  double duration_s = 0;
  int64_t frames = 0;
  double distance_m = 0;          // True path length.
  double encoder_distance_m = 0;  // What the encoder read (robot surveys).
  int64_t wifi_scans = 0;
  int64_t wifi_readings = 0;
  int access_points = 0;        // In the radio environment.
  int access_points_heard = 0;  // In at least one scan.
  int landmarks = 0;
  uint64_t output_bytes = 0;
  int collisions = 0;
  int corner_turns = 0;
  int avoidance_turns = 0;
  // The AP that ap_change changed, and how ("moved from (x, y) to (x, y)").
  std::optional<Bssid> changed_bssid;
  std::string change_description;
  double elapsed_s = 0;  // Wall-clock time of Simulate.
};

struct SimulationResult {
  SimulationSummary summary;
  std::vector<TruthSample> truth;  // The ground-truth path, fine-grained.
  // The radio environment as this survey had it (after ap_change).
  std::vector<AccessPoint> access_points;
  ingest::Manifest manifest;  // As written, with the file list.
};

// Called with the fraction of the work done, in [0, 1], from the calling
// thread.
using ProgressFn = std::function<void(double fraction)>;

// Simulates a survey and writes it as a bundle (rfs::ingest::BundleWriter) to
// `output`. On a campus the manifest names the survey's building and floor
// (a robot's) and describes the campus (`levels`), and the ground truth's z
// is the base's height above the ground floor. Errors: InvalidArgument for
// bad options (naming the field, "campus_building" for a building the
// campus lacks), NotFound for an unknown world, IoError when the bundle
// cannot be written.
StatusOr<SimulationResult> Simulate(const SimulationOptions& options,
                                    const std::filesystem::path& output,
                                    const ProgressFn& progress = {});

// The radio environment of a run: the world's access points after the
// options' ap_change. Also says which AP changed and how.
struct RadioEnvironment {
  std::vector<AccessPoint> access_points;
  std::optional<Bssid> changed_bssid;
  std::string change_description;
};
RadioEnvironment MakeRadioEnvironment(const World& world,
                                      const SimulationOptions& options);

}  // namespace rfs::sim

#endif  // RFS_SIM_SIMULATOR_H_
