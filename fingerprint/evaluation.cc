#include "fingerprint/evaluation.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <string>

namespace rfs::fingerprint {

double Percentile(std::vector<double> values, double fraction) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  const double pos = std::clamp(fraction, 0.0, 1.0) * (values.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, values.size() - 1);
  return values[lo] + (pos - lo) * (values[hi] - values[lo]);
}

ErrorStats ComputeErrorStats(const std::vector<double>& errors_m,
                             const std::vector<int>& floor_correct,
                             const std::vector<int>& exact_flags,
                             int64_t failed,
                             const std::vector<int>& building_correct) {
  ErrorStats s;
  s.failed = failed;
  s.queries = static_cast<int64_t>(errors_m.size());
  if (errors_m.empty()) return s;
  double sum = 0;
  int64_t exact = 0, floors_known = 0, floors_right = 0;
  int64_t buildings_known = 0, buildings_right = 0;
  for (size_t i = 0; i < errors_m.size(); ++i) {
    sum += errors_m[i];
    s.max_m = std::max(s.max_m, errors_m[i]);
    const int fc = i < floor_correct.size() ? floor_correct[i] : -1;
    if (fc >= 0) {
      ++floors_known;
      floors_right += fc;
    }
    const int bc = i < building_correct.size() ? building_correct[i] : -1;
    if (bc >= 0) {
      ++buildings_known;
      buildings_right += bc;
    }
    if (i < exact_flags.size() && exact_flags[i] == 1) ++exact;
  }
  s.mean_m = sum / errors_m.size();
  s.median_m = Percentile(errors_m, 0.5);
  s.p75_m = Percentile(errors_m, 0.75);
  s.p90_m = Percentile(errors_m, 0.9);
  s.exact_point_rate = static_cast<double>(exact) / errors_m.size();
  if (floors_known > 0)
    s.floor_accuracy = static_cast<double>(floors_right) / floors_known;
  if (buildings_known > 0) {
    s.building_accuracy =
        static_cast<double>(buildings_right) / buildings_known;
  }
  return s;
}

std::vector<CdfPoint> EmpiricalCdf(std::vector<double> errors_m) {
  std::sort(errors_m.begin(), errors_m.end());
  std::vector<CdfPoint> out;
  out.reserve(errors_m.size());
  for (size_t i = 0; i < errors_m.size(); ++i) {
    // Ties collapse to their last (highest) fraction.
    if (!out.empty() && out.back().error_m == errors_m[i]) out.pop_back();
    out.push_back({errors_m[i], static_cast<double>(i + 1) / errors_m.size()});
  }
  return out;
}

std::string Evaluation::ToString() const {
  std::string out =
      "method      mean_m  median_m     p75_m     p90_m   exact building  "
      "floor   failed\n";
  for (const MethodResult& m : methods) {
    char line[256];
    const ErrorStats& s = m.stats;
    char floor[16] = "     -";
    char building[16] = "       -";
    if (s.floor_accuracy)
      std::snprintf(floor, sizeof(floor), "%6.3f", *s.floor_accuracy);
    if (s.building_accuracy) {
      std::snprintf(building, sizeof(building), "%8.3f", *s.building_accuracy);
    }
    std::snprintf(line,
                  sizeof(line),
                  "%-8s %9.3f %9.3f %9.3f %9.3f %7.3f %s %s %8lld\n",
                  std::string(MethodName(m.method)).c_str(),
                  s.mean_m,
                  s.median_m,
                  s.p75_m,
                  s.p90_m,
                  s.exact_point_rate,
                  building,
                  floor,
                  static_cast<long long>(s.failed));
    out += line;
  }
  return out;
}

namespace {

// A site's or an answer's building by name, as the queries give it.
std::optional<std::string> BuildingName(const FingerprintMap& map,
                                        const std::optional<int>& b) {
  return b ? std::optional<std::string>(map.buildings[*b])
           : std::optional<std::string>();
}

std::string QueryName(const LabelledQuery& query, size_t index) {
  return query.label.empty() ? "queries[" + std::to_string(index) + "]"
                             : query.label;
}

// The calibrator of `device`, made on its first query.
StatusOr<DeviceCalibrator*> CalibratorOf(
    std::map<std::string, DeviceCalibrator>& calibrators,
    const std::string& device,
    const CalibrationOptions& options) {
  auto it = calibrators.find(device);
  if (it == calibrators.end()) {
    RFS_ASSIGN_OR_RETURN(DeviceCalibrator created,
                         DeviceCalibrator::Create(options));
    it = calibrators.emplace(device, std::move(created)).first;
  }
  return &it->second;
}

// The sites leave-one-out hides from `query`: those on its building and
// floor within `radius_m` of its true position.
std::vector<int> SitesNear(const FingerprintMap& map,
                           const LabelledQuery& query,
                           double radius_m) {
  const std::vector<Site>& sites = map.sites;
  const double r2 = radius_m * radius_m;
  std::vector<int> out;
  for (size_t s = 0; s < sites.size(); ++s) {
    if (sites[s].floor == query.floor &&
        (!query.building ||
         BuildingName(map, sites[s].building) == query.building) &&
        (sites[s].position_m - query.position_m).squaredNorm() <= r2)
      out.push_back(static_cast<int>(s));
  }
  return out;
}

// Whether `loc`, `error_m` from the truth and on the right building and
// floor (`level_ok`), counts as an exact point (EvaluationOptions).
bool IsExactPoint(const EvaluationOptions& options,
                  const LabelledQuery& query,
                  const Location& loc,
                  double error_m,
                  bool level_ok) {
  bool exact = level_ok;
  if (options.reference_points.empty()) {
    return exact && error_m <= options.exact_radius_m;
  }
  // The truth must be the nearest reference point to the estimate.
  for (const auto& p : options.reference_points) {
    if (!exact) break;
    if (p.floor != query.floor || p.building != query.building) continue;
    if ((p.position_m - query.position_m).norm() < 1e-6) continue;
    if ((p.position_m - loc.position_m).norm() < error_m) exact = false;
  }
  return exact;
}

// One method's answer to `query`, scored into `r`.
void RecordAnswer(const FingerprintMap& map,
                  const EvaluationOptions& options,
                  const LabelledQuery& query,
                  Location loc,
                  MethodResult& r) {
  const double error = (loc.position_m - query.position_m).norm();
  r.errors_m.push_back(error);
  r.query_errors_m.push_back(error);
  // Queries without a building (one-building data) are not asked one.
  const bool building_ok =
      !query.building || BuildingName(map, loc.building) == query.building;
  const int floor_ok =
      query.floor ? (building_ok && loc.floor == query.floor ? 1 : 0) : -1;
  r.floor_correct.push_back(floor_ok);
  r.building_correct.push_back(query.building ? (building_ok ? 1 : 0) : -1);
  const bool exact =
      IsExactPoint(options, query, loc, error, floor_ok != 0 && building_ok);
  r.exact.push_back(exact ? 1 : 0);
  r.locations.push_back(std::move(loc));
}

}  // namespace

StatusOr<Evaluation> EvaluateQueries(const Localizer& localizer,
                                     const std::vector<LabelledQuery>& queries,
                                     const EvaluationOptions& options,
                                     const ProgressFn& progress) {
  const auto start = std::chrono::steady_clock::now();
  RFS_RETURN_IF_ERROR(options.Validate());
  if (queries.empty()) return InvalidArgumentError("no queries", "queries");
  const FingerprintMap& map = localizer.map();
  Evaluation eval;
  for (Method m : options.methods) {
    MethodResult r;
    r.method = m;
    eval.methods.push_back(std::move(r));
  }
  std::vector<int64_t> failed(options.methods.size(), 0);
  using DeviceLevels = EvaluationOptions::DeviceLevels;
  std::map<std::string, DeviceCalibrator> calibrators;
  for (size_t qi = 0; qi < queries.size(); ++qi) {
    const LabelledQuery& query = queries[qi];
    LocateOptions locate;
    locate.align_offset = options.device_levels == DeviceLevels::kAlignEach;
    DeviceCalibrator* calibrator = nullptr;
    if (options.device_levels == DeviceLevels::kCalibrate) {
      RFS_ASSIGN_OR_RETURN(
          calibrator,
          CalibratorOf(calibrators, query.device, options.calibration));
      locate.correction = calibrator->state().correction;
      locate.align_offset = !calibrator->state().calibrated;
    }
    if (options.leave_one_out) {
      locate.excluded_sites = SitesNear(map, query, options.leave_out_radius_m);
    }
    // Building and floor once for every method.
    if (options.methods.size() > 1) {
      StatusOr<LevelChoice> levels =
          localizer.ChooseLevels(query.scans, locate);
      if (levels.ok() && levels->decided) locate.levels = *levels;
    }
    for (size_t mi = 0; mi < options.methods.size(); ++mi) {
      MethodResult& r = eval.methods[mi];
      StatusOr<Location> loc = localizer.Locate(query.scans, r.method, locate);
      if (loc.ok()) {
        RecordAnswer(map, options, query, std::move(*loc), r);
      } else if (loc.status().code() == StatusCode::kFailedPrecondition) {
        ++failed[mi];
        r.locations.push_back(std::nullopt);
        r.query_errors_m.push_back(std::nan(""));
      } else {
        return loc.status().WithContext(QueryName(query, qi));
      }
    }
    // The device learns from the query once it was answered, as the
    // server's calibration does.
    if (calibrator != nullptr) {
      RFS_RETURN_IF_ERROR(calibrator->Observe(localizer, query.scans)
                              .status()
                              .WithContext(QueryName(query, qi)));
    }
    if (progress && (qi % 32 == 0 || qi + 1 == queries.size()))
      progress(static_cast<double>(qi + 1) / queries.size(), "queries");
  }
  for (size_t mi = 0; mi < eval.methods.size(); ++mi) {
    MethodResult& r = eval.methods[mi];
    r.stats = ComputeErrorStats(
        r.errors_m, r.floor_correct, r.exact, failed[mi], r.building_correct);
  }
  eval.elapsed_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  return eval;
}

std::vector<LabelledQuery> QueriesAlongTrajectory(
    const std::vector<WifiScan>& scans,
    const std::vector<StampedPose2d>& trajectory,
    double window_s,
    double step_s,
    std::optional<int> floor,
    std::optional<std::string> building,
    const std::vector<std::optional<PoseLevel>>& levels) {
  std::vector<LabelledQuery> out;
  if (scans.empty() || trajectory.size() < 2 || !(window_s > 0) ||
      !(step_s > 0)) {
    return out;
  }
  const Time first = scans.front().t;
  const Time last = scans.back().t;
  size_t begin_index = 0;
  for (Time end = first + Duration::FromSeconds(window_s); end <= last;
       end = end + Duration::FromSeconds(step_s)) {
    const Time begin = end - Duration::FromSeconds(window_s);
    while (begin_index < scans.size() && scans[begin_index].t <= begin) {
      ++begin_index;
    }
    LabelledQuery q;
    for (size_t i = begin_index; i < scans.size() && scans[i].t <= end; ++i) {
      q.scans.push_back(scans[i]);
    }
    if (q.scans.empty()) continue;
    const Time mid = begin + Duration::FromSeconds(0.5 * window_s);
    auto hi = std::lower_bound(
        trajectory.begin(),
        trajectory.end(),
        mid,
        [](const StampedPose2d& p, Time t) { return p.t < t; });
    if (hi == trajectory.end()) break;
    q.position_m = hi->map_T_base.translation();
    q.floor = floor;
    q.building = building;
    if (!levels.empty()) {
      const auto& level = levels[static_cast<size_t>(hi - trajectory.begin())];
      if (!level) continue;
      q.floor = level->floor;
      q.building = level->building;
    }
    q.label = "t=" + std::to_string((mid - first).seconds());
    out.push_back(std::move(q));
  }
  return out;
}

}  // namespace rfs::fingerprint
