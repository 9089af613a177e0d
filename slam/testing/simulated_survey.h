#ifndef RFS_SLAM_TESTING_SIMULATED_SURVEY_H_
#define RFS_SLAM_TESTING_SIMULATED_SURVEY_H_

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "core/records.h"
#include "core/status.h"
#include "sim/simulator.h"
#include "slam/online_stage.h"

namespace rfs::slam::testing {

// A simulated robot survey as the job runner would hand it to the online
// stage: sim::Simulate writes a real bundle, which is read back through the
// bundle reader (checksums, row checks); the typed records and the manifest's
// sensors fill an OnlineSurvey, and the images stay on disk under the work
// directory (one file per member, as a frame store keeps them), read by the
// loader one frame at a time. Only tests and benchmarks use this.
struct SimulatedSurvey {
  sim::SimulationSummary simulation;
  OnlineSurvey survey;
  // The base in the building frame (groundtruth.csv).
  std::vector<GroundTruthPose> ground_truth;
  // The manifest's turn speed (motion block), for CommandOdometryOptions.
  double turn_speed_radps = 0;
  // Member path ("rgb/000001.jpg") -> file under the work directory.
  std::map<std::string, std::filesystem::path> images;

  // Reads frame `index`'s two images from disk. Errors: NotFound for a
  // member the bundle did not hold, IoError when a file cannot be read.
  FrameLoader Loader() const;
};

// Simulates `options` into `work_dir` (which must exist) and reads it back.
// The bundle itself is deleted once read. Errors: the simulator's, the
// reader's (as a validation report), FailedPrecondition for a survey without
// an RGB-D sensor or motion block.
StatusOr<SimulatedSurvey> SimulateSurvey(const sim::SimulationOptions& options,
                                         const std::filesystem::path& work_dir);

}  // namespace rfs::slam::testing

#endif  // RFS_SLAM_TESTING_SIMULATED_SURVEY_H_
