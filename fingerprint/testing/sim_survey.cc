#include "fingerprint/testing/sim_survey.h"

#include <algorithm>
#include <limits>

#include "fingerprint/map_change.h"
#include "ingest/bundle_reader.h"
#include "sim/campus.h"

namespace rfs::fingerprint::testing {

StatusOr<SimulatedSurvey> SimulateSurvey(
    sim::SimulationOptions options, const std::filesystem::path& work_dir) {
  // One frame every 50 s keeps the bundle valid and the run short.
  options.frame_rate_hz = 0.02;
  const std::filesystem::path bundle =
      work_dir / (std::string(sim::SurveyKindName(options.kind)) + "-" +
                  std::to_string(options.seed) +
                  (options.phone ? "-" + options.phone->name : "") + ".tar");
  RFS_ASSIGN_OR_RETURN(sim::SimulationResult result,
                       sim::Simulate(options, bundle));
  ingest::MemorySink sink;
  ingest::ValidationReport report;
  RFS_ASSIGN_OR_RETURN(
      auto stats,
      ingest::ReadBundle(bundle, ingest::BundleReaderOptions{}, sink, report));
  (void)stats;
  if (!report.ok()) return report.ToStatus();
  SimulatedSurvey out;
  out.summary = result.summary;
  out.scans = std::move(sink.Of<streams::Wifi>());
  out.manifest = sink.manifest;
  for (const GroundTruthPose& p : sink.Of<streams::GroundTruth>()) {
    out.truth.push_back({p.t, p.reference_T_body.ToRigid2()});
    out.truth_z.push_back(p.reference_T_body.translation().z());
  }
  return out;
}

std::vector<std::optional<PoseLevel>> PoseLevels(const SimulatedSurvey& walk) {
  std::vector<std::optional<PoseLevel>> out(walk.truth.size());
  if (!walk.manifest.levels) return out;
  for (size_t i = 0; i < walk.truth.size(); ++i) {
    const Eigen::Vector2d p = walk.truth[i].map_T_base.translation();
    const auto level =
        ingest::LevelAt(*walk.manifest.levels, p.x(), p.y(), walk.truth_z[i]);
    if (level) out[i] = PoseLevel{level->building, level->floor};
  }
  return out;
}

StatusOr<FingerprintMap> SimulateCampusMap(
    uint64_t environment_seed,
    uint64_t seed,
    double survey_s,
    const std::filesystem::path& work_dir,
    const MapBuilderOptions& map_options) {
  RFS_ASSIGN_OR_RETURN(const sim::Campus campus, sim::MakeCampus("campus"));
  std::vector<FingerprintMap> maps;
  for (const sim::CampusBuilding& b : campus.buildings) {
    for (int f = 0; f < b.floors; ++f) {
      sim::SimulationOptions o;
      o.world = "campus";
      o.campus_building = b.name;
      o.campus_floor = f;
      o.duration_s = survey_s;
      o.seed = seed + maps.size();
      o.environment_seed = environment_seed;
      o.drive.mode = sim::NavigationMode::kScripted;
      RFS_ASSIGN_OR_RETURN(SimulatedSurvey survey, SimulateSurvey(o, work_dir));
      MapBuilderOptions mo = map_options;
      mo.building = b.name;
      mo.floor = f;
      RFS_ASSIGN_OR_RETURN(MapBuildResult built,
                           BuildFingerprintMap(survey.truth, survey.scans, mo));
      maps.push_back(std::move(built.map));
    }
  }
  // The surveys are of different floors: nothing pools, each site keeps
  // its building and floor.
  CombineOptions combine;
  combine.weighting = CombineWeighting::kChosen;
  combine.weights.assign(maps.size(), 1.0);
  RFS_ASSIGN_OR_RETURN(CombinedMap combined, CombineMaps(maps, combine));
  return std::move(combined.map);
}

std::vector<LabelledQuery> WalkQueries(const SimulatedSurvey& walk,
                                       double window_s,
                                       double step_s) {
  // The office world's one floor is 3 (its manifest says so).
  return QueriesAlongTrajectory(walk.scans, walk.truth, window_s, step_s, 3);
}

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
    size_t* on_floors) {
  sim::SimulationOptions o;
  o.world = "campus";
  o.kind = sim::SurveyKind::kNextDayWalk;
  o.duration_s = walk_s;
  o.seed = seed;
  o.environment_seed = environment_seed;
  o.phone = phone;
  RFS_ASSIGN_OR_RETURN(const SimulatedSurvey walk, SimulateSurvey(o, work_dir));
  std::vector<LabelledQuery> queries = QueriesAlongTrajectory(walk.scans,
                                                              walk.truth,
                                                              window_s,
                                                              step_s,
                                                              std::nullopt,
                                                              std::nullopt,
                                                              PoseLevels(walk));
  if (on_floors != nullptr) *on_floors = queries.size();
  if (near_sites_m > 0) {
    const double r2 = near_sites_m * near_sites_m;
    std::erase_if(queries, [&](const LabelledQuery& q) {
      for (const Site& s : map.sites) {
        if (s.floor == q.floor && s.building &&
            map.buildings[static_cast<size_t>(*s.building)] == *q.building &&
            (s.position_m - q.position_m).squaredNorm() <= r2)
          return false;
      }
      return true;
    });
  }
  for (LabelledQuery& q : queries) q.device = phone.name;
  return queries;
}

double DistanceToPath(const std::vector<StampedPose2d>& path,
                      const Eigen::Vector2d& point_m) {
  double best = std::numeric_limits<double>::infinity();
  for (const StampedPose2d& p : path)
    best = std::min(best, (p.map_T_base.translation() - point_m).norm());
  return best;
}

}  // namespace rfs::fingerprint::testing
