// DP-SLAM on the real laser logs, for 100, 300 and 1000
// particles: accuracy, seconds of processing per second of data (one core)
// and peak RSS. Each run is its own child process (this program re-executed
// with --child), so that wait4 measures the peak RSS of that run alone; the
// child also resets its high-water mark after loading the log
// (/proc/self/clear_refs) and reports the filter's own peak.
//  - loop5 (DP-SLAM's sample log, ATRV Jr motion model, the release's map and
//    laser model): the loop-closure deviation (the last scan relocalised in
//    the map of the first 46 scans, slam/testing/map_checks.h).
//  - Intel (CARMEN, GMapping-corrected reference, odometry perturbed with
//    the importer's noise model, seed 7; 5 cm cells, 5 cm range std):
//    Kümmerle-style relative error over every pose pair within 1 m of each
//    other in the reference, and the 1 m RPE.
// Target: Intel at 300 particles at least 10x faster than real time (at most
// 0.1 s of processing per second of data).
//
// Usage: rfs_dpslam_bench [PARTICLES...]   (default 100 300 1000; data from
// $RFS_DATA_DIR or the configured RFS_DATA_DIR)
#include <malloc.h>

#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "bench/bench_util.h"
#include "core/angle.h"
#include "slam/dpslam.h"
#include "slam/evaluation.h"
#include "slam/relations.h"
#include "slam/testing/datasets.h"
#include "slam/testing/map_checks.h"

namespace {

namespace fs = std::filesystem;
using rfs::bench::DataDir;
using rfs::bench::Emit;
using rfs::bench::Fixed;
using rfs::bench::ProcessCpuSeconds;

// VmHWM / VmRSS of this process, MB.
double ProcStatusMb(const char* key) {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(key, 0) == 0) {
      return std::atof(line.c_str() + std::string(key).size()) / 1024.0;
    }
  }
  return 0;
}

void ResetPeakRss() {
  std::ofstream clear("/proc/self/clear_refs");
  clear << "5";
}

// The child: one run, results as "key value" lines into `out`.
int Child(const std::string& dataset, int particles, const fs::path& out) {
  const fs::path work = fs::temp_directory_path() /
                        ("rfs-dpslam-bench-" + std::to_string(getpid()));
  fs::create_directories(work);
  rfs::slam::DpSlamOptions options;
  options.particles = particles;
  rfs::StatusOr<rfs::slam::testing::LaserLog> log =
      rfs::InternalError("unknown dataset " + dataset);
  rfs::Rigid2d base_T_laser;
  if (dataset == "loop5") {
    log = rfs::slam::testing::LoadDpSlamLog(
        DataDir() / "laser2d-dpslam-loop5" / "loop5.log.gz", work);
    options.motion = rfs::slam::AtrvJrMotion();
    base_T_laser = rfs::Rigid2d(rfs::slam::kAtrvJrLaserAheadM, 0, 0);
  } else if (dataset == "intel") {
    log = rfs::slam::testing::LoadCarmenLog(
        DataDir() / "laser2d-carmen-corrected" / "intel-corrected.log.gz",
        work,
        7);
    options.cell_size_m = 0.05;
    options.range_std_m = 0.05;
    if (log.ok()) base_T_laser = log->base_T_laser;
  }
  fs::remove_all(work);
  if (!log.ok()) {
    std::fprintf(stderr, "%s\n", log.status().ToString().c_str());
    return 1;
  }
  const double rss_loaded = ProcStatusMb("VmRSS:");
  ResetPeakRss();
  const double cpu0 = ProcessCpuSeconds();
  auto run = rfs::slam::RunDpSlam(
      log->scans, log->odometry_poses, base_T_laser, options);
  const double cpu = ProcessCpuSeconds() - cpu0;
  const double rss_peak = ProcStatusMb("VmHWM:");
  if (!run.ok()) {
    std::fprintf(stderr, "%s\n", run.status().ToString().c_str());
    return 1;
  }
  std::fprintf(stderr, "%s\n", run->summary.ToString().c_str());
  std::ofstream o(out);
  o << "cpu_s " << cpu << "\n";
  o << "data_s " << run->summary.data_s << "\n";
  o << "rss_loaded_mb " << rss_loaded << "\n";
  o << "rss_run_peak_mb " << rss_peak << "\n";
  o << "filter_peak_mb " << run->summary.peak_memory.bytes / 1e6 << "\n";
  o << "peak_nodes " << run->summary.peak_memory.ancestry_nodes << "\n";
  o << "peak_entries " << run->summary.peak_memory.map_entries << "\n";
  o << "ms_per_scan " << cpu * 1000.0 / run->summary.scans << "\n";
  o << "mean_neff " << run->summary.mean_effective_particles << "\n";
  std::vector<rfs::Rigid2d> poses;
  for (const auto& p : run->trajectory) poses.push_back(p.odom_T_base);
  if (dataset == "loop5") {
    const auto loop = rfs::slam::testing::MeasureLoopDeviation(
        log->scans,
        poses,
        base_T_laser,
        0,
        45,
        static_cast<int>(poses.size()) - 1);
    o << "loop_m " << loop.translation_m << "\n";
    o << "loop_deg " << loop.rotation_deg << "\n";
  } else {
    const rfs::slam::Trajectory reference =
        rfs::slam::TrajectoryFromGroundTruth(log->ground_truth);
    rfs::slam::RelationGeneratorOptions ro;
    ro.max_distance_m = 1.0;
    auto relations = rfs::slam::GenerateRelations(reference, ro);
    auto errors = rfs::slam::ComputeRelationErrors(
        rfs::slam::TrajectoryFromPoses2d(run->trajectory), *relations);
    auto odometry = rfs::slam::ComputeRelationErrors(
        rfs::slam::TrajectoryFromPoses2d(log->odometry_poses), *relations);
    rfs::slam::RpeOptions rpe;
    rpe.delta = 1.0;
    rpe.unit = rfs::slam::DeltaUnit::kMeters;
    auto rpe_run = rfs::slam::ComputeRpe(
        rfs::slam::TrajectoryFromPoses2d(run->trajectory), reference, rpe);
    if (!errors.ok() || !odometry.ok() || !rpe_run.ok()) return 1;
    o << "relation_m " << errors->translation_m.mean << "\n";
    o << "relation_odometry_m " << odometry->translation_m.mean << "\n";
    o << "rpe1m_m " << rpe_run->translation_m.mean << "\n";
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 5 && std::string(argv[1]) == "--child") {
    return Child(argv[2], std::atoi(argv[3]), argv[4]);
  }
  std::vector<int> counts;
  for (int i = 1; i < argc; ++i) counts.push_back(std::atoi(argv[i]));
  if (counts.empty()) counts = {100, 300, 1000};
  const fs::path self = fs::canonical("/proc/self/exe");
  const fs::path log_path = fs::temp_directory_path() / "rfs-dpslam-bench.log";
  for (const std::string dataset : {"loop5", "intel"}) {
    const fs::path needed = dataset == "loop5"
                                ? DataDir() / "laser2d-dpslam-loop5"
                                : DataDir() / "laser2d-carmen-corrected";
    if (!fs::exists(needed)) {
      std::fprintf(
          stderr, "dpslam_bench: %s missing, skipped\n", needed.c_str());
      continue;
    }
    std::map<int, double> rss;
    for (int particles : counts) {
      std::fprintf(stderr,
                   "dpslam_bench: %s with %d particles\n",
                   dataset.c_str(),
                   particles);
      const fs::path result =
          fs::temp_directory_path() /
          ("rfs-dpslam-bench-" + dataset + "-" + std::to_string(particles));
      rfs::bench::ChildRun child;
      const auto results =
          rfs::bench::RunChildForResults({self.string(),
                                          "--child",
                                          dataset,
                                          std::to_string(particles),
                                          result.string()},
                                         result,
                                         log_path,
                                         child);
      if (!results) continue;
      const auto& r = *results;
      const std::string name = dataset + "_p" + std::to_string(particles);
      const double per_s = r.at("cpu_s") / r.at("data_s");
      const bool target = dataset == "intel" && particles == 300;
      Emit({"dpslam",
            name + "_s_per_s_of_data",
            per_s,
            "s/s",
            target ? "<= 0.1" : "",
            target ? (per_s <= 0.1 ? 1 : 0) : -1,
            "cpu " + Fixed(r.at("cpu_s"), 1) + " s for " +
                Fixed(r.at("data_s"), 0) + " s of data, " +
                Fixed(r.at("ms_per_scan"), 1) + " ms per scan, wall " +
                Fixed(child.seconds, 1) + " s"});
      Emit({"dpslam",
            name + "_peak_rss",
            child.peak_rss_mb,
            "MB",
            "",
            -1,
            "run alone " + Fixed(r.at("rss_run_peak_mb"), 1) +
                " MB (log loaded: " + Fixed(r.at("rss_loaded_mb"), 1) +
                " MB), filter structures " + Fixed(r.at("filter_peak_mb"), 1) +
                " MB, " + Fixed(r.at("peak_nodes"), 0) + " nodes, " +
                Fixed(r.at("peak_entries"), 0) + " entries"});
      rss[particles] = child.peak_rss_mb;
      if (dataset == "loop5") {
        Emit({"dpslam",
              name + "_loop_deviation",
              r.at("loop_m"),
              "m",
              "< 0.3",
              r.at("loop_m") < 0.3 && r.at("loop_deg") < 3 ? 1 : 0,
              Fixed(r.at("loop_deg"), 2) + " deg"});
      } else {
        Emit({"dpslam",
              name + "_relation_error",
              r.at("relation_m"),
              "m",
              "< 0.05",
              r.at("relation_m") < 0.05 ? 1 : 0,
              "odometry " + Fixed(r.at("relation_odometry_m"), 3) +
                  " m; RPE 1 m mean " + Fixed(r.at("rpe1m_m"), 4) + " m"});
      }
    }
    if (rss.size() >= 2) {
      const double growth = rss.rbegin()->second / rss.begin()->second;
      const double count_growth =
          static_cast<double>(rss.rbegin()->first) / rss.begin()->first;
      Emit({"dpslam",
            dataset + "_rss_growth",
            growth,
            "x",
            "far below " + Fixed(count_growth, 0) + "x",
            growth < 0.5 * count_growth ? 1 : 0,
            "peak RSS " + Fixed(rss.rbegin()->second, 0) + " MB at " +
                std::to_string(rss.rbegin()->first) + " particles vs " +
                Fixed(rss.begin()->second, 0) + " MB at " +
                std::to_string(rss.begin()->first)});
    }
  }
  return 0;
}
