// DP-SLAM over a whole log: RunDpSlam and its summary.
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "slam/dpslam.h"
#include "slam/internal/dpslam_impl.h"
#include "slam/wheel_odometry.h"

namespace rfs::slam {

using internal::dpslam::MsSince;

std::string DpSlamSummary::ToString() const {
  char buffer[768];
  std::snprintf(
      buffer,
      sizeof(buffer),
      "DP-SLAM: %d scans (%d integrated, %d small motion, %d sparse, %d "
      "without odometry), %d particles x %d samples, %.1f ms per integrated "
      "scan (max %.1f), %.3f s per s of data, effective particles mean %.1f "
      "(min %.1f), %d resamplings, %.1f %% of matches fell back, peak "
      "memory %.1f MB (%lld nodes, %lld entries, %lld cells)",
      scans,
      integrated,
      skipped_small_motion,
      skipped_sparse,
      skipped_outside_odometry,
      particles,
      samples,
      ms_per_integrated_scan,
      max_ms_per_scan,
      data_s > 0 ? total_s / data_s : 0.0,
      mean_effective_particles,
      min_effective_particles,
      resamplings,
      100.0 * match_failure_share,
      static_cast<double>(peak_memory.bytes) / 1e6,
      static_cast<long long>(peak_memory.ancestry_nodes),
      static_cast<long long>(peak_memory.map_entries),
      static_cast<long long>(peak_memory.observed_cells));
  return buffer;
}

StatusOr<DpSlamRun> RunDpSlam(const std::vector<Scan2d>& scans,
                              const std::vector<OdometryPose>& odometry,
                              const Rigid2d& base_T_laser,
                              const DpSlamOptions& options,
                              const DpSlamMapOptions& map_options,
                              const RunHooks& hooks) {
  const auto start = std::chrono::steady_clock::now();
  RFS_ASSIGN_OR_RETURN(DpSlam slam, DpSlam::Create(options, base_T_laser));
  DpSlamRun run;
  DpSlamSummary& summary = run.summary;
  summary.particles = options.particles;
  summary.samples = options.resampling == DpSlamResampling::kAdaptive
                        ? options.particles
                        : options.particles * options.samples_per_particle;
  summary.scans = static_cast<int>(scans.size());
  std::optional<Time> first_t, last_t;
  double ms_sum = 0, neff_sum = 0;
  int64_t matched = 0, match_failures = 0;
  summary.min_effective_particles = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < scans.size(); ++i) {
    if (hooks.Cancelled()) {
      return CancelledError("DP-SLAM cancelled at scan " + std::to_string(i));
    }
    const std::optional<Rigid2d> odom = InterpolatePose(odometry, scans[i].t);
    if (!odom.has_value()) {
      ++summary.skipped_outside_odometry;
    } else {
      auto step = slam.AddScan(scans[i], *odom);
      if (!step.ok()) {
        return step.status().WithContext("scan " + std::to_string(i));
      }
      if (!first_t) first_t = scans[i].t;
      last_t = scans[i].t;
      switch (step->kind) {
        case DpSlamStepKind::kIntegrated:
          ++summary.integrated;
          summary.resamplings += step->resampled ? 1 : 0;
          matched += step->matched;
          match_failures += step->match_failures;
          ms_sum += step->elapsed_ms;
          neff_sum += step->effective_particles;
          summary.min_effective_particles = std::min(
              summary.min_effective_particles, step->effective_particles);
          break;
        case DpSlamStepKind::kSkippedSmallMotion:
          ++summary.skipped_small_motion;
          break;
        case DpSlamStepKind::kSkippedSparse:
          ++summary.skipped_sparse;
          break;
        case DpSlamStepKind::kInitialized:
          break;
      }
      summary.max_ms_per_scan =
          std::max(summary.max_ms_per_scan, step->elapsed_ms);
      if (step->memory.bytes > summary.peak_memory.bytes) {
        summary.peak_memory = step->memory;
      }
      run.steps.push_back(*step);
    }
    hooks.Report(static_cast<double>(i + 1) / static_cast<double>(scans.size()),
                 "dpslam");
  }
  if (run.steps.empty()) {
    return InvalidArgumentError(
        "no scan lies inside the odometry's time span (" +
        std::to_string(scans.size()) + " scans, " +
        std::to_string(odometry.size()) + " odometry poses)");
  }
  run.trajectory = slam.BestTrajectory();
  RFS_ASSIGN_OR_RETURN(run.map, slam.BestMap(map_options));
  summary.final_memory = slam.Memory();
  if (matched + match_failures > 0) {
    summary.match_failure_share = static_cast<double>(match_failures) /
                                  static_cast<double>(matched + match_failures);
  }
  summary.data_s = (*last_t - *first_t).seconds();
  summary.total_s = MsSince(start) / 1000.0;
  if (summary.integrated > 0) {
    summary.ms_per_integrated_scan = ms_sum / summary.integrated;
    summary.mean_effective_particles = neff_sum / summary.integrated;
  } else {
    summary.min_effective_particles = 0;
  }
  return run;
}

}  // namespace rfs::slam
