// RGB-D odometry on the two real sequences, TUM fr1_xyz (32
// associated frames) and 7-Scenes redkitchen (120 frames):
//  - ATE RMSE (SE(3) alignment) and RPE per frame of slam::TrackRgbd with
//    SIFT (the default, no doubled octave), ORB and SIFT with Lowe's doubled
//    first octave ("sift-x2"), single-threaded and with two threads
//    preparing frames;
//  - per-frame medians of its stages: feature extraction (detection and
//    descriptors), matching + RANSAC, ICP; wall ms per frame; peak RSS;
//  - beside them, on the same frame pairs, Open3D's RGB-D odometry
//    (bench/open3d_rgbd_odometry.py through Debian's python3-open3d, colour
//    and hybrid terms, consecutive frames chained) with its ATE, RPE and ms
//    per frame.
// TUM poses are evaluated at their depth images' times (AtTumDepthTimes),
// Open3D's too. Open3D's rows are skipped with a note when /usr/bin/python3
// cannot import open3d.
//
// Usage: rfs_rgbd_bench   (data from $RFS_DATA_DIR or the configured
// RFS_DATA_DIR)
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "bench/bench_util.h"
#include "core/time.h"
#include "slam/evaluation.h"
#include "slam/rgbd_tracking.h"
#include "slam/testing/datasets.h"

namespace {

namespace fs = std::filesystem;
using rfs::bench::DataDir;
using rfs::bench::Emit;
using rfs::bench::Median;
using rfs::slam::Trajectory;

fs::path SourceDir() { return RFS_SOURCE_DIR; }

struct Accuracy {
  double ate_m = -1;
  double rpe_m = -1;
};

Accuracy Evaluate(const Trajectory& estimate, const Trajectory& truth) {
  Accuracy a;
  auto ate = rfs::slam::ComputeAte(estimate, truth);
  if (ate.ok()) a.ate_m = ate->translation_m.rmse;
  rfs::slam::RpeOptions o;
  o.delta = 1;
  o.unit = rfs::slam::DeltaUnit::kFrames;
  auto rpe = rfs::slam::ComputeRpe(estimate, truth, o);
  if (rpe.ok()) a.rpe_m = rpe->translation_m.rmse;
  return a;
}

double PeakRssMb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;
}

struct Sequence {
  std::string name;  // "tum", "7scenes".
  fs::path dir;
  rfs::slam::testing::RgbdSequence seq;
  double ate_target_m = 0;
  double rpe_target_m = 0;
  // The bundle's frame times -> the times the estimate is evaluated at.
  std::function<rfs::StatusOr<Trajectory>(const Trajectory&)> restamp;
};

struct Open3dResult {
  Accuracy accuracy;
  double ms_per_frame = 0;
};

// Writes the sequence's images and the frame list, runs the script, reads
// its trajectories back: term -> result. Empty when Open3D is unavailable.
std::map<std::string, Open3dResult> RunOpen3d(const Sequence& s,
                                              const fs::path& work) {
  std::map<std::string, Open3dResult> out;
  if (std::system("/usr/bin/python3 -c 'import open3d' >/dev/null 2>&1") != 0) {
    std::fprintf(stderr, "open3d: /usr/bin/python3 cannot import open3d\n");
    return out;
  }
  fs::create_directories(work);
  const auto& cam = s.seq.calibration.rgb;
  std::ofstream list(work / "frames.txt");
  list << cam.fx << " " << cam.fy << " " << cam.cx << " " << cam.cy << " "
       << 1.0 / s.seq.depth_scale_m_per_unit << " 4.0\n";
  for (size_t i = 0; i < s.seq.frames.size(); ++i) {
    const auto& f = s.seq.frames[i];
    const std::string ext = f.rgb_ref.substr(f.rgb_ref.find_last_of('.') + 1);
    const fs::path rgb = work / ("rgb" + std::to_string(i) + "." + ext);
    const fs::path depth = work / ("depth" + std::to_string(i) + ".png");
    std::ofstream(rgb, std::ios::binary) << s.seq.blobs.at(f.rgb_ref);
    std::ofstream(depth, std::ios::binary) << s.seq.blobs.at(f.depth_ref);
    list << rfs::FormatSeconds(f.t) << " " << rgb.string() << " "
         << depth.string() << "\n";
  }
  list.close();
  const fs::path log = work / "open3d.log";
  const fs::path json = work / "open3d.json";
  const std::string cmd =
      "/usr/bin/python3 " +
      (SourceDir() / "bench/open3d_rgbd_odometry.py").string() + " " +
      (work / "frames.txt").string() + " " + (work / "o3d").string() + " > " +
      json.string() + " 2>> " + log.string();
  if (std::system(cmd.c_str()) != 0) {
    std::fprintf(stderr, "open3d: the script failed (%s)\n", log.c_str());
    return out;
  }
  std::ifstream rows(json);
  std::string line;
  const Trajectory truth = s.seq.GroundTruthTrajectory();
  while (std::getline(rows, line)) {
    // {"term": "color", "frames": N, "failed": F, "ms_per_frame": X}
    const auto term_at = line.find("\"term\": \"");
    const auto ms_at = line.find("\"ms_per_frame\": ");
    if (term_at == std::string::npos || ms_at == std::string::npos) continue;
    const std::string term =
        line.substr(term_at + 9, line.find('"', term_at + 9) - term_at - 9);
    Open3dResult r;
    r.ms_per_frame = std::atof(line.c_str() + ms_at + 16);
    std::ifstream in(work / ("o3d-" + term + ".txt"));
    const std::string text(std::istreambuf_iterator<char>(in), {});
    auto traj = rfs::slam::ParseTumTrajectory(text, term);
    if (traj.ok()) {
      auto stamped = s.restamp(*traj);
      if (stamped.ok()) r.accuracy = Evaluate(*stamped, truth);
    }
    out[term] = r;
  }
  return out;
}

std::string Mm(double m) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f mm", m * 1000);
  return buf;
}

void Bench(const Sequence& s) {
  const fs::path work =
      fs::temp_directory_path() / ("rfs-rgbd-bench-" + s.name);
  const auto open3d = RunOpen3d(s, work);
  std::string peer_ate, peer_rpe, peer_ms;
  double best_ate = 1e9, best_rpe = 1e9;
  for (const auto& [term, r] : open3d) {
    peer_ate += (peer_ate.empty() ? "open3d " : ", ") + term + " " +
                Mm(r.accuracy.ate_m);
    peer_rpe += (peer_rpe.empty() ? "open3d " : ", ") + term + " " +
                Mm(r.accuracy.rpe_m);
    char ms[64];
    std::snprintf(ms, sizeof ms, "%.0f ms", r.ms_per_frame);
    peer_ms += (peer_ms.empty() ? "open3d " : ", ") + term + " " + ms;
    if (r.accuracy.ate_m >= 0) best_ate = std::min(best_ate, r.accuracy.ate_m);
    if (r.accuracy.rpe_m >= 0) best_rpe = std::min(best_rpe, r.accuracy.rpe_m);
  }
  std::error_code ec;
  fs::remove_all(work, ec);

  const Trajectory truth = s.seq.GroundTruthTrajectory();
  // "sift-x2" is SIFT with Lowe's doubled first octave (off by default):
  // the reference for what the default gives up, without a target.
  struct Config {
    std::string feat;
    rfs::slam::FeatureType type;
    bool double_image;
  };
  const std::vector<Config> configs = {
      {"sift", rfs::slam::FeatureType::kSift, false},
      {"orb", rfs::slam::FeatureType::kOrb, false},
      {"sift-x2", rfs::slam::FeatureType::kSift, true},
  };
  for (const Config& config : configs) {
    const std::string& feat = config.feat;
    const rfs::slam::FeatureType type = config.type;
    const bool reference = config.double_image;
    for (int threads : {1, 2}) {
      rfs::slam::RgbdTrackingOptions o;
      o.features.type = type;
      o.features.sift_double_image = config.double_image;
      o.threads = threads;
      const auto start = std::chrono::steady_clock::now();
      auto r = rfs::slam::TrackRgbd(
          s.seq.frames.size(),
          s.seq.calibration,
          [&](size_t i) { return s.seq.Load(i); },
          {},
          o);
      const double wall_s = rfs::bench::SecondsSince(start);
      if (!r.ok()) {
        std::fprintf(stderr,
                     "%s %s: %s\n",
                     s.name.c_str(),
                     feat.c_str(),
                     r.status().ToString().c_str());
        continue;
      }
      std::fprintf(stderr,
                   "%s %s %d threads: %s\n",
                   s.name.c_str(),
                   feat.c_str(),
                   threads,
                   r->Summary().c_str());
      const std::string prefix =
          s.name + " " + feat + " " + std::to_string(threads) + "t ";
      const double ms_per_frame =
          1000 * wall_s / static_cast<double>(s.seq.frames.size());
      const double target_ms =
          type == rfs::slam::FeatureType::kSift ? 40.0 : 15.0;
      // The ms/frame targets are for both cores; at one thread there is
      // none.
      Emit(
          {"rgbd",
           prefix + "ms_per_frame",
           ms_per_frame,
           "ms",
           threads == 2 && !reference
               ? "< " + std::to_string(static_cast<int>(target_ms))
               : "",
           threads == 2 && !reference ? (ms_per_frame < target_ms ? 1 : 0) : -1,
           threads == 2 && feat == "sift" ? peer_ms : ""});
      if (threads != 1) continue;
      // Accuracy does not depend on the threads (the tracker is
      // deterministic); the stages are timed without a second thread
      // competing.
      auto stamped = s.restamp(r->trajectory);
      const Accuracy a = stamped.ok() ? Evaluate(*stamped, truth) : Accuracy{};
      const bool sift = feat == "sift";
      Emit({"rgbd",
            prefix + "ate_rmse",
            a.ate_m * 1000,
            "mm",
            "< " + Mm(std::min(s.ate_target_m, best_ate)),
            a.ate_m >= 0 && a.ate_m < s.ate_target_m && a.ate_m <= best_ate ? 1
                                                                            : 0,
            sift ? peer_ate : ""});
      Emit({"rgbd",
            prefix + "rpe_per_frame",
            a.rpe_m * 1000,
            "mm",
            "< " + Mm(std::min(s.rpe_target_m, best_rpe)),
            a.rpe_m >= 0 && a.rpe_m < s.rpe_target_m && a.rpe_m <= best_rpe ? 1
                                                                            : 0,
            sift ? peer_rpe : ""});
      std::vector<double> features, matching, icp;
      for (const auto& step : r->steps) {
        features.push_back(step.features_ms);
        if (!step.estimate) continue;
        matching.push_back(step.estimate->match_ms + step.estimate->ransac_ms);
        icp.push_back(step.estimate->icp_ms);
      }
      Emit(
          {"rgbd", prefix + "features_ms", Median(features), "ms", "", -1, ""});
      Emit({"rgbd",
            prefix + "match_ransac_ms",
            Median(matching),
            "ms",
            "",
            -1,
            ""});
      Emit({"rgbd", prefix + "icp_ms", Median(icp), "ms", "", -1, ""});
      Emit({"rgbd",
            prefix + "failed_steps",
            static_cast<double>(r->failed_steps),
            "steps",
            "0",
            r->failed_steps == 0 ? 1 : 0,
            ""});
    }
  }
}

}  // namespace

int main() {
  const fs::path data = DataDir();
  const fs::path tmp = fs::temp_directory_path() / "rfs-rgbd-bench";
  fs::create_directories(tmp);
  std::vector<Sequence> sequences;
  {
    Sequence s;
    s.name = "tum";
    s.dir = data / "tum-fr1-xyz";
    auto seq = rfs::slam::testing::LoadTumSequence(s.dir, tmp);
    if (!seq.ok()) {
      std::fprintf(stderr, "tum: %s\n", seq.status().ToString().c_str());
    } else {
      s.seq = std::move(*seq);
      s.ate_target_m = 0.010;
      s.rpe_target_m = 0.005;
      const fs::path dir = s.dir;
      s.restamp = [dir](const Trajectory& t) {
        return rfs::slam::testing::AtTumDepthTimes(t, dir);
      };
      sequences.push_back(std::move(s));
    }
  }
  {
    Sequence s;
    s.name = "7scenes";
    s.dir = data / "rgbd-7scenes-redkitchen";
    auto seq = rfs::slam::testing::LoadSevenScenesSequence(s.dir, tmp);
    if (!seq.ok()) {
      std::fprintf(stderr, "7scenes: %s\n", seq.status().ToString().c_str());
    } else {
      s.seq = std::move(*seq);
      s.ate_target_m = 0.020;
      s.rpe_target_m = 0.0035;
      s.restamp = [](const Trajectory& t) -> rfs::StatusOr<Trajectory> {
        return t;
      };
      sequences.push_back(std::move(s));
    }
  }
  std::error_code ec;
  fs::remove_all(tmp, ec);
  for (const Sequence& s : sequences) Bench(s);
  Emit({"rgbd", "peak_rss", PeakRssMb(), "MB", "", -1, ""});
  return 0;
}
