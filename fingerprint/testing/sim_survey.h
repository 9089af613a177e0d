#ifndef RFS_FINGERPRINT_TESTING_SIM_SURVEY_H_
#define RFS_FINGERPRINT_TESTING_SIM_SURVEY_H_

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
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
  std::vector<WifiScan> scans;
  sim::SimulationSummary summary;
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

// Distance from a point to the nearest pose of a trajectory.
double DistanceToPath(const std::vector<StampedPose2d>& path,
                      const Eigen::Vector2d& point_m);

}  // namespace rfs::fingerprint::testing

#endif  // RFS_FINGERPRINT_TESTING_SIM_SURVEY_H_
