#ifndef RFS_SERVER_RUNS_RUN_JOB_H_
#define RFS_SERVER_RUNS_RUN_JOB_H_

#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/ids.h"
#include "core/status.h"
#include "server/db_pool.h"
#include "server/jobs/job_runner.h"
#include "server/runs/survey_inputs.h"
#include "slam/variant.h"
#include "storage/database.h"
#include "storage/frame_store.h"
#include "storage/run_store.h"

namespace rfs::server::runs {

// Every variant's runs are jobs of this kind; the job's params are
// {"run_id": N} and the variant comes from the stored run.
inline constexpr const char* kRunJobKind = "run";

// Adds the "run" job kind, which runs the variants of `catalog` (load the
// survey's inputs, run, store the results). `catalog` and `pool` must outlive
// the registry.
Status RegisterRunKinds(const slam::VariantCatalog& catalog,
                        DbPool& pool,
                        jobs::JobKindRegistry& kinds);

// A variant as GET /api/v1/variants and `rfsurvey variants --json` list it:
// name, description, the streams it reads and its option table.
nlohmann::json VariantJson(const slam::Variant& variant);

// The effective options of `options` for `variant` (defaults filled in), as
// stored with a run. kInvalidArgument with the option's name as context.
StatusOr<nlohmann::json> EffectiveOptions(const slam::Variant& variant,
                                          const nlohmann::json& options);

// Stores a run (state queued) with its job in one transaction. `options` are
// the effective options (EffectiveOptions'). kNotFound for an
// unknown survey.
struct EnqueuedRun {
  RunId run;
  JobId job;
};
StatusOr<EnqueuedRun> EnqueueRun(storage::Database& db,
                                 const slam::Variant& variant,
                                 const SurveyId& survey,
                                 const nlohmann::json& options,
                                 int64_t seed,
                                 std::optional<int64_t> owner_token,
                                 Time now);

// Metrics of a run's trajectories against the survey's ground truth (empty
// object without ground truth): ATE of the map-frame trajectory after SE(2)
// alignment (SE(3) when the ground truth leaves the plane: more than 5 cm of
// height change or 5 degrees of tilt, a hand-held camera), of the
// building-frame one without alignment (when both exist in the building
// frame), and the RPE over 1 m of travel. With `plot_png`, a
// top view of the (aligned) trajectory over the ground truth goes there.
nlohmann::json ComputeRunMetrics(const SurveyInputs& inputs,
                                 const storage::RunResults& results,
                                 std::string* plot_png = nullptr);

// reference_T_estimate: the planar rigid transform (SE(2), no scale) that
// best fits `estimate` onto `reference` in the least-squares sense, the
// reference interpolated at each estimate time (the alignment ate_map uses).
// The viewer places map-frame results in the building frame with it.
// kInvalidArgument when fewer than two estimate times fall inside the
// reference.
StatusOr<Rigid3d> AlignTrajectories(
    const std::vector<storage::RunPose>& estimate,
    const std::vector<storage::RunPose>& reference);

}  // namespace rfs::server::runs

#endif  // RFS_SERVER_RUNS_RUN_JOB_H_
