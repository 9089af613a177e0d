#include "server/fingerprints/fingerprint_job.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <optional>
#include <string>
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

double Yaw(const Rigid3d& p) {
  const Eigen::Vector3d x = p.rotation() * Eigen::Vector3d::UnitX();
  return std::atan2(x.y(), x.x());
}

// A manifest's floor as a number ("3", "-1"); nullopt for none or a name
// ("ground").
std::optional<int> FloorNumber(const std::string& floor) {
  if (floor.empty() || floor.size() > 6) return std::nullopt;
  char* end = nullptr;
  const long v = std::strtol(floor.c_str(), &end, 10);
  if (*end != '\0') return std::nullopt;
  return static_cast<int>(v);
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
      const OptionValues values,
      MapBuildOptionSchema().Parse(
          options.is_discarded() ? nlohmann::json::object() : options));
  const nlohmann::json effective = MapBuildOptionSchema().Write(values);
  MapBuildOptions build = MapBuildOptionSchema().defaults();
  MapBuildOptionSchema().Apply(values, build);
  fingerprint::MapBuilderOptions& builder = build.builder;
  RFS_RETURN_IF_ERROR(builder.Validate());
  RFS_ASSIGN_OR_RETURN(const storage::PoseFrame frame,
                       storage::ParsePoseFrame(record->frame));
  ctx.SetProgress(0.02, "loading the run's trajectory and the WiFi scans");
  RFS_ASSIGN_OR_RETURN(auto poses,
                       storage::RunStore(db).Poses(*record->run, frame));
  RFS_ASSIGN_OR_RETURN(auto inputs,
                       runs::LoadSurveyInputs(db, record->survey_id));
  // The survey's building and floor, as its manifest names them, go into
  // every site (a campus map combines the maps of several).
  if (!inputs.manifest.building.empty())
    builder.building = inputs.manifest.building;
  if (const std::optional<int> floor = FloorNumber(inputs.manifest.floor))
    builder.floor = *floor;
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
                           inputs.records.Of<streams::Wifi>(),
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

const OptionSchema<MapBuildOptions>& MapBuildOptionSchema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<MapBuildOptions>();
    s->Include(RFS_OPTION_FIELD(builder),
               fingerprint::MapBuilderOptions::Schema())
        .AddChoice("frame",
                   RFS_OPTION_FIELD(frame),
                   {"auto", "building", "map"},
                   "The trajectory that places the sites: the run's "
                   "building-frame one when it is registered (auto), or its "
                   "map frame.");
    return s;
  }();
  return *schema;
}

StatusOr<EnqueuedMap> EnqueueFingerprintMap(storage::Database& db,
                                            RunId run,
                                            const std::string& name,
                                            const nlohmann::json& options,
                                            std::optional<int64_t> owner_token,
                                            Time now) {
  RFS_ASSIGN_OR_RETURN(const OptionValues values,
                       MapBuildOptionSchema().Parse(options));
  MapBuildOptions build = MapBuildOptionSchema().defaults();
  MapBuildOptionSchema().Apply(values, build);
  RFS_RETURN_IF_ERROR(build.builder.Validate());
  const nlohmann::json effective = MapBuildOptionSchema().Write(values);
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
  std::string frame = build.frame;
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

StatusOr<int64_t> CombineStoredMaps(storage::Database& db,
                                    const std::vector<StoredMap>& inputs,
                                    const fingerprint::CombineOptions& o,
                                    const std::optional<std::string>& name,
                                    Time now) {
  if (inputs.empty()) return InvalidArgumentError("no maps", "maps");
  std::vector<fingerprint::FingerprintMap> maps;
  for (size_t i = 0; i < inputs.size(); ++i) {
    if (inputs[i].record.frame != inputs[0].record.frame) {
      return InvalidArgumentError(
          "map " + std::to_string(inputs[i].record.id) + " is in the " +
              inputs[i].record.frame + " frame, map " +
              std::to_string(inputs[0].record.id) + " in the " +
              inputs[0].record.frame + " frame",
          "maps[" + std::to_string(i) + "]");
    }
    maps.push_back(inputs[i].map);
  }
  RFS_ASSIGN_OR_RETURN(const fingerprint::CombinedMap combined,
                       fingerprint::CombineMaps(maps, o));
  const StoredMap& newest = *std::max_element(
      inputs.begin(), inputs.end(), [](const auto& a, const auto& b) {
        return a.record.id < b.record.id;
      });
  nlohmann::json summary = {
      {"combined_from", nlohmann::json::array()},
      {"input_sites", combined.summary.input_sites},
      {"output_sites", combined.summary.output_sites},
      {"pooled_sites", combined.summary.pooled_sites},
      {"dropped_sites", combined.summary.dropped_sites},
      {"mean_site_weight", combined.summary.mean_site_weight},
      {"buildings", combined.map.buildings}};
  std::string default_name = "combined";
  for (const auto& in : inputs) {
    summary["combined_from"].push_back(std::to_string(in.record.id));
    default_name += " " + std::to_string(in.record.id);
  }
  storage::NewFingerprintMap m;
  m.survey_id = newest.record.survey_id;
  m.name = name.value_or(default_name);
  m.frame = newest.record.frame;
  const auto& schema = fingerprint::CombineOptions::Schema();
  nlohmann::json options = schema.Write(schema.ValuesOf(o));
  options["weights"] = o.weights;  // A list, outside the schema.
  m.options_json = options.dump();
  storage::FingerprintMapContent content;
  content.cbor = EncodeMapCbor(combined.map);
  content.site_count = static_cast<int64_t>(combined.map.sites.size());
  content.ap_count = static_cast<int64_t>(combined.map.access_points.size());
  content.summary_json = summary.dump();
  storage::FingerprintStore store(db);
  RFS_ASSIGN_OR_RETURN(auto tx, storage::Transaction::Begin(db));
  RFS_ASSIGN_OR_RETURN(const int64_t id, store.Insert(m, now));
  RFS_RETURN_IF_ERROR(store.SaveContent(id, content, now));
  RFS_RETURN_IF_ERROR(tx.Commit());
  return id;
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
