#ifndef RFS_STORAGE_RUN_STORE_H_
#define RFS_STORAGE_RUN_STORE_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/ids.h"
#include "core/rigid.h"
#include "core/status.h"
#include "core/time.h"
#include "storage/database.h"
#include "storage/job_store.h"

namespace rfs::storage {

// One row of `runs`: a survey, a validated pipeline spec and a seed, the job
// that computes it and, once done, its summary and metrics (schema v3). A
// run's state follows its job's.
struct RunRecord {
  RunId id;
  SurveyId survey_id;
  std::string variant;
  std::string spec_json;  // The effective spec, as validated.
  int64_t seed = 0;
  JobState state = JobState::kQueued;
  std::optional<JobId> job;
  Time created_at;
  std::optional<RunId> source_run;  // The run a derived variant started from.
  std::string code_version;         // `rfsurvey --version` of the result.
  std::string summary_json = "{}";  // The variant's own summary.
  std::string metrics_json = "{}";  // Against ground truth, when there is any.
  std::optional<Time> finished_at;
  friend bool operator==(const RunRecord&, const RunRecord&) = default;
};

struct NewRun {
  SurveyId survey_id;
  std::string variant;
  std::string spec_json;
  int64_t seed = 0;
  std::optional<JobId> job;
  std::optional<RunId> source_run;
};

// The frames a run's trajectory is stored in (docs/terminology.md).
enum class PoseFrame { kMap, kBuilding };
std::string_view PoseFrameName(PoseFrame frame);
StatusOr<PoseFrame> ParsePoseFrame(std::string_view name);

// One pose of a run: `frame_T_base` at t, and what gave it ("visual",
// "tinyslam", "odometry", "fallback", ...; empty when the variant has one
// source).
struct RunPose {
  Time t;
  Rigid3d frame_T_base;
  std::string source;
};

// A named output of a run (an occupancy grid, a point cloud, a graph).
struct RunArtifact {
  std::string name;  // "map.pgm", "map.yaml", "cloud.ply", "graph.g2o".
  std::string media_type;
  std::string bytes;
};

struct RunArtifactInfo {
  std::string name;
  std::string media_type;
  int64_t size_bytes = 0;
};

// Everything a finished run stores, written at once.
struct RunResults {
  std::vector<RunPose> map_poses;
  std::vector<RunPose> building_poses;  // Empty when not registered.
  std::vector<RunArtifact> artifacts;
  std::string summary_json = "{}";
  std::string metrics_json = "{}";
  std::string code_version;
};

// Runs in a Database. Holds a reference to `db`, which must outlive the
// store; not thread-safe, like the Database. May run inside a caller's
// transaction (the run is inserted with its job).
class RunStore {
 public:
  explicit RunStore(Database& db) : db_(db) {}

  // kNotFound when the survey does not exist; kInvalidArgument for an empty
  // variant or spec.
  StatusOr<RunId> Insert(const NewRun& run, Time now);
  StatusOr<std::optional<RunRecord>> Find(RunId id);
  // The survey's runs, oldest first. kNotFound for an unknown survey.
  StatusOr<std::vector<RunRecord>> ListBySurvey(const SurveyId& survey,
                                                int limit,
                                                int offset);
  Status SetState(RunId id, JobState state);
  // Links the run to the job that computes it. kNotFound for an unknown run.
  Status SetJob(RunId id, JobId job);

  // Replaces the run's results (a retried job writes them again) and marks
  // it done. Poses must be in increasing time order with finite values. Run
  // it inside a transaction so that a run is never half written.
  Status SaveResults(RunId id, const RunResults& results, Time now);
  // The run's trajectory in `frame`, in time order; empty when it has none
  // there. kNotFound for an unknown run.
  StatusOr<std::vector<RunPose>> Poses(RunId id, PoseFrame frame);
  StatusOr<std::vector<RunArtifactInfo>> Artifacts(RunId id);
  StatusOr<std::optional<RunArtifact>> FindArtifact(RunId id,
                                                    std::string_view name);

 private:
  Database& db_;
};

}  // namespace rfs::storage

#endif  // RFS_STORAGE_RUN_STORE_H_
