// Pose graphs and QR landmarks, JSON rows for scripts/bench:
//  - solve time, iterations and final cost on intel, manhattan (SE-Sync's
//    g2o files) and w10000 (TORO), for Ceres from the chordal start and from
//    the files' own guess (intel: VERTEX lines; manhattan, w10000: chained
//    odometry / the file's vertices), for Ceres capped at 20 iterations, and
//    for the TORO-style SGD; the SE-Sync objective on intel and manhattan;
//  - QR detection milliseconds per 640x480 frame (simulator frames with and
//    without a code, zxing's 640x480 photos) and the decode rate per folder
//    of ../shared/data/qrcode-photos (at 0 degrees and over the four
//    rotations);
//  - the default frame schedule over the simulated 6-minute office survey:
//    frames examined, sightings, detection time.
// Single-threaded; medians over repeats (the w10000 solves run once).
//
// Usage: rfs_pose_graph_bench [REPEATS]   (default 3; data from
// $RFS_DATA_DIR or the configured RFS_DATA_DIR)
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "bench/bench_util.h"
#include "core/angle.h"
#include "slam/evaluation.h"
#include "slam/image_io.h"
#include "slam/pose_graph/graph_io.h"
#include "slam/pose_graph/optimizer.h"
#include "slam/pose_graph/qr_registration.h"
#include "slam/qr_detection.h"
#include "slam/testing/files.h"
#include "slam/testing/qr_survey.h"
#include "slam/wheel_odometry.h"

namespace {

namespace fs = std::filesystem;
using rfs::bench::DataDir;
using rfs::bench::Emit;
using rfs::bench::Fixed;
using rfs::bench::Median;
using rfs::bench::ProcessCpuSeconds;
using namespace rfs;
using namespace rfs::slam;

struct Solve {
  double seconds = 0;      // Initialisation + solve, median.
  double cpu_seconds = 0;  // Process CPU time of the whole call, median.
  double init_seconds = 0;
  int iterations = 0;
  double cost = 0;
  std::string termination;
};

Solve TimeSolve(const PoseGraph2d& graph,
                const PoseGraphOptions& options,
                int repeats) {
  std::vector<double> total, init, cpu;
  Solve s;
  for (int r = 0; r < repeats; ++r) {
    const double cpu0 = ProcessCpuSeconds();
    auto result = OptimizePoseGraph(graph, options);
    cpu.push_back(ProcessCpuSeconds() - cpu0);
    if (!result.ok()) {
      std::fprintf(
          stderr, "pose_graph_bench: %s\n", result.status().ToString().c_str());
      std::exit(1);
    }
    total.push_back(result->summary.initialization_s + result->summary.solve_s);
    init.push_back(result->summary.initialization_s);
    s.iterations = result->summary.iterations;
    s.cost = result->summary.final_cost;
    s.termination = result->summary.termination;
  }
  s.seconds = Median(total);
  s.init_seconds = Median(init);
  s.cpu_seconds = Median(cpu);
  return s;
}

void BenchGraph(const std::string& name,
                const PoseGraph2d& graph,
                double optimum,
                int repeats) {
  auto opts = [](PoseGraphOptimizer o, PoseGraphInitialization i, int cap) {
    PoseGraphOptions options;
    options.optimizer = o;
    options.initialization = i;
    options.max_iterations = cap;
    return options;
  };
  const std::string ref = optimum > 0 ? "optimum " + Fixed(optimum, 3) : "";
  const Solve chordal = TimeSolve(
      graph,
      opts(PoseGraphOptimizer::kCeres, PoseGraphInitialization::kChordal, 200),
      repeats);
  const bool manhattan = name == "manhattan";
  Emit({"pose_graph",
        name + "_ceres_chordal_s",
        chordal.seconds,
        "s",
        manhattan ? "< 0.5" : "",
        manhattan ? (chordal.seconds < 0.5 ? 1 : 0) : -1,
        std::to_string(chordal.iterations) + " iterations (chordal init " +
            Fixed(1000 * chordal.init_seconds, 1) + " ms), " +
            chordal.termination + ", CPU " + Fixed(chordal.cpu_seconds, 3) +
            " s"});
  Emit({"pose_graph",
        name + "_ceres_chordal_cost",
        chordal.cost,
        "chi2",
        optimum > 0 ? "within 0.1 %" : "",
        optimum > 0
            ? (std::abs(chordal.cost - optimum) < 1e-3 * optimum ? 1 : 0)
            : -1,
        ref});
  const Solve given = TimeSolve(
      graph,
      opts(PoseGraphOptimizer::kCeres, PoseGraphInitialization::kGiven, 1000),
      repeats);
  Emit({"pose_graph",
        name + "_ceres_given_s",
        given.seconds,
        "s",
        "",
        -1,
        std::to_string(given.iterations) + " iterations, cost " +
            Fixed(given.cost, 3) + ", " + given.termination});
  for (const auto init :
       {PoseGraphInitialization::kGiven, PoseGraphInitialization::kChordal}) {
    const Solve capped =
        TimeSolve(graph, opts(PoseGraphOptimizer::kCeres, init, 20), repeats);
    Emit({"pose_graph",
          name + "_ceres_cap20_" +
              std::string(PoseGraphInitializationName(init)) + "_cost",
          capped.cost,
          "chi2",
          "",
          -1,
          Fixed(capped.seconds, 3) + " s, " + capped.termination + "; " + ref});
  }
  const Solve sgd = TimeSolve(
      graph,
      opts(PoseGraphOptimizer::kSgd, PoseGraphInitialization::kGiven, 200),
      repeats);
  Emit({"pose_graph",
        name + "_sgd_cost",
        sgd.cost,
        "chi2",
        "",
        -1,
        "100 sweeps from the file's guess, " + Fixed(sgd.seconds, 3) + " s; " +
            ref});
  if (optimum > 0) {
    PoseGraphOptions sesync;
    sesync.objective = PoseGraphObjective::kSeSync;
    const Solve s = TimeSolve(graph, sesync, repeats);
    Emit({"pose_graph",
          name + "_ceres_sesync_cost",
          s.cost,
          "f",
          "",
          -1,
          Fixed(s.seconds, 3) + " s, " + std::to_string(s.iterations) +
              " iterations; published f* " + (manhattan ? "6432" : "52.35")});
  }
}

RgbImage Rotated(const RgbImage& image, int quarter_turns) {
  if (quarter_turns == 0) return image;
  const cv::Mat in(image.height_px,
                   image.width_px,
                   CV_8UC3,
                   const_cast<uint8_t*>(image.bgr.data()));
  cv::Mat out;
  cv::rotate(in,
             out,
             quarter_turns == 1   ? cv::ROTATE_90_CLOCKWISE
             : quarter_turns == 2 ? cv::ROTATE_180
                                  : cv::ROTATE_90_COUNTERCLOCKWISE);
  RgbImage r;
  r.width_px = out.cols;
  r.height_px = out.rows;
  r.bgr.assign(out.data, out.data + out.total() * 3);
  return r;
}

void BenchPhotos(const fs::path& dir) {
  std::vector<double> ms_640;
  for (const char* folder : {"qrcode-1", "qrcode-3", "qrcode-5"}) {
    std::vector<fs::path> images;
    for (const auto& e : fs::directory_iterator(dir / folder)) {
      if (e.path().extension() == ".png") images.push_back(e.path());
    }
    std::sort(images.begin(), images.end());
    int decoded[4] = {0, 0, 0, 0};
    for (const fs::path& p : images) {
      auto bytes = testing::ReadBytes(p);
      auto text =
          testing::ReadFileMaybeGz(fs::path(p).replace_extension(".txt"));
      if (!bytes.ok() || !text.ok()) continue;
      auto image = DecodeRgb(*bytes);
      if (!image.ok()) continue;
      for (int q = 0; q < 4; ++q) {
        auto found = DetectQrCodes(Rotated(*image, q));
        if (!found.ok()) continue;
        if (q == 0 && image->width_px == 640 && image->height_px == 480) {
          ms_640.push_back(found->elapsed_ms);
        }
        for (const QrSighting& s : found->sightings) {
          if (s.text == *text) {
            ++decoded[q];
            break;
          }
        }
      }
    }
    const int n = static_cast<int>(images.size());
    const int all = decoded[0] + decoded[1] + decoded[2] + decoded[3];
    Emit({"qr",
          std::string(folder) + "_decode_rate",
          100.0 * decoded[0] / n,
          "%",
          "",
          -1,
          std::to_string(decoded[0]) + "/" + std::to_string(n) + " at 0 deg; " +
              std::to_string(all) + "/" + std::to_string(4 * n) +
              " over 0/90/180/270 (" + std::to_string(decoded[1]) + ", " +
              std::to_string(decoded[2]) + ", " + std::to_string(decoded[3]) +
              ")"});
  }
  Emit({"qr",
        "photo_ms_per_640x480",
        Median(ms_640),
        "ms",
        "",
        -1,
        "qrcode-1 photos, median of " + std::to_string(ms_640.size())});
}

// The office survey with the default schedule (every 5th frame, densely
// around sightings; every scheduled frame rendered), from the test's start
// facing code i006 and from the world's default start; each registered as
// a drifting SLAM run (seed 1) and as the plain wheel odometry.
void BenchSimulatedSurvey(bool start_facing_code) {
  testing::QrSurveyOptions options;
  options.start_facing_code = start_facing_code;
  options.max_render_distance_m = 0;
  const auto t0 = std::chrono::steady_clock::now();
  auto survey = testing::SimulateQrSurvey(options);
  const double wall = rfs::bench::SecondsSince(t0);
  if (!survey.ok()) {
    std::fprintf(
        stderr, "pose_graph_bench: %s\n", survey.status().ToString().c_str());
    return;
  }
  const testing::QrSurvey& s = **survey;
  const std::string start =
      start_facing_code ? "start_at_code" : "default_start";
  if (start_facing_code) {
    Emit({"qr",
          "sim_frame_ms_with_code",
          Median(s.frame_ms_with_code),
          "ms",
          "",
          -1,
          "640x480 office frames (JPEG 90), median of " +
              std::to_string(s.frame_ms_with_code.size())});
    Emit({"qr",
          "sim_frame_ms_without_code",
          Median(s.frame_ms_without_code),
          "ms",
          "",
          -1,
          "native + 2x pyramid, median of " +
              std::to_string(s.frame_ms_without_code.size())});
  }
  Emit({"qr",
        "survey_" + start + "_frames_examined",
        static_cast<double>(s.frames_examined),
        "frames",
        "",
        -1,
        "of " + std::to_string(s.frames) + ", " +
            std::to_string(s.sightings.size()) +
            " landmark sightings, detection " +
            Fixed(s.detection_ms / 1000, 2) + " s, survey with rendering " +
            Fixed(wall, 1) + " s"});
  auto observations = testing::Observations(s.sightings);
  if (!observations.ok()) return;
  const Trajectory truth = testing::TruthTrajectory(s);
  auto ate = [&](const std::vector<OdometryPose>& poses, Alignment a) {
    AteOptions o;
    o.alignment = a;
    o.association.max_difference = Duration::FromMilliseconds(60);
    auto r = ComputeAte(TrajectoryFromPoses2d(poses), truth, o);
    return r.ok() ? r->translation_m.rmse : -1.0;
  };
  auto odometry = DeadReckonCommands(s.drive.odometry, s.drive.commands);
  if (!odometry.ok()) return;
  const std::pair<std::string, std::vector<OdometryPose>> inputs[] = {
      {"drifting", testing::DriftingEstimate(s, 1)},
      {"odometry", odometry->poses}};
  const KnownStart known = testing::TrueStart(s);
  for (const auto& [name, poses] : inputs) {
    const auto t1 = std::chrono::steady_clock::now();
    auto registered = RegisterTrajectoryWithQr(poses, *observations);
    const double seconds = rfs::bench::SecondsSince(t1);
    if (!registered.ok()) continue;
    const double before = ate(poses, Alignment::kSe2);
    const double before_origin = ate(poses, Alignment::kOrigin);
    const double after = ate(registered->building_T_base, Alignment::kNone);
    auto with_start = RegisterTrajectoryWithQr(poses, *observations, {}, known);
    if (with_start.ok()) {
      const double anchored =
          ate(with_start->building_T_base, Alignment::kNone);
      const double ratio = before_origin / anchored;
      Emit({"qr",
            "survey_" + start + "_" + name + "_known_start_ate_m",
            anchored,
            "m",
            "< 0.25, 3x below the run from its start",
            anchored < 0.25 && ratio >= 3 ? 1 : 0,
            "the run placed by its start alone (origin ATE) " +
                Fixed(before_origin, 3) + " m: " + Fixed(ratio, 1) +
                "x better"});
    }
    Emit({"qr",
          "survey_" + start + "_" + name + "_ate_m",
          after,
          "m",
          "< 0.25",
          after < 0.25 ? 1 : 0,
          "without QR (best SE(2) fit) " + Fixed(before, 3) + " m; " +
              std::to_string(registered->sightings_used) + " sightings used, " +
              std::to_string(registered->sightings_rejected) + " rejected; " +
              Fixed(1000 * seconds, 1) + " ms"});
  }
}

}  // namespace

int main(int argc, char** argv) {
  const int repeats = argc > 1 ? std::max(1, std::atoi(argv[1])) : 3;
  cv::setNumThreads(1);
  const fs::path data = DataDir();
  const fs::path g2o = data / "posegraph-2d";
  for (const auto& [file, optimum] :
       std::vector<std::pair<std::string, double>>{{"intel", 22.209},
                                                   {"manhattan", 1766.73}}) {
    auto text = testing::ReadFileMaybeGz(g2o / (file + ".g2o"));
    if (!text.ok()) {
      std::fprintf(stderr,
                   "pose_graph_bench: %s, skipped\n",
                   text.status().ToString().c_str());
      continue;
    }
    auto graph = ParseG2o(*text, file);
    if (!graph.ok()) return 1;
    std::fprintf(stderr, "pose_graph_bench: %s\n", file.c_str());
    BenchGraph(file, *graph, optimum, repeats);
  }
  auto w =
      testing::ReadFileMaybeGz(data / "posegraph-2d-toro" / "w10000.graph.gz");
  if (w.ok()) {
    auto graph = ParseToro(*w, "w10000.graph");
    if (!graph.ok()) return 1;
    std::fprintf(stderr, "pose_graph_bench: w10000\n");
    BenchGraph("w10000", *graph, 0, 1);
  }
  if (fs::exists(data / "qrcode-photos")) {
    std::fprintf(stderr, "pose_graph_bench: QR photos\n");
    BenchPhotos(data / "qrcode-photos");
  }
  for (const bool at_code : {true, false}) {
    std::fprintf(stderr,
                 "pose_graph_bench: simulated survey (%s)\n",
                 at_code ? "start at a code" : "default start");
    BenchSimulatedSurvey(at_code);
  }
  return 0;
}
