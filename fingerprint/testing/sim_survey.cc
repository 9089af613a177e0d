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
  std::vector<LabelledQuery> out;
  if (walk.scans.empty() || walk.truth.size() < 2) return out;
  const Time first = walk.scans.front().t;
  const Time last = walk.scans.back().t;
  for (Time end = first + Duration::FromSeconds(window_s); end <= last;
       end = end + Duration::FromSeconds(step_s)) {
    const Time begin = end - Duration::FromSeconds(window_s);
    LabelledQuery q;
    for (const WifiScan& s : walk.scans) {
      if (s.t > begin && s.t <= end) q.scans.push_back(s);
    }
    if (q.scans.empty()) continue;
    const Time mid = begin + Duration::FromSeconds(0.5 * window_s);
    auto hi = std::lower_bound(
        walk.truth.begin(),
        walk.truth.end(),
        mid,
        [](const StampedPose2d& p, Time t) { return p.t < t; });
    if (hi == walk.truth.end()) break;
    q.position_m = hi->map_T_base.translation();
    q.floor = 3;
    q.label = "walk t=" + std::to_string((mid - first).seconds());
    out.push_back(std::move(q));
  }
  return out;
}

double DistanceToPath(const std::vector<StampedPose2d>& path,
                      const Eigen::Vector2d& point_m) {
  double best = std::numeric_limits<double>::infinity();
  for (const StampedPose2d& p : path)
    best = std::min(best, (p.map_T_base.translation() - point_m).norm());
  return best;
}

}  // namespace rfs::fingerprint::testing
