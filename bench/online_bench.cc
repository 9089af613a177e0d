// Online stage timing: milliseconds per step of the two bearing
// correctors the paper runs on the robot at about 10 Hz (a 1.66 GHz Atom):
//  - visual rotation on real 640x480 TUM fr1_xyz frames, streaming (each new
//    frame: grey, pyramid, tracking, corners for the next) and pair mode;
//  - tinySLAM on one scan of the Mines exp1 log (682 beams, 70 masked each
//    side: build, Monte-Carlo search, map update);
//  - the combined online stage (odometry+bearing, slam/online_stage.h) per
//    frame of a simulated office survey (the first 60 s, 640x480 at 5 Hz,
//    read back from its bundle): loading and decoding both images, the
//    horizon scan, visual rotation or tinySLAM, the map update.
// Single-threaded (OpenCV's pool set to 1 thread), medians over repeats.
// Visual rotation is measured twice: with glibc's default allocator settings
// and with heap trimming off (M_TRIM_THRESHOLD / M_MMAP_THRESHOLD raised), as
// a long-running process would configure; on this VM the difference is the
// cost of page faults on OpenCV's transient buffers (docs/algorithms.md).
//
// Usage: rfs_online_bench [REPEATS]   (default 5; data from $RFS_DATA_DIR or
// the configured RFS_DATA_DIR)
#include <malloc.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <numbers>
#include <opencv2/core.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "bench/bench_util.h"
#include "slam/image_io.h"
#include "slam/online_stage.h"
#include "slam/testing/datasets.h"
#include "slam/testing/simulated_survey.h"
#include "slam/tinyslam.h"
#include "slam/visual_rotation.h"
#include "slam/wheel_odometry.h"

namespace {

namespace fs = std::filesystem;
using rfs::bench::DataDir;
using rfs::bench::Emit;
using rfs::bench::Median;

std::string ReadText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

std::vector<rfs::RgbImage> LoadTumFrames(const fs::path& dir) {
  std::vector<rfs::RgbImage> frames;
  std::istringstream list(ReadText(dir / "rgb.txt"));
  std::string line;
  while (std::getline(list, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::string stamp, file;
    fields >> stamp >> file;
    const std::string bytes = ReadText(dir / file);
    auto image = rfs::slam::DecodeRgb(std::span<const uint8_t>(
        reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()));
    if (image.ok()) frames.push_back(std::move(*image));
  }
  return frames;
}

struct VisualTimes {
  double stream_ms = 0;
  double pair_ms = 0;
};

// Medians over `repeats` passes through the sequence.
VisualTimes TimeVisualRotation(const std::vector<rfs::RgbImage>& frames,
                               int repeats) {
  auto estimator = rfs::slam::VisualRotationEstimator::Create(
      rfs::slam::testing::TumFreiburg1Camera());
  if (!estimator.ok()) return {};
  std::vector<double> stream, pair;
  for (int r = 0; r < repeats; ++r) {
    estimator->Reset();
    for (size_t i = 0; i < frames.size(); ++i) {
      auto result = estimator->AddFrame(frames[i]);
      if (result.ok() && i > 0) stream.push_back(result->elapsed_ms);
    }
    for (size_t i = 1; i < frames.size(); ++i) {
      auto result = estimator->Estimate(frames[i - 1], frames[i]);
      if (result.ok()) pair.push_back(result->elapsed_ms);
    }
  }
  return {Median(stream), Median(pair)};
}

void EmitMs(const std::string& metric, double ms, const std::string& peer) {
  Emit({"online", metric, ms, "ms", "< 5", ms < 5 ? 1 : 0, peer});
}

std::string Fixed(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.2f", v);
  return buffer;
}

// The combined stage on the first minute of the simulated office (corridor
// M: tinySLAM at every step). Then the whole stage once more with visual
// rotation forced (min_near_beams above the scan's width), for the open-space
// step's cost.
int TimeOnlineStage(int repeats) {
  // As a long-running job runner would (see the visual rotation figures).
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
  const fs::path work = fs::temp_directory_path() / "rfs-online-bench-sim";
  fs::remove_all(work);
  fs::create_directories(work);
  rfs::sim::SimulationOptions options;  // The office, 640x480, 5 Hz.
  options.duration_s = 60;
  std::fprintf(stderr, "online_bench: simulating 60 s of the office\n");
  auto sim = rfs::slam::testing::SimulateSurvey(options, work);
  if (!sim.ok()) {
    std::fprintf(stderr, "online_bench: %s\n", sim.status().ToString().c_str());
    fs::remove_all(work);
    return 1;
  }
  rfs::slam::OnlineStageOptions spec;
  spec.odometry.turn_speed_radps = sim->turn_speed_radps;
  struct Figures {
    std::vector<double> step, decode, scan, visual, tinyslam;
  };
  auto run = [&](const rfs::slam::OnlineStageOptions& s, Figures& f) {
    for (int r = 0; r < repeats; ++r) {
      std::fprintf(stderr,
                   "online_bench: odometry+bearing on %zu frames (min %d near "
                   "beams), run %d/%d\n",
                   sim->survey.frames.size(),
                   s.min_near_beams,
                   r + 1,
                   repeats);
      auto out = rfs::slam::RunOdometryBearing(sim->survey, sim->Loader(), s);
      if (!out.ok()) {
        std::fprintf(
            stderr, "online_bench: %s\n", out.status().ToString().c_str());
        return false;
      }
      std::vector<double> ms;
      for (size_t i = 1; i < out->steps.size(); ++i) {
        ms.push_back(out->steps[i].elapsed_ms);
      }
      const double n = static_cast<double>(out->summary.steps);
      f.step.push_back(Median(ms));
      f.decode.push_back(out->summary.decode_ms / n);
      f.scan.push_back(out->summary.scan_ms / n);
      f.visual.push_back(out->summary.visual_ms / n);
      f.tinyslam.push_back(out->summary.tinyslam_ms / n);
    }
    return true;
  };
  Figures near, open;
  const bool ok = run(spec, near);
  spec.min_near_beams = 100000;
  const bool ok_open = ok && run(spec, open);
  fs::remove_all(work);
  if (!ok || !ok_open) return 1;
  auto emit = [](const std::string& metric, const Figures& f) {
    const double ms = Median(f.step);
    Emit({"online",
          metric,
          ms,
          "ms",
          "< 100",
          ms < 100 ? 1 : 0,
          "decode " + Fixed(Median(f.decode)) + ", horizon scan " +
              Fixed(Median(f.scan)) + ", visual " + Fixed(Median(f.visual)) +
              ", tinySLAM " + Fixed(Median(f.tinyslam)) +
              " ms (means per step)"});
  };
  emit("online_stage_ms_per_step_tinyslam", near);
  emit("online_stage_ms_per_step_visual", open);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const int repeats = argc > 1 ? std::max(1, std::atoi(argv[1])) : 5;
  cv::setNumThreads(1);
  const fs::path data = DataDir();

  const fs::path tum = data / "tum-fr1-xyz";
  if (fs::exists(tum / "rgb.txt")) {
    std::fprintf(stderr, "online_bench: decoding TUM fr1_xyz frames\n");
    const std::vector<rfs::RgbImage> frames = LoadTumFrames(tum);
    std::fprintf(stderr,
                 "online_bench: visual rotation, %zu frames x %d passes\n",
                 frames.size(),
                 repeats);
    const VisualTimes defaults = TimeVisualRotation(frames, repeats);
    // A long-running process keeps its heap: no trimming, no per-call mmap.
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, 512 << 20);
    const VisualTimes kept = TimeVisualRotation(frames, repeats);
    EmitMs("visual_rotation_ms_per_frame",
           kept.stream_ms,
           "glibc defaults: " + std::to_string(defaults.stream_ms) + " ms");
    EmitMs("visual_rotation_ms_per_pair",
           kept.pair_ms,
           "glibc defaults: " + std::to_string(defaults.pair_ms) + " ms");
  } else {
    std::fprintf(stderr,
                 "online_bench: %s missing, visual rotation skipped\n",
                 tum.c_str());
  }

  const fs::path mines = data / "laser2d-tinyslam-mines" / "exp1.dat.gz";
  if (fs::exists(mines)) {
    const fs::path work = fs::temp_directory_path() / "rfs-online-bench";
    fs::create_directories(work);
    auto log = rfs::slam::testing::LoadTinySlamLog(mines, work);
    fs::remove_all(work);
    if (!log.ok()) {
      std::fprintf(
          stderr, "online_bench: %s\n", log.status().ToString().c_str());
      return 1;
    }
    auto odometry = rfs::slam::DeadReckonDifferentialDrive(log->wheel_encoders,
                                                           log->wheels);
    if (!odometry.ok()) return 1;
    rfs::slam::TinySlamOptions options;
    options.margin_beams = 70;
    options.sweep_time_s_per_rad = 0.1 / (2 * std::numbers::pi);
    std::vector<double> per_run, search_runs, update_runs, evaluations;
    for (int r = 0; r < repeats; ++r) {
      std::fprintf(stderr,
                   "online_bench: tinySLAM on exp1 (%zu scans), run %d/%d\n",
                   log->scans.size(),
                   r + 1,
                   repeats);
      auto run = rfs::slam::RunTinySlam(
          log->scans, *odometry, log->base_T_laser, options);
      if (!run.ok()) return 1;
      std::vector<double> ms, search_ms, update_ms;
      for (const rfs::slam::TinySlamStep& s : run->steps) {
        ms.push_back(s.elapsed_ms);
        search_ms.push_back(s.search_ms);
        update_ms.push_back(s.update_ms);
        if (r == 0 && s.searched) evaluations.push_back(s.search.evaluations);
      }
      per_run.push_back(Median(ms));
      search_runs.push_back(Median(search_ms));
      update_runs.push_back(Median(update_ms));
    }
    EmitMs("tinyslam_ms_per_scan",
           Median(per_run),
           "search " + std::to_string(Median(search_runs)) + " ms (" +
               std::to_string(static_cast<int>(Median(evaluations))) +
               " evaluations), map update " +
               std::to_string(Median(update_runs)) + " ms");
  } else {
    std::fprintf(
        stderr, "online_bench: %s missing, tinySLAM skipped\n", mines.c_str());
  }
  return TimeOnlineStage(repeats);
}
