#include "server/fingerprints/fingerprint_job.h"

#include <cmath>
#include <utility>
#include <vector>

#include "core/time.h"
#include "server/fingerprints/map_codec.h"
#include "server/runs/survey_inputs.h"
#include "storage/fingerprint_store.h"
#include "storage/job_store.h"
#include "storage/run_store.h"

namespace rfs::server::fingerprints {
namespace {

using runs::OptionSpec;
using Type = OptionSpec::Type;

double Yaw(const Rigid3d& p) {
  const Eigen::Vector3d x = p.rotation() * Eigen::Vector3d::UnitX();
  return std::atan2(x.y(), x.x());
}

StatusOr<nlohmann::json> BuildOne(DbPool& pool,
                                  FingerprintService& service,
                                  jobs::JobContext& ctx) {
  const nlohmann::json& params = ctx.params();
  if (!params.contains("map_id") || !params["map_id"].is_number_integer()) {
    return InvalidArgumentError("the job has no map_id", "params.map_id");
  }
  const int64_t map_id = params["map_id"].get<int64_t>();
  RFS_ASSIGN_OR_RETURN(DbPool::Lease lease, pool.Acquire());
  storage::Database& db = lease.db();
  storage::FingerprintStore maps(db);
  RFS_ASSIGN_OR_RETURN(auto record, maps.Find(map_id));
  if (!record)
    return NotFoundError("no fingerprint map " + std::to_string(map_id));
  if (!record->run) {
    return FailedPreconditionError("the map's run was deleted", "run");
  }
  RFS_RETURN_IF_ERROR(maps.SetState(map_id, storage::JobState::kRunning));
  const nlohmann::json options =
      nlohmann::json::parse(record->options_json, nullptr, false);
  RFS_ASSIGN_OR_RETURN(
      auto effective,
      MapBuildOptionTable().Validate(
          options.is_discarded() ? nlohmann::json::object() : options));
  RFS_ASSIGN_OR_RETURN(auto builder, MapBuilderOptionsFrom(effective));
  RFS_ASSIGN_OR_RETURN(const storage::PoseFrame frame,
                       storage::ParsePoseFrame(record->frame));
  ctx.SetProgress(0.02, "loading the run's trajectory and the WiFi scans");
  RFS_ASSIGN_OR_RETURN(auto poses,
                       storage::RunStore(db).Poses(*record->run, frame));
  RFS_ASSIGN_OR_RETURN(auto inputs,
                       runs::LoadSurveyInputs(db, record->survey_id));
  std::vector<fingerprint::StampedPose2d> trajectory;
  trajectory.reserve(poses.size());
  for (const auto& p : poses) {
    trajectory.push_back({p.t,
                          Rigid2d(p.frame_T_base.translation().x(),
                                  p.frame_T_base.translation().y(),
                                  Yaw(p.frame_T_base))});
  }
  if (ctx.stop_requested()) return CancelledError("cancelled");
  RFS_ASSIGN_OR_RETURN(auto built,
                       fingerprint::BuildFingerprintMap(
                           trajectory,
                           inputs.wifi,
                           builder,
                           [&ctx](double f, std::string_view stage) {
                             ctx.SetProgress(0.05 + 0.9 * f,
                                             std::string(stage));
                           }));
  const auto& s = built.summary;
  const nlohmann::json summary = {
      {"scans", s.scans},
      {"scans_used", s.scans_used},
      {"scans_outside_trajectory", s.scans_outside_trajectory},
      {"scans_in_trajectory_gaps", s.scans_in_trajectory_gaps},
      {"sites", s.sites},
      {"sites_dropped", s.sites_dropped},
      {"access_points", s.access_points},
      {"path_length_m", s.path_length_m},
      {"mean_scans_per_site", s.mean_scans_per_site},
      {"elapsed_s", s.elapsed_s},
      {"options", effective}};
  storage::FingerprintMapContent content;
  content.cbor = EncodeMapCbor(built.map);
  content.site_count = static_cast<int64_t>(built.map.sites.size());
  content.ap_count = static_cast<int64_t>(built.map.access_points.size());
  content.summary_json = summary.dump();
  ctx.SetProgress(0.97, "storing the map");
  {
    RFS_ASSIGN_OR_RETURN(auto tx, storage::Transaction::Begin(db));
    RFS_RETURN_IF_ERROR(maps.SaveContent(map_id, content, Now()));
    RFS_RETURN_IF_ERROR(tx.Commit());
  }
  RFS_RETURN_IF_ERROR(service.Refresh());
  nlohmann::json result = summary;
  result["map_id"] = map_id;
  return result;
}

}  // namespace

const runs::OptionTable& MapBuildOptionTable() {
  static const runs::OptionTable table({
      {"site_spacing_m",
       Type::kNumber,
       2.0,
       0.25,
       50,
       {},
       "Distance between fingerprint sites along the path (paper: 2 m)."},
      {"window_s",
       Type::kNumber,
       20.0,
       1,
       600,
       {},
       "Each site uses the scans of this window around the robot's passage "
       "(paper: 20 s)."},
      {"min_scans_per_site",
       Type::kInteger,
       3,
       1,
       10000,
       {},
       "Sites with fewer scans in their window are dropped."},
      {"max_pose_gap_s",
       Type::kNumber,
       2.0,
       0.05,
       600,
       {},
       "A scan between poses further apart than this is dropped."},
      {"histogram.bin_width_db",
       Type::kNumber,
       2.0,
       0.5,
       20,
       {},
       "SNR histogram bin width (2 dB over 0-80 dB)."},
      {"histogram.default_noise_floor_dbm",
       Type::kNumber,
       -100.0,
       -130,
       -50,
       {},
       "Noise floor for readings that report none."},
      {"frame",
       Type::kString,
       "auto",
       0,
       0,
       {"auto", "building", "map"},
       "The trajectory that places the sites: the run's building-frame one "
       "when it is registered (auto), or its map frame."},
  });
  return table;
}

StatusOr<fingerprint::MapBuilderOptions> MapBuilderOptionsFrom(
    const nlohmann::json& e) {
  using runs::OptionTable;
  fingerprint::MapBuilderOptions o;
  o.site_spacing_m = OptionTable::Get(e, "site_spacing_m").get<double>();
  o.window_s = OptionTable::Get(e, "window_s").get<double>();
  o.min_scans_per_site = OptionTable::Get(e, "min_scans_per_site").get<int>();
  o.max_pose_gap_s = OptionTable::Get(e, "max_pose_gap_s").get<double>();
  o.histogram.bin_width_db =
      OptionTable::Get(e, "histogram.bin_width_db").get<double>();
  o.histogram.default_noise_floor_dbm =
      OptionTable::Get(e, "histogram.default_noise_floor_dbm").get<double>();
  RFS_RETURN_IF_ERROR(o.Validate());
  return o;
}

StatusOr<EnqueuedMap> EnqueueFingerprintMap(storage::Database& db,
                                            RunId run,
                                            const std::string& name,
                                            const nlohmann::json& options,
                                            std::optional<int64_t> owner_token,
                                            Time now) {
  RFS_ASSIGN_OR_RETURN(auto effective, MapBuildOptionTable().Validate(options));
  auto builder = MapBuilderOptionsFrom(effective);
  if (!builder.ok()) return builder.status();
  RFS_ASSIGN_OR_RETURN(auto tx, storage::Transaction::Begin(db));
  storage::RunStore runs(db);
  RFS_ASSIGN_OR_RETURN(auto record, runs.Find(run));
  if (!record) {
    return NotFoundError("no run " + std::to_string(run.value()), "run_id");
  }
  if (record->state != storage::JobState::kDone) {
    return FailedPreconditionError(
        "run " + std::to_string(run.value()) + " is " +
            std::string(storage::JobStateName(record->state)) +
            "; a fingerprint map needs a finished run's trajectory",
        "run_id");
  }
  std::string frame = effective["frame"].get<std::string>();
  if (frame == "auto") {
    RFS_ASSIGN_OR_RETURN(auto building,
                         runs.Poses(run, storage::PoseFrame::kBuilding));
    frame = building.empty() ? "map" : "building";
  }
  storage::NewFingerprintMap m;
  m.survey_id = record->survey_id;
  m.run = run;
  m.name = name.empty()
               ? record->variant + " run " + std::to_string(run.value())
               : name;
  m.frame = frame;
  m.options_json = effective.dump();
  storage::FingerprintStore maps(db);
  RFS_ASSIGN_OR_RETURN(const int64_t map_id, maps.Insert(m, now));
  storage::NewJob job;
  job.kind = kFingerprintMapJobKind;
  job.params_json = nlohmann::json{{"map_id", map_id}}.dump();
  job.owner_token = owner_token;
  RFS_ASSIGN_OR_RETURN(const JobId job_id,
                       storage::JobStore(db).Enqueue(job, now));
  RFS_RETURN_IF_ERROR(maps.SetJob(map_id, job_id));
  RFS_RETURN_IF_ERROR(tx.Commit());
  return EnqueuedMap{map_id, job_id};
}

Status RegisterFingerprintJobKind(DbPool& pool,
                                  std::shared_ptr<FingerprintService> service,
                                  jobs::JobKindRegistry& kinds) {
  jobs::JobKind kind;
  kind.name = kFingerprintMapJobKind;
  kind.max_attempts = 2;
  kind.run = [&pool, service](jobs::JobContext& ctx) {
    return BuildOne(pool, *service, ctx);
  };
  kind.on_terminal = [&pool](const storage::JobRecord& job) {
    if (job.state == storage::JobState::kDone) return;
    const nlohmann::json params =
        nlohmann::json::parse(job.params_json, nullptr, false);
    if (params.is_discarded() || !params.contains("map_id") ||
        !params["map_id"].is_number_integer()) {
      return;
    }
    auto lease = pool.Acquire();
    if (!lease.ok()) return;
    (void)storage::FingerprintStore(lease->db())
        .SetState(params["map_id"].get<int64_t>(), job.state);
  };
  return kinds.Register(std::move(kind));
}

}  // namespace rfs::server::fingerprints
