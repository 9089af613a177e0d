#ifndef RFS_FINGERPRINT_TESTING_SIM_SURVEY_H_
#define RFS_FINGERPRINT_TESTING_SIM_SURVEY_H_

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "core/records.h"
#include "core/status.h"
#include "fingerprint/evaluation.h"
#include "fingerprint/map_builder.h"
#include "sim/simulator.h"

namespace rfs::fingerprint::testing {

// A simulated survey read back from its bundle: the ground-truth trajectory
// of the base (building frame) and the WiFi scans.
struct SimulatedSurvey {
  std::vector<StampedPose2d> truth;
  std::vector<double> truth_z;  // Each pose's height (campus worlds).
  std::vector<WifiScan> scans;
  sim::SimulationSummary summary;
  ingest::Manifest manifest;
};

// Simulates a survey into a bundle under `work_dir` (RGB-D frames at a token
// rate: the fingerprint tests need only WiFi and ground truth) and reads it
// back through the bundle reader.
StatusOr<SimulatedSurvey> SimulateSurvey(sim::SimulationOptions options,
                                         const std::filesystem::path& work_dir);

// Query windows along a walk: every `step_s`, the scans of the last
// `window_s`, labelled with the true position at the window's middle.
std::vector<LabelledQuery> WalkQueries(const SimulatedSurvey& walk,
                                       double window_s,
                                       double step_s);

// Each pose's building and floor by the manifest's campus levels (none
// outdoors, on stairs, or without levels).
std::vector<std::optional<PoseLevel>> PoseLevels(const SimulatedSurvey& walk);

// The simulated campus's map: the robot's survey of every floor of every
// building (scripted along its corridors, `survey_s` each, seeds from
// `seed` on, all in radio environment `environment_seed`), a map from each
// survey's ground truth (`map_options`, with the survey's building and
// floor) carrying its building and floor, combined into one (CombineMaps,
// as the server serves a campus).
StatusOr<FingerprintMap> SimulateCampusMap(
    uint64_t environment_seed,
    uint64_t seed,
    double survey_s,
    const std::filesystem::path& work_dir,
    const MapBuilderOptions& map_options = {});

// The campus's next-day walk (`seed`, `walk_s`) in radio environment
// `environment_seed`, scanned by `phone`: windows of `window_s` every
// `step_s` on a floor (outdoors and stairs left out), labelled with building
// and floor, named by the phone (LabelledQuery::device), and within
// `near_sites_m` of a site of their floor of `map` (0: all). `on_floors`
// gets the count before that last filter.
StatusOr<std::vector<LabelledQuery>> CampusWalkQueries(
    const FingerprintMap& map,
    const sim::PhoneModel& phone,
    uint64_t seed,
    uint64_t environment_seed,
    double walk_s,
    double window_s,
    double step_s,
    double near_sites_m,
    const std::filesystem::path& work_dir,
    size_t* on_floors = nullptr);

// Distance from a point to the nearest pose of a trajectory.
double DistanceToPath(const std::vector<StampedPose2d>& path,
                      const Eigen::Vector2d& point_m);

}  // namespace rfs::fingerprint::testing

#endif  // RFS_FINGERPRINT_TESTING_SIM_SURVEY_H_
