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

#include <algorithm>
#include <bit>
#include <cmath>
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
#include "slam/wheel_odometry.h"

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
  g.loop.min_search_spacing_m =
      Take(o, "loop_spacing_m", g.loop.min_search_spacing_m);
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

// A scan's returns in the base frame.
std::vector<Eigen::Vector2d> ScanPoints(const rfs::Scan2d& scan,
                                        const rfs::Rigid2d& base_T_laser) {
  std::vector<Eigen::Vector2d> out;
  for (size_t i = 0; i < scan.ranges_m.size(); ++i) {
    const double r = scan.ranges_m[i];
    if (!(r > 0.05) || (scan.max_range_m > 0 && r >= scan.max_range_m)) {
      continue;
    }
    const double a = scan.angle_min_rad + i * scan.angle_increment_rad;
    out.push_back(base_T_laser *
                  Eigen::Vector2d(r * std::cos(a), r * std::sin(a)));
  }
  return out;
}

// Point-to-line ICP (Censi, ICRA 2008) of `moving` onto `fixed` from
// a_T_b: each moving point against the line through its two nearest fixed
// points, the worst 20 % and pairs over 0.2 m left out, Gauss-Newton.
rfs::Rigid2d PointToLineIcp(const std::vector<Eigen::Vector2d>& fixed,
                            const std::vector<Eigen::Vector2d>& moving,
                            rfs::Rigid2d a_T_b) {
  for (int iteration = 0; iteration < 30; ++iteration) {
    struct Pair {
      Eigen::Vector2d p, q, n;
      double r;
    };
    std::vector<Pair> pairs;
    for (const Eigen::Vector2d& m : moving) {
      const Eigen::Vector2d p = a_T_b * m;
      int best = -1, second = -1;
      double d1 = 1e18, d2 = 1e18;
      for (size_t k = 0; k < fixed.size(); ++k) {
        const double d = (fixed[k] - p).squaredNorm();
        if (d < d1) {
          d2 = d1, second = best, d1 = d, best = static_cast<int>(k);
        } else if (d < d2) {
          d2 = d, second = static_cast<int>(k);
        }
      }
      if (second < 0 || d2 > 0.04) continue;
      const Eigen::Vector2d dir = fixed[second] - fixed[best];
      if (dir.norm() < 1e-6) continue;
      const Eigen::Vector2d n = Eigen::Vector2d(-dir.y(), dir.x()).normalized();
      pairs.push_back({m, fixed[best], n, n.dot(p - fixed[best])});
    }
    if (pairs.size() < 20) return a_T_b;
    std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) {
      return std::abs(a.r) < std::abs(b.r);
    });
    pairs.resize(pairs.size() * 8 / 10);
    Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    const double c = std::cos(a_T_b.theta()), s = std::sin(a_T_b.theta());
    for (const Pair& pr : pairs) {
      const Eigen::Vector2d dp(-s * pr.p.x() - c * pr.p.y(),
                               c * pr.p.x() - s * pr.p.y());
      const Eigen::Vector3d j(pr.n.x(), pr.n.y(), pr.n.dot(dp));
      h += j * j.transpose();
      g += j * pr.r;
    }
    const Eigen::Vector3d step = -h.ldlt().solve(g);
    a_T_b = rfs::Rigid2d(
        a_T_b.x() + step.x(), a_T_b.y() + step.y(), a_T_b.theta() + step.z());
    if (step.head<2>().norm() < 1e-5 && std::abs(step.z()) < 1e-6) break;
  }
  return a_T_b;
}

// For diagnosis: how far the steps between consecutive scans of the
// reference, of point-to-line ICP started from the reference, and of the
// run are from one another (mean translation and rotation of the
// difference).
void CompareSteps(const rfs::slam::testing::LaserLog& log,
                  const std::vector<rfs::OdometryPose>& trajectory) {
  std::vector<rfs::OdometryPose> reference;
  for (const rfs::GroundTruthPose& p : log.ground_truth) {
    reference.push_back({p.t, p.reference_T_body.ToRigid2()});
  }
  double sums[3][2] = {};
  int n = 0;
  for (size_t i = 1; i < log.scans.size(); ++i) {
    const auto a = rfs::slam::InterpolatePose(reference, log.scans[i - 1].t);
    const auto b = rfs::slam::InterpolatePose(reference, log.scans[i].t);
    const auto ra = rfs::slam::InterpolatePose(trajectory, log.scans[i - 1].t);
    const auto rb = rfs::slam::InterpolatePose(trajectory, log.scans[i].t);
    if (!a || !b || !ra || !rb) continue;
    const rfs::Rigid2d ref = a->inverse() * *b;
    const rfs::Rigid2d icp =
        PointToLineIcp(ScanPoints(log.scans[i - 1], log.base_T_laser),
                       ScanPoints(log.scans[i], log.base_T_laser),
                       ref);
    const rfs::Rigid2d run = ra->inverse() * *rb;
    const rfs::Rigid2d d[3] = {
        icp.inverse() * ref, run.inverse() * ref, run.inverse() * icp};
    for (int k = 0; k < 3; ++k) {
      sums[k][0] += d[k].translation().norm();
      sums[k][1] += std::abs(d[k].theta()) * 180 / 3.14159265358979;
    }
    ++n;
  }
  if (n == 0) return;
  const char* names[3] = {"icp-reference", "run-reference", "run-icp"};
  for (int k = 0; k < 3; ++k) {
    std::fprintf(stderr,
                 "consecutive steps %s: %d, mean %.4f m, %.3f deg\n",
                 names[k],
                 n,
                 sums[k][0] / n,
                 sums[k][1] / n);
  }
}

// For diagnosis: how far point-to-line ICP, started from the reference's
// relative pose of each relation (scan to scan), moves it: how much the
// reference itself disagrees with the scans' alignment, by travel bin.
void CheckReferenceByIcp(const rfs::slam::testing::LaserLog& log,
                         const std::vector<rfs::slam::Relation>& relations) {
  std::map<int64_t, size_t> scan_at;
  for (size_t i = 0; i < log.scans.size(); ++i) {
    scan_at[log.scans[i].t.ns()] = i;
  }
  const double edges[] = {0, 0.3, 0.6, 1.0, 2.0, 5.0, 10.0, 1e9};
  double sum[8] = {}, rot[8] = {};
  int count[8] = {};
  std::vector<double> all;
  // Every pair of a small log, an even sample of at most 20,000 of a large.
  const size_t stride = relations.size() / 20000 + 1;
  for (size_t k = 0; k < relations.size(); k += stride) {
    const rfs::slam::Relation& r = relations[k];
    const auto a = scan_at.find(r.t1.ns());
    const auto b = scan_at.find(r.t2.ns());
    if (a == scan_at.end() || b == scan_at.end()) continue;
    const rfs::Rigid2d ref = r.first_T_second.ToRigid2();
    const rfs::Rigid2d icp =
        PointToLineIcp(ScanPoints(log.scans[a->second], log.base_T_laser),
                       ScanPoints(log.scans[b->second], log.base_T_laser),
                       ref);
    const rfs::Rigid2d d = icp.inverse() * ref;
    size_t bin = 0;
    while (bin + 2 < std::size(edges) && r.reference_path_m >= edges[bin + 1]) {
      ++bin;
    }
    sum[bin] += d.translation().norm();
    rot[bin] += std::abs(d.theta()) * 180 / 3.14159265358979;
    ++count[bin];
    all.push_back(d.translation().norm());
  }
  for (size_t b = 0; b + 1 < std::size(edges); ++b) {
    if (count[b] == 0) continue;
    std::fprintf(stderr,
                 "icp-reference, pairs %.1f-%.1f m of path: %d, mean %.4f m, "
                 "%.3f deg\n",
                 edges[b],
                 edges[b + 1],
                 count[b],
                 sum[b] / count[b],
                 rot[b] / count[b]);
  }
  if (all.empty()) return;
  std::sort(all.begin(), all.end());
  double total = 0;
  for (double v : all) total += v;
  std::fprintf(stderr,
               "icp-reference, all %zu pairs: mean %.4f m, median %.4f m\n",
               all.size(),
               total / all.size(),
               all[all.size() / 2]);
}

// The errors of the pairs by how far the reference travelled between them:
// the first bins are what local matching alone decides, the last the loop
// revisits, for diagnosis.
void PrintErrorsByTravel(const std::vector<rfs::OdometryPose>& trajectory,
                         const std::vector<rfs::slam::Relation>& relations) {
  const double edges[] = {0, 0.3, 0.6, 1.0, 2.0, 5.0, 10.0, 1e9};
  for (size_t b = 0; b + 1 < std::size(edges); ++b) {
    std::vector<rfs::slam::Relation> bin;
    for (const rfs::slam::Relation& r : relations) {
      if (r.reference_path_m >= edges[b] && r.reference_path_m < edges[b + 1]) {
        bin.push_back(r);
      }
    }
    auto e = rfs::slam::ComputeRelationErrors(
        rfs::slam::TrajectoryFromPoses2d(trajectory), bin);
    if (!e.ok() || e->used == 0) continue;
    std::fprintf(stderr,
                 "pairs %.1f-%.1f m of path: %lld, translation mean %.4f m "
                 "(median %.4f), rotation mean %.3f deg\n",
                 edges[b],
                 edges[b + 1],
                 static_cast<long long>(e->used),
                 e->translation_m.mean,
                 e->translation_m.median,
                 e->rotation_rad.mean * 180 / 3.14159265358979);
  }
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
  // For diagnosis: the reference poses as the motion input (what the
  // matching makes of perfect odometry).
  if (Take(overrides, "odometry_reference", 0) > 0) {
    log->odometry_poses.clear();
    for (const rfs::GroundTruthPose& p : log->ground_truth) {
      log->odometry_poses.push_back({p.t, p.reference_T_body.ToRigid2()});
    }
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
  PrintErrorsByTravel(trajectory, *relations);
  if (Take(overrides, "compare_steps", 0) > 0) CompareSteps(*log, trajectory);
  if (Take(overrides, "check_reference", 0) > 0) {
    CheckReferenceByIcp(*log, *relations);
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
