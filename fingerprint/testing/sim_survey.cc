#include "fingerprint/testing/sim_survey.h"

#include <algorithm>
#include <limits>

#include "ingest/bundle_reader.h"

namespace rfs::fingerprint::testing {

StatusOr<SimulatedSurvey> SimulateSurvey(
    sim::SimulationOptions options, const std::filesystem::path& work_dir) {
  // One frame every 50 s keeps the bundle valid and the run short.
  options.frame_rate_hz = 0.02;
  const std::filesystem::path bundle =
      work_dir / (std::string(sim::SurveyKindName(options.kind)) + "-" +
                  std::to_string(options.seed) + ".tar");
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
  out.scans = std::move(sink.wifi_scans);
  for (const GroundTruthPose& p : sink.groundtruth)
    out.truth.push_back({p.t, p.reference_T_body.ToRigid2()});
  return out;
}

std::vector<LabelledQuery> WalkQueries(const SimulatedSurvey& walk,
                                       double window_s,
                                       double step_s) {
  // The office world's one floor is 3 (its manifest says so).
  return QueriesAlongTrajectory(walk.scans, walk.truth, window_s, step_s, 3);
}

double DistanceToPath(const std::vector<StampedPose2d>& path,
                      const Eigen::Vector2d& point_m) {
  double best = std::numeric_limits<double>::infinity();
  for (const StampedPose2d& p : path)
    best = std::min(best, (p.map_T_base.translation() - point_m).norm());
  return best;
}

}  // namespace rfs::fingerprint::testing
