// Every 2D laser-log result in one table (docs/algorithms.md, "2D SLAM on
// laser logs"): for each shared CARMEN log (Intel, Freiburg 079) and each 2D
// variant (odometry, tinySLAM, DP-SLAM with each proposal, the submap graph
// SLAM), the relative translational and rotational error over the reference
// pose pairs within 1 m (Kümmerle et al. 2009, slam/relations.h), the loop
// revisits (pairs 10 m or more of travel apart) separately, CPU seconds over
// the log's duration and the child's peak RSS, beside the published figures.
//
// The odometry of both logs is their reference (GMapping-corrected) poses
// perturbed with the importer's documented noise model, seed 7 (as
// `rfsurvey import carmen --perturb-odometry 7`); every run has seed 1.
// Each run is its own child process (this program re-executed with
// --child), so that wait4 gives that run's peak RSS and getrusage its CPU.
//
// Usage: rfs_slam2d_bench [LOG...]      (intel fr079; default both)
//        rfs_slam2d_bench --child LOG VARIANT OUT [key=value...]
//          runs one variant (odometry tinyslam dpslam dpslam-scan-match
//          graph) with option overrides, for exploring; OUT gets "key value"
//          lines.

#include <bit>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "bench/bench_util.h"
#include "slam/dpslam.h"
#include "slam/evaluation.h"
#include "slam/graph_slam.h"
#include "slam/relations.h"
#include "slam/testing/datasets.h"
#include "slam/tinyslam.h"

namespace {

namespace fs = std::filesystem;
using rfs::bench::DataDir;
using rfs::bench::Emit;
using rfs::bench::Fixed;
using rfs::bench::ProcessCpuSeconds;

struct LogInfo {
  std::string name;
  std::string file;
  std::string title;
  // Published mean translational relative errors (m): Kümmerle et al. 2009
  // (GMapping, graph mapping) and Hess et al. 2016 (Cartographer).
  double gmapping_m;
  double graph_mapping_m;
  double cartographer_m;
};

const std::vector<LogInfo>& Logs() {
  static const std::vector<LogInfo> logs = {
      {"intel", "intel-corrected.log.gz", "Intel", 0.070, 0.031, 0.0229},
      {"fr079", "freiburg-079-corrected.log.gz", "FR079", 0.061, 0.056, 0.0452},
  };
  return logs;
}

const LogInfo* FindLog(const std::string& name) {
  for (const LogInfo& l : Logs()) {
    if (l.name == name) return &l;
  }
  return nullptr;
}

using Overrides = std::map<std::string, double>;

double Take(const Overrides& o, const std::string& key, double fallback) {
  const auto it = o.find(key);
  return it == o.end() ? fallback : it->second;
}

// DP-SLAM as the `dpslam` variant runs it on an imported laser log (its
// defaults, slam::LaserLogDpSlamOptions), or with the improved proposal
// (slam::ScanMatchDpSlamOptions: the variant with {"proposal":
// "scan-match", "resampling": "adaptive", "particles": 100, "beam_stride":
// 1, "min_beam_spacing_deg": 1, "min_travel_m": 0.5, "min_turn_rad":
// 0.25}), with overrides.
rfs::slam::DpSlamOptions DpSlamOptionsFor(const std::string& variant,
                                          const Overrides& o) {
  rfs::slam::DpSlamOptions d = rfs::slam::LaserLogDpSlamOptions();
  if (variant == "dpslam-scan-match") {
    d = rfs::slam::ScanMatchDpSlamOptions();
  }
  d.particles = static_cast<int>(Take(o, "particles", d.particles));
  d.samples_per_particle =
      static_cast<int>(Take(o, "samples_per_particle", d.samples_per_particle));
  d.survivor_draws_per_particle =
      std::min(d.survivor_draws_per_particle, d.samples_per_particle);
  d.cell_size_m = Take(o, "cell_size_m", d.cell_size_m);
  d.range_std_m = Take(o, "range_std_m", d.range_std_m);
  d.beam_stride = static_cast<int>(Take(o, "beam_stride", d.beam_stride));
  d.min_beam_spacing_rad =
      Take(o, "min_beam_spacing_rad", d.min_beam_spacing_rad);
  d.max_range_m = Take(o, "max_range_m", d.max_range_m);
  d.min_travel_m = Take(o, "min_travel_m", d.min_travel_m);
  d.min_turn_rad = Take(o, "min_turn_rad", d.min_turn_rad);
  d.culling_log_threshold =
      Take(o, "culling_log_threshold", d.culling_log_threshold);
  if (o.contains("proposal")) {
    d.proposal = o.at("proposal") > 0 ? rfs::slam::DpSlamProposal::kScanMatch
                                      : rfs::slam::DpSlamProposal::kOdometry;
  }
  if (o.contains("resampling")) {
    d.resampling = o.at("resampling") > 0
                       ? rfs::slam::DpSlamResampling::kAdaptive
                       : rfs::slam::DpSlamResampling::kEveryStep;
  }
  d.resample_threshold = Take(o, "resample_threshold", d.resample_threshold);
  d.likelihood_exponent = Take(o, "likelihood_exponent", d.likelihood_exponent);
  d.scan_match.match_beam_stride = static_cast<int>(
      Take(o, "match_beam_stride", d.scan_match.match_beam_stride));
  d.scan_match.kernel_xy_m = Take(o, "kernel_xy_m", d.scan_match.kernel_xy_m);
  d.scan_match.kernel_theta_rad =
      Take(o, "kernel_theta_rad", d.scan_match.kernel_theta_rad);
  d.seed = static_cast<uint64_t>(Take(o, "seed", 1));
  return d;
}

rfs::slam::GraphSlamOptions GraphOptionsFor(const Overrides& o) {
  rfs::slam::GraphSlamOptions g;
  g.local.scans_per_submap =
      static_cast<int>(Take(o, "scans_per_submap", g.local.scans_per_submap));
  g.local.resolution_m = Take(o, "resolution_m", g.local.resolution_m);
  g.local.min_travel_m = Take(o, "min_travel_m", g.local.min_travel_m);
  g.local.min_turn_rad = Take(o, "min_turn_rad", g.local.min_turn_rad);
  g.local.max_range_m = Take(o, "max_range_m", g.local.max_range_m);
  g.local.voxel_m = Take(o, "voxel_m", g.local.voxel_m);
  g.local.translation_weight =
      Take(o, "translation_weight", g.local.translation_weight);
  g.local.rotation_weight = Take(o, "rotation_weight", g.local.rotation_weight);
  g.local.real_time_search = Take(o, "real_time_search", 1) > 0;
  g.local.hit_probability = Take(o, "hit", g.local.hit_probability);
  g.local.miss_probability = Take(o, "miss", g.local.miss_probability);
  g.local.search_linear_window_m =
      Take(o, "search_window_m", g.local.search_linear_window_m);
  g.local.search_angular_window_rad =
      Take(o, "search_window_rad", g.local.search_angular_window_rad);
  g.local.occupied_space_weight =
      Take(o, "occupied_weight", g.local.occupied_space_weight);
  g.local.match_min_points =
      static_cast<int>(Take(o, "match_min_points", g.local.match_min_points));
  g.optimize_every_nodes =
      static_cast<int>(Take(o, "optimize_every", g.optimize_every_nodes));
  g.loop.max_residual_m = Take(o, "loop_max_residual_m", g.loop.max_residual_m);
  g.loop.max_residual_rad =
      Take(o, "loop_max_residual_rad", g.loop.max_residual_rad);
  g.intra_translation_weight = Take(o, "intra_t", g.intra_translation_weight);
  g.intra_rotation_weight = Take(o, "intra_r", g.intra_rotation_weight);
  g.local_translation_weight = Take(o, "local_t", g.local_translation_weight);
  g.local_rotation_weight = Take(o, "local_r", g.local_rotation_weight);
  g.loop.constraint_translation_weight =
      Take(o, "loop_t", g.loop.constraint_translation_weight);
  g.loop.constraint_rotation_weight =
      Take(o, "loop_r", g.loop.constraint_rotation_weight);
  g.loop.huber_scale = Take(o, "huber", g.loop.huber_scale);
  g.odometry_translation_weight =
      Take(o, "odometry_weight", g.odometry_translation_weight);
  g.odometry_rotation_weight =
      Take(o, "odometry_weight", g.odometry_rotation_weight);
  g.loop.min_score = Take(o, "loop_min_score", g.loop.min_score);
  g.loop.linear_window_m = Take(o, "loop_window_m", g.loop.linear_window_m);
  g.loop.angular_window_rad =
      Take(o, "loop_angular_window_rad", g.loop.angular_window_rad);
  g.loop.sampling_ratio = Take(o, "loop_sampling_ratio", g.loop.sampling_ratio);
  g.loop.max_distance_m = Take(o, "loop_max_distance_m", g.loop.max_distance_m);
  g.loop.max_range_m = Take(o, "loop_max_range_m", g.loop.max_range_m);
  g.loop.branch_and_bound_depth =
      static_cast<int>(Take(o, "loop_depth", g.loop.branch_and_bound_depth));
  return g;
}

rfs::slam::TinySlamOptions TinySlamOptionsForSick() {
  // A SICK log spans tens of metres: 5 cm cells over 2048 (102 m), the
  // hole and free rays of tinySLAM's defaults scaled to that cell.
  rfs::slam::TinySlamOptions t;
  t.cell_size_m = 0.05;
  t.hole_width_m = 0.6;
  t.no_return_range_m = 8.0;
  t.max_range_m = 30.0;
  return t;
}

// One run: writes "key value" lines into `out`.
int Child(const std::string& log_name,
          const std::string& variant,
          const fs::path& out,
          const Overrides& overrides) {
  const LogInfo* info = FindLog(log_name);
  if (info == nullptr) {
    std::fprintf(stderr, "unknown log %s\n", log_name.c_str());
    return 2;
  }
  const fs::path work = fs::temp_directory_path() /
                        ("rfs-slam2d-bench-" + std::to_string(getpid()));
  fs::create_directories(work);
  auto log = rfs::slam::testing::LoadCarmenLog(
      DataDir() / "laser2d-carmen-corrected" / info->file, work, uint64_t{7});
  fs::remove_all(work);
  if (!log.ok()) {
    std::fprintf(stderr, "%s\n", log.status().ToString().c_str());
    return 1;
  }
  // For exploring: only the log's first max_scans scans.
  if (const double max_scans = Take(overrides, "max_scans", 0);
      max_scans > 0 && max_scans < static_cast<double>(log->scans.size())) {
    log->scans.resize(static_cast<size_t>(max_scans));
    const rfs::Time end = log->scans.back().t;
    std::erase_if(log->ground_truth,
                  [&](const rfs::GroundTruthPose& p) { return p.t > end; });
  }
  std::ofstream o(out);
  std::vector<rfs::OdometryPose> trajectory;
  const double cpu0 = ProcessCpuSeconds();
  if (variant == "odometry") {
    trajectory = log->odometry_poses;
  } else if (variant == "tinyslam") {
    auto run = rfs::slam::RunTinySlam(log->scans,
                                      log->odometry_poses,
                                      log->base_T_laser,
                                      TinySlamOptionsForSick());
    if (!run.ok()) {
      std::fprintf(stderr, "%s\n", run.status().ToString().c_str());
      return 1;
    }
    std::fprintf(stderr, "%s\n", run->Summary().c_str());
    trajectory = std::move(run->trajectory);
  } else if (variant == "dpslam" || variant == "dpslam-scan-match") {
    const rfs::slam::DpSlamOptions options =
        DpSlamOptionsFor(variant, overrides);
    auto run = rfs::slam::RunDpSlam(
        log->scans, log->odometry_poses, log->base_T_laser, options);
    if (!run.ok()) {
      std::fprintf(stderr, "%s\n", run.status().ToString().c_str());
      return 1;
    }
    std::fprintf(stderr, "%s\n", run->summary.ToString().c_str());
    double quick = 0, survivors = 0, kept = 0, scoring = 0, update = 0,
           prune = 0, resampled = 0;
    int n = 0;
    for (const rfs::slam::DpSlamStep& s : run->steps) {
      if (s.kind != rfs::slam::DpSlamStepKind::kIntegrated) continue;
      ++n;
      quick += s.quick_survivors;
      survivors += s.survivors;
      kept += s.particles;
      scoring += s.scoring_ms;
      update += s.update_ms;
      prune += s.prune_ms;
      resampled += s.resampled ? 1 : 0;
    }
    if (n > 0) {
      std::fprintf(stderr,
                   "per integrated step: %.0f quick survivors, %.0f "
                   "survivors, %.0f particles, scoring %.1f ms, update %.1f "
                   "ms, prune %.1f ms; resampled %.0f of %d steps\n",
                   quick / n,
                   survivors / n,
                   kept / n,
                   scoring / n,
                   update / n,
                   prune / n,
                   resampled,
                   n);
    }
    o << "filter_peak_mb " << run->summary.peak_memory.bytes / 1e6 << "\n";
    o << "integrated " << run->summary.integrated << "\n";
    trajectory = std::move(run->trajectory);
  } else if (variant == "graph") {
    auto run = rfs::slam::RunGraphSlam(log->scans,
                                       log->odometry_poses,
                                       log->base_T_laser,
                                       GraphOptionsFor(overrides));
    if (!run.ok()) {
      std::fprintf(stderr, "%s\n", run.status().ToString().c_str());
      return 1;
    }
    std::fprintf(stderr, "%s\n", run->summary.ToString().c_str());
    o << "nodes " << run->summary.nodes << "\n";
    o << "submaps " << run->summary.submaps << "\n";
    o << "loop_closures " << run->summary.loop_closures << "\n";
    trajectory = std::move(run->trajectory);
  } else {
    std::fprintf(stderr, "unknown variant %s\n", variant.c_str());
    return 2;
  }
  const double cpu = ProcessCpuSeconds() - cpu0;
  const rfs::slam::Trajectory reference =
      rfs::slam::TrajectoryFromGroundTruth(log->ground_truth);
  auto relations = rfs::slam::GenerateRelations(reference);
  if (!relations.ok()) return 1;
  auto errors = rfs::slam::ComputeRelationErrors(
      rfs::slam::TrajectoryFromPoses2d(trajectory), *relations);
  if (!errors.ok()) {
    std::fprintf(stderr, "%s\n", errors.status().ToString().c_str());
    return 1;
  }
  // Neighbours along the path (under 2 m of travel apart): what local
  // matching alone decides, for diagnosis.
  std::vector<rfs::slam::Relation> near;
  for (const rfs::slam::Relation& r : *relations) {
    if (r.reference_path_m < 2.0) near.push_back(r);
  }
  auto near_errors = rfs::slam::ComputeRelationErrors(
      rfs::slam::TrajectoryFromPoses2d(trajectory), near);
  if (near_errors.ok()) {
    std::fprintf(stderr,
                 "neighbours (under 2 m of path): %lld pairs, translation "
                 "mean %.4f m (median %.4f), rotation mean %.3f deg\n",
                 static_cast<long long>(near_errors->used),
                 near_errors->translation_m.mean,
                 near_errors->translation_m.median,
                 near_errors->rotation_rad.mean * 180 / 3.14159265358979);
  }
  std::fprintf(stderr,
               "%s %s: %.1f s CPU; %s\n",
               log_name.c_str(),
               variant.c_str(),
               cpu,
               errors->Summary().c_str());
  const double deg = 180.0 / 3.14159265358979323846;
  o << "cpu_s " << cpu << "\n";
  // FNV-1a over the poses' bits: an identical-seed run of a refactored
  // filter must reproduce it.
  uint64_t digest = 1469598103934665603ull;
  for (const rfs::OdometryPose& p : trajectory) {
    for (const double v :
         {p.odom_T_base.x(), p.odom_T_base.y(), p.odom_T_base.theta()}) {
      const uint64_t bits = std::bit_cast<uint64_t>(v);
      for (int b = 0; b < 64; b += 8) {
        digest = (digest ^ ((bits >> b) & 0xff)) * 1099511628211ull;
      }
    }
  }
  o << "trajectory_digest " << std::hex << digest << std::dec << "\n";
  o << "data_s " << (log->scans.back().t - log->scans.front().t).seconds()
    << "\n";
  o << "relations " << errors->used << "\n";
  o << "t_mean " << errors->translation_m.mean << "\n";
  o << "t_std " << errors->translation_m.std << "\n";
  o << "t_max " << errors->translation_m.max << "\n";
  o << "r_mean " << errors->rotation_rad.mean * deg << "\n";
  o << "r_std " << errors->rotation_rad.std * deg << "\n";
  o << "r_max " << errors->rotation_rad.max * deg << "\n";
  o << "revisits " << errors->revisits << "\n";
  o << "rev_t_mean " << errors->revisit_translation_m.mean << "\n";
  o << "rev_t_max " << errors->revisit_translation_m.max << "\n";
  o << "rev_r_mean " << errors->revisit_rotation_rad.mean * deg << "\n";
  return 0;
}

struct VariantRow {
  std::string variant;
  Overrides overrides;
};

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 5 && std::string(argv[1]) == "--child") {
    Overrides overrides;
    for (int i = 5; i < argc; ++i) {
      const std::string kv = argv[i];
      const size_t eq = kv.find('=');
      if (eq == std::string::npos) return 2;
      overrides[kv.substr(0, eq)] = std::atof(kv.c_str() + eq + 1);
    }
    return Child(argv[2], argv[3], argv[4], overrides);
  }
  std::vector<std::string> logs;
  for (int i = 1; i < argc; ++i) logs.push_back(argv[i]);
  if (logs.empty()) logs = {"intel", "fr079"};
  const fs::path self = fs::canonical("/proc/self/exe");
  const fs::path log_path = fs::temp_directory_path() / "rfs-slam2d-bench.log";
  if (!fs::exists(DataDir() / "laser2d-carmen-corrected")) {
    std::fprintf(stderr, "slam2d_bench: laser2d-carmen-corrected missing\n");
    return 0;
  }
  const std::vector<VariantRow> rows = {
      {"odometry", {}},
      {"tinyslam", {}},
      {"dpslam", {}},
      {"dpslam-scan-match", {}},
      {"graph", {}},
  };
  for (const std::string& name : logs) {
    const LogInfo* info = FindLog(name);
    if (info == nullptr) continue;
    for (const VariantRow& row : rows) {
      std::fprintf(
          stderr, "slam2d_bench: %s %s\n", name.c_str(), row.variant.c_str());
      const fs::path result = fs::temp_directory_path() /
                              ("rfs-slam2d-bench-" + name + "-" + row.variant);
      rfs::bench::ChildRun child;
      const auto results = rfs::bench::RunChildForResults(
          {self.string(), "--child", name, row.variant, result.string()},
          result,
          log_path,
          child);
      if (!results) continue;
      const auto& r = *results;
      const std::string metric = name + "_" + row.variant;
      const double per_s = r.at("cpu_s") / r.at("data_s");
      const double speed = r.at("cpu_s") > 0 ? 1.0 / per_s : 0;
      // Targets (the issue): graph at or below Cartographer's mean, DP-SLAM
      // with the scan-match proposal at or below GMapping's, no pair off by
      // 0.5 m, and the speeds below.
      std::string target;
      int ok = -1;
      if (row.variant == "graph") {
        target = "<= " + Fixed(info->cartographer_m, 4);
        ok = r.at("t_mean") <= info->cartographer_m && r.at("t_max") <= 0.5;
      } else if (row.variant == "dpslam-scan-match") {
        target = "<= " + Fixed(info->gmapping_m, 3);
        ok = r.at("t_mean") <= info->gmapping_m && r.at("t_max") <= 0.5;
      }
      Emit({"slam2d",
            metric + "_rel_t_mean",
            r.at("t_mean"),
            "m",
            target,
            ok,
            "std " + Fixed(r.at("t_std"), 4) + ", max " +
                Fixed(r.at("t_max"), 3) + " over " +
                Fixed(r.at("relations"), 0) + " pairs; GMapping " +
                Fixed(info->gmapping_m, 3) + ", graph mapping " +
                Fixed(info->graph_mapping_m, 3) + ", Cartographer " +
                Fixed(info->cartographer_m, 4)});
      Emit({"slam2d",
            metric + "_rel_r_mean",
            r.at("r_mean"),
            "deg",
            "",
            -1,
            "std " + Fixed(r.at("r_std"), 3) + ", max " +
                Fixed(r.at("r_max"), 2)});
      Emit({"slam2d",
            metric + "_revisit_t_mean",
            r.at("rev_t_mean"),
            "m",
            "",
            -1,
            "max " + Fixed(r.at("rev_t_max"), 3) + " over " +
                Fixed(r.at("revisits"), 0) + " loop-revisit pairs; rotation " +
                Fixed(r.at("rev_r_mean"), 3) + " deg"});
      if (row.variant == "odometry") continue;  // Nothing is computed.
      std::string speed_target;
      int speed_ok = -1;
      if (row.variant == "graph" || row.variant == "dpslam") {
        speed_target = ">= 10";
        speed_ok = speed >= 10;
      } else if (row.variant == "dpslam-scan-match") {
        speed_target = ">= 5";
        speed_ok = speed >= 5;
      }
      Emit({"slam2d",
            metric + "_x_real_time",
            speed,
            "x",
            speed_target,
            speed_ok,
            "cpu " + Fixed(r.at("cpu_s"), 1) + " s for " +
                Fixed(r.at("data_s"), 0) + " s of data"});
      Emit({"slam2d",
            metric + "_peak_rss",
            child.peak_rss_mb,
            "MB",
            "",
            -1,
            "the child process, log loaded included"});
    }
  }
  return 0;
}
