#include "server/runs/run_job.h"

#include <cmath>
#include <utility>

#include "core/time.h"
#include "core/version.h"
#include "slam/evaluation.h"
#include "storage/job_store.h"

namespace rfs::server::runs {
namespace {

slam::Trajectory ToTrajectory(const std::vector<storage::RunPose>& poses) {
  slam::Trajectory out;
  out.reserve(poses.size());
  for (const auto& p : poses) out.push_back({p.t, p.frame_T_base});
  return out;
}

// The ground truth at each estimate time, interpolated between the two
// samples around it (none across a gap longer than max_gap): the simulator
// writes ground truth at 20 Hz and odometry at its own times, and the
// TUM-style nearest-neighbour association within 20 ms would drop most poses
// or bias them by up to 25 ms of motion.
std::pair<slam::Trajectory, slam::Trajectory> ResampleGroundTruth(
    const slam::Trajectory& estimate,
    const slam::Trajectory& gt,
    Duration max_gap) {
  slam::Trajectory est_out, gt_out;
  size_t j = 0;
  for (const auto& e : estimate) {
    while (j + 1 < gt.size() && gt[j + 1].t < e.t) ++j;
    if (j + 1 >= gt.size() || gt[j].t > e.t) continue;
    const auto& a = gt[j];
    const auto& b = gt[j + 1];
    if (b.t - a.t > max_gap) continue;
    const double f = (b.t == a.t) ? 0.0
                                  : static_cast<double>((e.t - a.t).ns()) /
                                        static_cast<double>((b.t - a.t).ns());
    est_out.push_back(e);
    gt_out.push_back({e.t, Interpolate(a.frame_T_body, b.frame_T_body, f)});
  }
  return {std::move(est_out), std::move(gt_out)};
}

nlohmann::json StatsJson(const slam::ErrorStats& s) {
  return {{"count", s.count},
          {"rmse", s.rmse},
          {"mean", s.mean},
          {"median", s.median},
          {"max", s.max}};
}

double Yaw(const Rigid3d& p) {
  const Eigen::Vector3d x = p.rotation() * Eigen::Vector3d::UnitX();
  return std::atan2(x.y(), x.x());
}

nlohmann::json AteJson(const slam::Trajectory& est,
                       const slam::Trajectory& gt,
                       slam::Alignment alignment,
                       std::string* plot_png = nullptr) {
  auto [e, g] = ResampleGroundTruth(est, gt, Duration::FromMilliseconds(500));
  slam::AteOptions options;
  options.alignment = alignment;
  options.association.max_difference = Duration::FromMilliseconds(1);
  auto ate = slam::ComputeAte(e, g, options);
  if (!ate.ok()) return {{"error", ate.status().message()}};
  if (plot_png != nullptr) {
    auto png = slam::PlotTrajectoriesPng(gt, *ate);
    if (png.ok()) plot_png->assign(png->begin(), png->end());
  }
  nlohmann::json out = StatsJson(ate->translation_m);
  out["alignment"] = slam::AlignmentName(alignment);
  // The heading at the end, after the same alignment: drift in rotation is
  // what bearing correction exists to remove.
  const Rigid3d last = ate->aligned_estimate.back().frame_T_body;
  double d = Yaw(last) - Yaw(g.back().frame_T_body);
  d = std::remainder(d, 2 * M_PI);
  out["final_heading_error_deg"] = std::abs(d) * 180 / M_PI;
  out["final_position_error_m"] =
      (last.translation() - g.back().frame_T_body.translation())
          .head<2>()
          .norm();
  return out;
}

// A ground truth is planar when it stays within 5 cm of its first height
// and tilts at most 5 degrees: a robot on a floor. A hand-held camera's
// (7-Scenes, TUM) is not, and an SE(2) fit of it would charge the camera's
// height and tilt to the run.
bool IsPlanar(const slam::Trajectory& gt) {
  constexpr double kMaxHeightChangeM = 0.05;
  const double cos_max_tilt = std::cos(5.0 * M_PI / 180.0);
  for (const slam::StampedPose& p : gt) {
    const double dz = p.frame_T_body.translation().z() -
                      gt.front().frame_T_body.translation().z();
    const Eigen::Vector3d up =
        p.frame_T_body.rotation() * Eigen::Vector3d::UnitZ();
    if (std::abs(dz) > kMaxHeightChangeM || up.z() < cos_max_tilt) {
      return false;
    }
  }
  return true;
}

}  // namespace

nlohmann::json VariantJson(const slam::Variant& variant) {
  nlohmann::json inputs = nlohmann::json::array();
  for (std::string_view name : variant.inputs.Names()) inputs.push_back(name);
  return {{"name", variant.name},
          {"description", variant.description},
          {"inputs", std::move(inputs)},
          {"options", variant.options.Describe()}};
}

StatusOr<nlohmann::json> EffectiveOptions(const slam::Variant& variant,
                                          const nlohmann::json& options) {
  RFS_ASSIGN_OR_RETURN(const OptionValues values,
                       variant.options.Parse(options));
  return variant.options.Write(values);
}

nlohmann::json ComputeRunMetrics(const SurveyInputs& inputs,
                                 const storage::RunResults& results,
                                 std::string* plot_png) {
  nlohmann::json out = nlohmann::json::object();
  if (inputs.ground_truth().size() < 2 || results.map_poses.size() < 2) {
    return out;
  }
  const slam::Trajectory gt =
      slam::TrajectoryFromGroundTruth(inputs.ground_truth());
  const std::string gt_frame = inputs.manifest.groundtruth
                                   ? inputs.manifest.groundtruth->frame
                                   : std::string("building");
  out["ground_truth_frame"] = gt_frame;
  const slam::Trajectory map = ToTrajectory(results.map_poses);
  const bool building =
      !results.building_poses.empty() && gt_frame == "building";
  // Planar robots align in SE(2); a ground truth that leaves the plane
  // (a hand-held camera) in SE(3), as `eval ate` would.
  const slam::Alignment map_alignment =
      IsPlanar(gt) ? slam::Alignment::kSe2 : slam::Alignment::kSe3;
  out["ate_map"] =
      AteJson(map, gt, map_alignment, building ? nullptr : plot_png);
  // Where the run ends up from its known start alone: what a run without
  // building registration (QR codes) can claim in the building frame.
  out["ate_origin"] = AteJson(map, gt, slam::Alignment::kOrigin);
  if (building) {
    out["ate_building"] = AteJson(ToTrajectory(results.building_poses),
                                  gt,
                                  slam::Alignment::kNone,
                                  plot_png);
  }
  auto [e, g] = ResampleGroundTruth(map, gt, Duration::FromMilliseconds(500));
  slam::RpeOptions rpe;
  rpe.delta = 1.0;
  rpe.unit = slam::DeltaUnit::kMeters;
  auto r = slam::ComputeRpe(e, g, rpe);
  if (r.ok()) {
    out["rpe_1m"] = {{"translation_m", StatsJson(r->translation_m)},
                     {"rotation_deg",
                      {{"rmse", r->rotation_rad.rmse * 180 / M_PI},
                       {"mean", r->rotation_rad.mean * 180 / M_PI},
                       {"median", r->rotation_rad.median * 180 / M_PI},
                       {"max", r->rotation_rad.max * 180 / M_PI}}}};
  }
  return out;
}

StatusOr<Rigid3d> AlignTrajectories(
    const std::vector<storage::RunPose>& estimate,
    const std::vector<storage::RunPose>& reference) {
  auto [e, g] = ResampleGroundTruth(ToTrajectory(estimate),
                                    ToTrajectory(reference),
                                    Duration::FromMilliseconds(500));
  if (e.size() < 2) {
    return InvalidArgumentError(
        "fewer than two poses of the trajectory fall within the reference's "
        "time span");
  }
  slam::AteOptions options;
  options.alignment = slam::Alignment::kSe2;
  options.association.max_difference = Duration::FromMilliseconds(1);
  RFS_ASSIGN_OR_RETURN(slam::AteResult ate, slam::ComputeAte(e, g, options));
  return ate.ground_truth_T_estimate;
}

StatusOr<EnqueuedRun> EnqueueRun(storage::Database& db,
                                 const slam::Variant& variant,
                                 const SurveyId& survey,
                                 const nlohmann::json& options,
                                 int64_t seed,
                                 std::optional<int64_t> owner_token,
                                 Time now) {
  storage::NewRun run;
  run.survey_id = survey;
  run.variant = variant.name;
  run.spec_json = nlohmann::json{
      {"variant", variant.name},
      {"options", options},
      {"seed", seed}}.dump();
  run.seed = seed;
  if (options.contains("source_run") &&
      options["source_run"].is_number_integer() &&
      options["source_run"].get<int64_t>() > 0) {
    run.source_run = RunId(options["source_run"].get<int64_t>());
  }
  RFS_ASSIGN_OR_RETURN(auto tx, storage::Transaction::Begin(db));
  storage::RunStore runs(db);
  if (run.source_run) {
    RFS_ASSIGN_OR_RETURN(auto source, runs.Find(*run.source_run));
    if (!source || source->survey_id != survey) {
      return InvalidArgumentError(
          "run " + std::to_string(run.source_run->value()) +
              " is not a run of survey '" + survey.value() + "'",
          "source_run");
    }
  }
  RFS_ASSIGN_OR_RETURN(const RunId run_id, runs.Insert(run, now));
  storage::NewJob job;
  job.kind = kRunJobKind;
  job.params_json = nlohmann::json{{"run_id", run_id.value()}}.dump();
  job.owner_token = owner_token;
  RFS_ASSIGN_OR_RETURN(const JobId job_id,
                       storage::JobStore(db).Enqueue(job, now));
  RFS_RETURN_IF_ERROR(runs.SetJob(run_id, job_id));
  RFS_RETURN_IF_ERROR(tx.Commit());
  return EnqueuedRun{run_id, job_id};
}

namespace {

// A stored run with its variant and effective options.
struct RunSpec {
  storage::RunRecord run;
  const slam::Variant* variant = nullptr;
  OptionValues options;
};

StatusOr<RunSpec> ReadRunSpec(const slam::VariantCatalog& catalog,
                              storage::RunStore& runs,
                              RunId run_id) {
  RFS_ASSIGN_OR_RETURN(std::optional<storage::RunRecord> run,
                       runs.Find(run_id));
  if (!run) {
    return NotFoundError("run " + std::to_string(run_id.value()) +
                         " no longer exists");
  }
  RunSpec out;
  out.variant = catalog.Find(run->variant);
  if (out.variant == nullptr) {
    return InvalidArgumentError(
        "this build has no variant '" + run->variant + "'", "variant");
  }
  const nlohmann::json spec =
      nlohmann::json::parse(run->spec_json, nullptr, false);
  if (spec.is_discarded() || !spec.contains("options")) {
    return DataLossError("the run's stored spec does not parse", "spec_json");
  }
  // Stored options were validated when the run was made; validating again
  // fills options a newer build added, at their defaults.
  RFS_ASSIGN_OR_RETURN(out.options,
                       out.variant->options.Parse(spec["options"]));
  out.run = std::move(*run);
  return out;
}

// The map-frame trajectory of the run a derived run starts from.
StatusOr<std::vector<slam::VariantPose>> SourcePoses(
    storage::RunStore& runs, const storage::RunRecord& run) {
  std::vector<slam::VariantPose> out;
  if (!run.source_run) return out;
  RFS_ASSIGN_OR_RETURN(const std::vector<storage::RunPose> poses,
                       runs.Poses(*run.source_run, storage::PoseFrame::kMap));
  if (poses.empty()) {
    return FailedPreconditionError("source run " +
                                       std::to_string(run.source_run->value()) +
                                       " has no trajectory (is it done?)",
                                   "source_run");
  }
  for (const storage::RunPose& p : poses) {
    out.push_back({p.t, p.frame_T_base, p.source});
  }
  return out;
}

storage::RunResults ToRunResults(slam::VariantResult r) {
  storage::RunResults out;
  const auto poses = [](std::vector<slam::VariantPose>& in) {
    std::vector<storage::RunPose> v;
    v.reserve(in.size());
    for (slam::VariantPose& p : in) {
      v.push_back({p.t, p.frame_T_base, std::move(p.source)});
    }
    return v;
  };
  out.map_poses = poses(r.map_poses);
  out.building_poses = poses(r.building_poses);
  for (slam::VariantArtifact& a : r.artifacts) {
    out.artifacts.push_back(
        {std::move(a.name), std::move(a.media_type), std::move(a.bytes)});
  }
  out.summary_json = std::move(r.summary_json);
  return out;
}

StatusOr<nlohmann::json> RunOneRun(const slam::VariantCatalog& catalog,
                                   jobs::JobContext& ctx) {
  const nlohmann::json& params = ctx.params();
  if (!params.contains("run_id") || !params["run_id"].is_number_integer()) {
    return InvalidArgumentError("the job has no integer run_id", "run_id");
  }
  const RunId run_id(params["run_id"].get<int64_t>());
  RFS_ASSIGN_OR_RETURN(DbPool::Lease lease, ctx.pool().Acquire());
  storage::Database& db = lease.db();
  storage::RunStore runs(db);
  RFS_ASSIGN_OR_RETURN(const RunSpec spec, ReadRunSpec(catalog, runs, run_id));
  RFS_RETURN_IF_ERROR(runs.SetState(run_id, storage::JobState::kRunning));

  ctx.SetProgress(0, "loading the survey");
  RFS_ASSIGN_OR_RETURN(const SurveyInputs inputs,
                       LoadSurveyHeader(db, spec.run.survey_id));
  RFS_ASSIGN_OR_RETURN(
      const slam::SurveyData survey,
      LoadSurveyData(db, inputs, spec.variant->inputs, lease.dir().frames()));
  slam::VariantInput in{survey, spec.options, spec.run.seed, {}, {}};
  RFS_ASSIGN_OR_RETURN(in.source_map_poses, SourcePoses(runs, spec.run));
  in.hooks.progress = [&ctx](double f, std::string_view stage) {
    ctx.SetProgress(0.02 + 0.95 * std::clamp(f, 0.0, 1.0), std::string(stage));
  };
  in.hooks.cancelled = [&ctx] { return ctx.stop_requested(); };
  RFS_ASSIGN_OR_RETURN(slam::VariantResult result, spec.variant->run(in));
  if (ctx.stop_requested()) return CancelledError("the run was stopped");
  storage::RunResults results = ToRunResults(std::move(result));

  ctx.SetProgress(0.97, "evaluating against the ground truth");
  std::string plot;
  const nlohmann::json metrics = ComputeRunMetrics(inputs, results, &plot);
  results.metrics_json = metrics.dump();
  if (!plot.empty()) {
    results.artifacts.push_back(
        {"trajectory.png", "image/png", std::move(plot)});
  }
  results.code_version =
      std::string(VersionString()) + " (" + std::string(GitCommit()) + ")";
  ctx.SetProgress(0.98, "storing the results");
  {
    RFS_ASSIGN_OR_RETURN(auto tx, storage::Transaction::Begin(db));
    RFS_RETURN_IF_ERROR(runs.SaveResults(run_id, results, Now()));
    RFS_RETURN_IF_ERROR(tx.Commit());
  }
  return nlohmann::json{{"run_id", run_id.value()},
                        {"poses", results.map_poses.size()},
                        {"building_poses", results.building_poses.size()},
                        {"artifacts", results.artifacts.size()},
                        {"metrics", metrics}};
}

}  // namespace

Status RegisterRunKinds(const slam::VariantCatalog& catalog,
                        DbPool& pool,
                        jobs::JobKindRegistry& kinds) {
  jobs::JobKind kind;
  kind.name = kRunJobKind;
  kind.max_attempts = 2;
  kind.run = [&catalog](jobs::JobContext& ctx) {
    return RunOneRun(catalog, ctx);
  };
  // A failed or cancelled job leaves its run in that state (a done one
  // marked it done with its results, in the same transaction).
  kind.on_terminal = [&pool](const storage::JobRecord& job) {
    if (job.state == storage::JobState::kDone) return;
    const nlohmann::json params =
        nlohmann::json::parse(job.params_json, nullptr, false);
    if (params.is_discarded() || !params.contains("run_id") ||
        !params["run_id"].is_number_integer()) {
      return;
    }
    auto lease = pool.Acquire();
    if (!lease.ok()) return;
    // The API reads the job's state for runs whose write was lost here.
    (void)storage::RunStore(lease->db())
        .SetState(RunId(params["run_id"].get<int64_t>()), job.state);
  };
  RFS_RETURN_IF_ERROR(kinds.Register(std::move(kind)));
  return Status::Ok();
}

}  // namespace rfs::server::runs
