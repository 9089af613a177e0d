#include <chrono>
#include <cstdio>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "cli/app.h"
#include "cli/commands.h"
#include "sim/plot.h"
#include "sim/simulator.h"

namespace rfs::cli {
namespace {

// Values of `rfsurvey simulate`'s options before they become SimulationOptions.
struct SimulateArgs {
  std::string world = "office";
  double duration_s = 360;
  uint64_t seed = 1;
  std::string output;
  std::string walk = "robot";
  std::string ap_change = "none";
  int64_t radio_seed = -1;
  double rate_hz = 5;
  int width_px = 640;
  int height_px = 480;
  std::string navigation = "autonomous";
  double depth_noise_px = sim::DepthNoiseOptions{}.disparity_noise_px;
  double rgb_noise = sim::RgbdOptions{}.rgb_noise_std;
  double encoder_noise = sim::EncoderOptions{}.noise_m_per_sqrt_m;
  double drift_radps = sim::RobotOptions{}.straight_yaw_rate_radps;
  double wifi_noise_db = sim::RadioOptions{}.temporal_noise_std_db;
  double shadowing_db = sim::RadioOptions{}.shadowing_std_db;
  int threads = 2;
  int jpeg_quality = 90;
  int png_level = 1;
  bool zstd = false;
  std::string survey_id;
  std::string plot;
  std::vector<double> start;         // x_m, y_m, theta_deg.
  std::vector<double> georeference;  // lat_deg, lon_deg, height_m, heading.
};

StatusOr<sim::SimulationOptions> ToOptions(const SimulateArgs& a) {
  sim::SimulationOptions o;
  o.world = a.world;
  o.duration_s = a.duration_s;
  o.seed = a.seed;
  if (a.walk == "robot") {
    o.kind = sim::SurveyKind::kRobot;
  } else {
    RFS_ASSIGN_OR_RETURN(o.kind, sim::ParseSurveyKind(a.walk));
  }
  RFS_ASSIGN_OR_RETURN(o.ap_change, sim::ParseApChange(a.ap_change));
  if (a.radio_seed >= 0)
    o.environment_seed = static_cast<uint64_t>(a.radio_seed);
  o.frame_rate_hz = a.rate_hz;
  if (a.width_px < 8 || a.height_px < 8 || a.width_px > 4096 ||
      a.height_px > 4096)
    return InvalidArgumentError("must be within 8..4096 px",
                                "--width/--height");
  o.rgbd.rgb = sim::ScaleCamera(o.rgbd.rgb, a.width_px, a.height_px);
  o.rgbd.depth = sim::ScaleCamera(o.rgbd.depth, a.width_px, a.height_px);
  if (a.navigation == "scripted") {
    o.drive.mode = sim::NavigationMode::kScripted;
  } else if (a.navigation != "autonomous") {
    return InvalidArgumentError(
        "'" + a.navigation + "' is not autonomous or scripted", "--navigation");
  }
  o.rgbd.depth_noise.disparity_noise_px = a.depth_noise_px;
  o.rgbd.rgb_noise_std = a.rgb_noise;
  o.drive.encoder.noise_m_per_sqrt_m = a.encoder_noise;
  o.drive.robot.straight_yaw_rate_radps = a.drift_radps;
  o.radio.temporal_noise_std_db = a.wifi_noise_db;
  o.radio.shadowing_std_db = a.shadowing_db;
  o.threads = a.threads;
  o.jpeg_quality = a.jpeg_quality;
  o.png_compression_level = a.png_level;
  o.zstd = a.zstd;
  o.survey_id = a.survey_id;
  if (!a.start.empty()) {
    o.building_T_start =
        Rigid2d(a.start[0], a.start[1], a.start[2] * std::numbers::pi / 180);
  }
  if (!a.georeference.empty()) {
    o.georeference = ingest::Georeference{a.georeference[0],
                                          a.georeference[1],
                                          a.georeference[2],
                                          a.georeference[3]};
  }
  return o;
}

int RunSimulate(const SimulateArgs& a) {
  auto options = ToOptions(a);
  if (!options.ok()) return ReportError(options.status());
  const auto start = std::chrono::steady_clock::now();
  int last_percent = -5;
  auto progress = [&](double fraction) {
    const int percent = static_cast<int>(fraction * 100);
    if (percent < last_percent + 5 && percent < 100) return;
    last_percent = percent;
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
            .count();
    std::fprintf(stderr, "simulate: %3d%% %7.1f s\n", percent, elapsed);
  };
  auto result = sim::Simulate(*options, a.output, progress);
  if (!result.ok()) return ReportError(result.status());
  const sim::SimulationSummary& s = result->summary;
  if (!a.plot.empty()) {
    auto world = sim::MakeWorld(a.world);
    if (!world.ok()) return ReportError(world.status());
    const Status st = sim::WritePlanPng(*world,
                                        result->access_points,
                                        result->truth,
                                        sim::PlotOptions{},
                                        a.plot);
    if (!st.ok()) return ReportError(st);
  }
  std::printf("survey_id: %s\n", s.survey_id.c_str());
  std::printf(
      "world: %s (%s, seed %llu)\n",
      s.world.c_str(),
      s.kind == sim::SurveyKind::kRobot ? "robot survey" : "next-day walk",
      static_cast<unsigned long long>(a.seed));
  std::printf("duration_s: %.1f\n", s.duration_s);
  std::printf("frames: %lld\n", static_cast<long long>(s.frames));
  if (s.kind == sim::SurveyKind::kRobot) {
    std::printf("distance_m: %.2f (encoder %.2f)\n",
                s.distance_m,
                s.encoder_distance_m);
    std::printf("turns: %d corner, %d avoidance; collisions: %d\n",
                s.corner_turns,
                s.avoidance_turns,
                s.collisions);
  } else {
    std::printf("distance_m: %.2f\n", s.distance_m);
  }
  std::printf("wifi_scans: %lld (%lld readings)\n",
              static_cast<long long>(s.wifi_scans),
              static_cast<long long>(s.wifi_readings));
  std::printf("access_points: %d heard of %d\n",
              s.access_points_heard,
              s.access_points);
  if (s.changed_bssid)
    std::printf("ap_change: %s\n", s.change_description.c_str());
  std::printf("landmarks: %d\n", s.landmarks);
  std::printf("output: %s (%llu bytes)\n",
              a.output.c_str(),
              static_cast<unsigned long long>(s.output_bytes));
  if (!a.plot.empty()) std::printf("plot: %s\n", a.plot.c_str());
  std::printf("elapsed_s: %.1f\n", s.elapsed_s);
  return kExitOk;
}

}  // namespace

void RegisterSimCommands(CommandRegistry& registry) {
  auto a = std::make_shared<SimulateArgs>();
  CLI::App* cmd = registry.Add(nullptr,
                               "simulate",
                               "Simulate a survey of a synthetic building "
                               "(robot with RGB-D camera, wheel encoder and "
                               "WiFi, or a next-day walk with WiFi only) and "
                               "write it as a bundle with ground truth",
                               [a] { return RunSimulate(*a); });
  cmd->add_option("-o,--output", a->output, "The bundle to write (.tar)")
      ->required();
  cmd->add_option("--world", a->world, "World: office, loop or corridor")
      ->capture_default_str();
  cmd->add_option("--duration", a->duration_s, "Survey length, seconds")
      ->capture_default_str();
  cmd->add_option("--seed", a->seed, "Seed of every random stream")
      ->capture_default_str();
  cmd->add_option("--walk",
                  a->walk,
                  "robot (the robot's survey) or next-day (a person with a "
                  "laptop, WiFi only)")
      ->capture_default_str();
  cmd->add_option("--ap-change",
                  a->ap_change,
                  "Radio change: none, moved or off (one AP)")
      ->capture_default_str();
  cmd->add_option("--radio-seed",
                  a->radio_seed,
                  "Seed of the radio environment (shadowing); default: --seed");
  cmd->add_option("--rate-hz", a->rate_hz, "RGB-D frames per second")
      ->capture_default_str();
  cmd->add_option(
         "--width", a->width_px, "Image width, pixels (intrinsics scale)")
      ->capture_default_str();
  cmd->add_option("--height", a->height_px, "Image height, pixels")
      ->capture_default_str();
  cmd->add_option("--navigation",
                  a->navigation,
                  "autonomous (the paper's reactive navigation) or scripted "
                  "(the world's route)")
      ->capture_default_str();
  cmd->add_option(
         "--depth-noise-px",
         a->depth_noise_px,
         "Kinect disparity noise std, pixels (depth std = z^2 * this / 43.5 m)")
      ->capture_default_str();
  cmd->add_option(
         "--rgb-noise", a->rgb_noise, "RGB sensor noise std, 8-bit levels")
      ->capture_default_str();
  cmd->add_option(
         "--encoder-noise",
         a->encoder_noise,
         "Encoder noise, metres after one metre (grows with sqrt of distance)")
      ->capture_default_str();
  cmd->add_option(
         "--drift-radps",
         a->drift_radps,
         "True left veer while driving straight, rad/s (odometry drifts right)")
      ->capture_default_str();
  cmd->add_option(
         "--wifi-noise-db", a->wifi_noise_db, "Scan-to-scan RSSI noise std, dB")
      ->capture_default_str();
  cmd->add_option(
         "--shadowing-db", a->shadowing_db, "Spatial shadowing std, dB")
      ->capture_default_str();
  cmd->add_option("--threads",
                  a->threads,
                  "Threads rendering frames (same bytes for any)")
      ->capture_default_str();
  cmd->add_option(
         "--jpeg-quality", a->jpeg_quality, "JPEG quality of RGB frames")
      ->capture_default_str();
  cmd->add_option("--png-level", a->png_level, "zlib level of depth PNGs")
      ->capture_default_str();
  cmd->add_flag("--zstd", a->zstd, "Compress the bundle with zstd");
  cmd->add_option(
      "--survey-id", a->survey_id, "Survey id (default sim-<world>-s<seed>)");
  cmd->add_option("--start",
                  a->start,
                  "The robot's start X,Y,THETA_DEG in the building instead "
                  "of the world's (e.g. 27.2,3.4,-90 faces code i006)")
      ->delimiter(',')
      ->expected(3);
  cmd->add_option("--georeference",
                  a->georeference,
                  "LAT,LON,HEIGHT_M,HEADING_DEG of the building frame, "
                  "written to the manifest (for GeoJSON exports)")
      ->delimiter(',')
      ->expected(4);
  cmd->add_option("--plot",
                  a->plot,
                  "Also draw the floor plan, APs, landmarks and route (PNG)");
}

}  // namespace rfs::cli
