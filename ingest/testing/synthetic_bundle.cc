#include "ingest/testing/synthetic_bundle.h"

#include <cmath>
#include <random>

namespace rfs::ingest::testing {

SyntheticSurvey MakeSyntheticSurvey(const SyntheticOptions& o) {
  SyntheticSurvey s;
  std::mt19937 rng(o.seed);
  std::uniform_real_distribution<double> u(0, 1);
  const Time t0 = Time::FromNs(1'700'000'000'000'000'000);
  s.manifest.survey_id = SurveyId(o.survey_id);
  s.manifest.robot_id = "wheelchair-1";
  s.manifest.building = "test-building";
  s.manifest.floor = "1";
  s.manifest.start_time = t0;
  s.manifest.created_by = "rfs synthetic test survey";
  s.manifest.rgbd = RgbdSensor{};
  s.manifest.motion = MotionSensor{};
  s.manifest.wheels = WheelSensor{};
  s.manifest.wifi_noise_floor_dbm = -96;
  s.manifest.groundtruth = GroundTruthInfo{"building", "base", "synthetic"};

  s.landmarks = {{"i001 x4.6 y0.6 t-90", 0.2},
                 {"i002 x20 y0.6 t-90", std::nullopt}};
  const int64_t duration_ns = static_cast<int64_t>(o.duration_s * 1e9);
  s.commands = {
      {t0, MotorCommandKind::kForward},
      {t0 + Duration::FromNs(duration_ns / 2), MotorCommandKind::kTurnLeft},
      {t0 + Duration::FromNs(duration_ns * 3 / 4), MotorCommandKind::kForward}};
  double distance = 0;
  for (int64_t t = 0; t <= duration_ns; t += 100'000'000) {
    distance += 0.023 * (0.9 + 0.2 * u(rng));
    s.odometry.push_back({t0 + Duration::FromNs(t), distance});
    const double th = 0.1 * t * 1e-9;
    s.odometry_poses.push_back(
        {t0 + Duration::FromNs(t),
         Rigid2d(distance * std::cos(th), distance * std::sin(th), th)});
    s.groundtruth.push_back(
        {t0 + Duration::FromNs(t),
         Rigid3d(Eigen::Vector3d(distance, 0.01 * u(rng), 0),
                 Eigen::Quaterniond(
                     Eigen::AngleAxisd(th, Eigen::Vector3d::UnitZ())))});
    s.wheel_encoders.push_back({t0 + Duration::FromNs(t),
                                static_cast<int64_t>(distance * 4000),
                                static_cast<int64_t>(distance * 4100)});
    s.sonar.push_back({t0 + Duration::FromNs(t), 0, 0.15 + 6 * u(rng)});
    s.sonar.push_back({t0 + Duration::FromNs(t), 1, 0.15 + 6 * u(rng)});
  }
  for (int64_t t = 0; t <= duration_ns; t += 1'000'000'000) {
    WifiScan scan{t0 + Duration::FromNs(t), {}};
    for (int ap = 0; ap < 6; ++ap) {
      if (u(rng) < 0.2) continue;  // Not heard this time.
      WifiReading r;
      r.bssid = Bssid(0x001a2b3c4d00ULL + ap);
      r.ssid = ap == 3 ? "Guest, \"5G\"" : "office-" + std::to_string(ap);
      r.freq_mhz = ap % 2 == 0 ? 2412 + 5 * ap : 5180;
      r.rssi_dbm = -40 - 40 * u(rng);
      if (ap != 5) r.noise_dbm = -96;
      scan.readings.push_back(r);
    }
    s.wifi_scans.push_back(scan);
  }
  for (int64_t t = 0; t <= duration_ns; t += 500'000'000) {
    Scan2d scan;
    scan.t = t0 + Duration::FromNs(t);
    scan.angle_min_rad = -0.5;
    scan.angle_increment_rad = 0.25 * std::numbers::pi / 180;
    scan.max_range_m = 5.5;
    for (int b = 0; b < 228; ++b)
      scan.ranges_m.push_back(static_cast<float>(0.5 + 5 * u(rng)));
    s.scans.push_back(std::move(scan));
  }
  auto blob = [&](const std::string& magic, size_t size) {
    std::string b = magic;
    b.reserve(size);
    while (b.size() < size) b.push_back(static_cast<char>(rng() & 0xff));
    return b;
  };
  for (int i = 0; i < o.frames; ++i) {
    const Time t =
        t0 + Duration::FromNs(duration_ns * i / std::max(1, o.frames));
    s.frames.push_back(
        {t,
         blob("\xff\xd8\xff\xe0", o.rgb_bytes),
         blob(std::string("\x89PNG\r\n\x1a\n", 8), o.depth_bytes)});
  }
  return s;
}

StatusOr<Manifest> WriteSyntheticBundle(const SyntheticSurvey& s,
                                        const std::filesystem::path& path,
                                        const BundleWriterOptions& options) {
  RFS_ASSIGN_OR_RETURN(auto writer,
                       BundleWriter::Create(path, s.manifest, options));
  RFS_RETURN_IF_ERROR(writer->WriteLandmarks(s.landmarks));
  RFS_RETURN_IF_ERROR(writer->Write<streams::Commands>(s.commands));
  RFS_RETURN_IF_ERROR(writer->Write<streams::Odometry>(s.odometry));
  RFS_RETURN_IF_ERROR(writer->Write<streams::OdometryPoses>(s.odometry_poses));
  RFS_RETURN_IF_ERROR(writer->Write<streams::Wifi>(s.wifi_scans));
  RFS_RETURN_IF_ERROR(writer->Write<streams::Sonar>(s.sonar));
  RFS_RETURN_IF_ERROR(writer->Write<streams::WheelEncoders>(s.wheel_encoders));
  RFS_RETURN_IF_ERROR(writer->Write<streams::Scans>(s.scans));
  RFS_RETURN_IF_ERROR(writer->Write<streams::GroundTruth>(s.groundtruth));
  for (const auto& f : s.frames)
    RFS_RETURN_IF_ERROR(writer->AddFrame(f.t, f.rgb_jpg, "jpg", f.depth_png));
  return writer->Finish();
}

}  // namespace rfs::ingest::testing
