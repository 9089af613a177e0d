#include "fingerprint/evaluation.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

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
                             int64_t failed) {
  ErrorStats s;
  s.failed = failed;
  s.queries = static_cast<int64_t>(errors_m.size());
  if (errors_m.empty()) return s;
  double sum = 0;
  int64_t exact = 0, floors_known = 0, floors_right = 0;
  for (size_t i = 0; i < errors_m.size(); ++i) {
    sum += errors_m[i];
    s.max_m = std::max(s.max_m, errors_m[i]);
    const int fc = i < floor_correct.size() ? floor_correct[i] : -1;
    if (fc >= 0) {
      ++floors_known;
      floors_right += fc;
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

Status EvaluationOptions::Validate() const {
  if (methods.empty())
    return InvalidArgumentError("no method to evaluate", "methods");
  if (!(exact_radius_m >= 0) || !std::isfinite(exact_radius_m))
    return InvalidArgumentError("must be 0 or positive", "exact_radius_m");
  if (!(leave_out_radius_m >= 0) || !std::isfinite(leave_out_radius_m))
    return InvalidArgumentError("must be 0 or positive", "leave_out_radius_m");
  return Status::Ok();
}

std::string Evaluation::ToString() const {
  std::string out =
      "method      mean_m  median_m     p75_m     p90_m   exact  floor   "
      "failed\n";
  for (const MethodResult& m : methods) {
    char line[256];
    const ErrorStats& s = m.stats;
    char floor[16] = "     -";
    if (s.floor_accuracy)
      std::snprintf(floor, sizeof(floor), "%6.3f", *s.floor_accuracy);
    std::snprintf(line,
                  sizeof(line),
                  "%-8s %9.3f %9.3f %9.3f %9.3f %7.3f %s %8lld\n",
                  std::string(MethodName(m.method)).c_str(),
                  s.mean_m,
                  s.median_m,
                  s.p75_m,
                  s.p90_m,
                  s.exact_point_rate,
                  floor,
                  static_cast<long long>(s.failed));
    out += line;
  }
  return out;
}

StatusOr<Evaluation> EvaluateQueries(const Localizer& localizer,
                                     const std::vector<LabelledQuery>& queries,
                                     const EvaluationOptions& options,
                                     const ProgressFn& progress) {
  const auto start = std::chrono::steady_clock::now();
  RFS_RETURN_IF_ERROR(options.Validate());
  if (queries.empty()) return InvalidArgumentError("no queries", "queries");
  const std::vector<Site>& sites = localizer.map().sites;
  Evaluation eval;
  for (Method m : options.methods) {
    MethodResult r;
    r.method = m;
    eval.methods.push_back(std::move(r));
  }
  std::vector<int64_t> failed(options.methods.size(), 0);
  const double r2 = options.leave_out_radius_m * options.leave_out_radius_m;
  for (size_t qi = 0; qi < queries.size(); ++qi) {
    const LabelledQuery& query = queries[qi];
    LocateOptions locate;
    if (options.leave_one_out) {
      for (size_t s = 0; s < sites.size(); ++s) {
        if (sites[s].floor == query.floor &&
            (sites[s].position_m - query.position_m).squaredNorm() <= r2)
          locate.excluded_sites.push_back(static_cast<int>(s));
      }
    }
    for (size_t mi = 0; mi < options.methods.size(); ++mi) {
      MethodResult& r = eval.methods[mi];
      StatusOr<Location> loc = localizer.Locate(query.scans, r.method, locate);
      if (!loc.ok()) {
        if (loc.status().code() == StatusCode::kFailedPrecondition) {
          ++failed[mi];
          r.locations.push_back(std::nullopt);
          continue;
        }
        return loc.status().WithContext(
            query.label.empty() ? "queries[" + std::to_string(qi) + "]"
                                : query.label);
      }
      const double error = (loc->position_m - query.position_m).norm();
      r.errors_m.push_back(error);
      const int floor_ok =
          query.floor ? (loc->floor == query.floor ? 1 : 0) : -1;
      r.floor_correct.push_back(floor_ok);
      bool exact = floor_ok != 0;
      if (options.reference_points.empty()) {
        exact = exact && error <= options.exact_radius_m;
      } else {
        // The truth must be the nearest reference point to the estimate.
        for (const auto& p : options.reference_points) {
          if (!exact) break;
          if (p.floor != query.floor) continue;
          if ((p.position_m - query.position_m).norm() < 1e-6) continue;
          if ((p.position_m - loc->position_m).norm() < error) exact = false;
        }
      }
      r.exact.push_back(exact ? 1 : 0);
      r.locations.push_back(std::move(*loc));
    }
    if (progress && (qi % 32 == 0 || qi + 1 == queries.size()))
      progress(static_cast<double>(qi + 1) / queries.size(), "queries");
  }
  for (size_t mi = 0; mi < eval.methods.size(); ++mi) {
    MethodResult& r = eval.methods[mi];
    r.stats =
        ComputeErrorStats(r.errors_m, r.floor_correct, r.exact, failed[mi]);
  }
  eval.elapsed_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  return eval;
}

}  // namespace rfs::fingerprint
