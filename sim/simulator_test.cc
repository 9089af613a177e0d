#include "sim/simulator.h"

#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <set>

#include "core/testing/test_env.h"
#include "ingest/bundle_reader.h"
#include "sim/image.h"
#include "sim/internal/random.h"

namespace rfs::sim {
namespace {

using ::rfs::testing::TempDir;

// A short, small robot survey of the loop world (fast enough for unit tests).
SimulationOptions Small() {
  SimulationOptions o;
  o.world = "loop";
  o.duration_s = 6;
  o.frame_rate_hz = 2;
  o.rgbd.rgb = ScaleCamera(o.rgbd.rgb, 160, 120);
  o.rgbd.depth = ScaleCamera(o.rgbd.depth, 160, 120);
  o.rgbd.wall_texels_per_m = 40;
  return o;
}

std::string ReadAll(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

struct ReadBack {
  ingest::MemorySink sink;
  ingest::ValidationReport report;
  ingest::BundleStats stats;
};

std::unique_ptr<ReadBack> Read(const std::filesystem::path& bundle,
                               const TempDir& dir) {
  auto r = std::make_unique<ReadBack>();
  ingest::BundleReaderOptions ro;
  ro.spool_dir = dir.path() / "spool";
  std::filesystem::create_directories(ro.spool_dir);
  auto stats = ingest::ReadBundle(bundle, ro, r->sink, r->report);
  EXPECT_TRUE(stats.ok()) << stats.status();
  if (stats.ok()) r->stats = *stats;
  return r;
}

TEST(SimulatorTest, WritesAValidRobotBundle) {
  TempDir dir;
  const auto out = dir.path() / "survey.tar";
  std::vector<double> progress;
  const auto result =
      Simulate(Small(), out, [&](double f) { progress.push_back(f); });
  ASSERT_TRUE(result.ok()) << result.status();
  const SimulationSummary& s = result->summary;
  EXPECT_EQ(s.survey_id, "sim-loop-s1");
  EXPECT_EQ(s.frames, 13);
  EXPECT_EQ(s.landmarks, 4);
  EXPECT_EQ(s.access_points, 6);
  EXPECT_GT(s.access_points_heard, 3);
  EXPECT_EQ(s.wifi_scans, 6);
  EXPECT_NEAR(s.distance_m, 6 * 0.23, 0.1);
  EXPECT_EQ(s.output_bytes, std::filesystem::file_size(out));
  ASSERT_FALSE(progress.empty());
  EXPECT_DOUBLE_EQ(progress.back(), 1.0);
  EXPECT_TRUE(std::is_sorted(progress.begin(), progress.end()));

  auto back = Read(out, dir);
  EXPECT_TRUE(back->report.ok()) << back->report.ToString();
  const ingest::Manifest& m = back->sink.manifest;
  ASSERT_TRUE(m.groundtruth.has_value());
  EXPECT_EQ(m.groundtruth->frame, "building");
  EXPECT_EQ(m.groundtruth->body, "base");
  EXPECT_EQ(m.groundtruth->source, "simulation");
  ASSERT_TRUE(m.rgbd.has_value());
  EXPECT_FALSE(m.rgbd->depth_registered);
  EXPECT_EQ(m.rgbd->rgb.width_px, 160);
  EXPECT_DOUBLE_EQ(m.rgbd->depth_scale_m_per_unit, 0.001);
  EXPECT_NEAR(
      (m.rgbd->camera_T_depth.translation() - Eigen::Vector3d(-0.025, 0, 0))
          .norm(),
      0,
      1e-12);
  EXPECT_NEAR(m.rgbd->base_T_camera.translation().z(), 1.0, 1e-12);
  ASSERT_TRUE(m.motion.has_value());
  EXPECT_DOUBLE_EQ(m.motion->forward_speed_mps, 0.23);
  EXPECT_DOUBLE_EQ(m.motion->backward_speed_mps, 0.15);
  EXPECT_DOUBLE_EQ(m.motion->turn_speed_radps, 0.46);
  ASSERT_EQ(back->sink.landmarks.size(), 4u);
  EXPECT_EQ(back->sink.landmarks[0].text, "i001 x16 y1.2 t-180");
  EXPECT_EQ(back->sink.landmarks[0].size_m, 0.4);
  EXPECT_EQ(back->sink.Of<streams::Frames>().size(), 13u);
  EXPECT_EQ(back->sink.Of<streams::GroundTruth>().size(), 6u * 20 + 1);
  EXPECT_EQ(back->sink.Of<streams::Odometry>().size(), 6u * 20 + 1);
  EXPECT_FALSE(back->sink.Of<streams::Commands>().empty());
  EXPECT_EQ(back->sink.Of<streams::Wifi>().size(), 6u);
  for (const WifiScan& scan : back->sink.Of<streams::Wifi>()) {
    for (const WifiReading& r : scan.readings) {
      ASSERT_TRUE(r.noise_dbm.has_value());
      EXPECT_GT(r.rssi_dbm - *r.noise_dbm, 0);  // Positive SNR.
    }
  }
  // Ground truth is the base's pose in the building frame.
  const GroundTruthPose& g0 = back->sink.Of<streams::GroundTruth>().front();
  EXPECT_NEAR(
      (g0.reference_T_body.translation() - Eigen::Vector3d(4, 1.2, 0)).norm(),
      0,
      1e-9);
  // The images decode at the configured size: RGB JPEG, 16-bit depth PNG in
  // millimetres.
  bool rgb_seen = false, depth_seen = false;
  for (const auto& blob : back->sink.blobs) {
    if (blob.member == "rgb/000000.jpg") {
      const auto rgb = DecodeRgb(blob.bytes);
      ASSERT_TRUE(rgb.ok());
      EXPECT_EQ(rgb->width_px, 160);
      rgb_seen = true;
    }
    if (blob.member == "depth/000000.png") {
      const auto depth = DecodeDepthPng(blob.bytes, 0.001);
      ASSERT_TRUE(depth.ok()) << depth.status();
      EXPECT_EQ(depth->height_px, 120);
      // The robot starts 11.8 m from the east wall: the centre is out of
      // range, the floor ahead is not.
      EXPECT_EQ(depth->at(80, 60), 0);
      EXPECT_GT(depth->at(80, 110), 500);
      depth_seen = true;
    }
  }
  EXPECT_TRUE(rgb_seen && depth_seen);
}

TEST(SimulatorTest, SameSeedSameBytesAnyThreadCount) {
  TempDir dir;
  SimulationOptions o = Small();
  o.threads = 2;
  ASSERT_TRUE(Simulate(o, dir.path() / "a.tar").ok());
  o.threads = 1;
  ASSERT_TRUE(Simulate(o, dir.path() / "b.tar").ok());
  o.seed = 2;
  ASSERT_TRUE(Simulate(o, dir.path() / "c.tar").ok());
  const std::string a = ReadAll(dir.path() / "a.tar");
  EXPECT_GT(a.size(), 100'000u);
  EXPECT_TRUE(a == ReadAll(dir.path() / "b.tar"))
      << "threads changed the bundle";
  EXPECT_FALSE(a == ReadAll(dir.path() / "c.tar"))
      << "the seed did not change the bundle";
}

TEST(SimulatorTest, NextDayWalkHasOnlyWifiAndGroundTruth) {
  TempDir dir;
  SimulationOptions o;
  o.world = "office";
  o.kind = SurveyKind::kNextDayWalk;
  o.duration_s = 240;
  const auto result = Simulate(o, dir.path() / "walk.tar");
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->summary.survey_id, "sim-office-walk-s1");
  EXPECT_EQ(result->summary.frames, 0);
  auto back = Read(dir.path() / "walk.tar", dir);
  EXPECT_TRUE(back->report.ok()) << back->report.ToString();
  EXPECT_TRUE(back->sink.Of<streams::Frames>().empty());
  EXPECT_TRUE(back->sink.Of<streams::Odometry>().empty());
  EXPECT_TRUE(back->sink.Of<streams::Commands>().empty());
  EXPECT_FALSE(back->sink.manifest.rgbd.has_value());
  EXPECT_EQ(back->sink.Of<streams::Wifi>().size(), 240u);
  EXPECT_EQ(back->sink.Of<streams::GroundTruth>().size(), 240u * 20 + 1);
  EXPECT_EQ(back->sink.manifest.start_time,
            o.start_time + Duration::FromSeconds(86400));
  // Walking speed while moving, with pauses.
  const auto& gt = back->sink.Of<streams::GroundTruth>();
  double moving_s = 0, paused_s = 0, walked = 0;
  for (size_t i = 1; i < gt.size(); ++i) {
    const double d = (gt[i].reference_T_body.translation() -
                      gt[i - 1].reference_T_body.translation())
                         .norm();
    const double dt = (gt[i].t - gt[i - 1].t).seconds();
    (d < 1e-6 ? paused_s : moving_s) += dt;
    walked += d;
  }
  EXPECT_NEAR(walked / moving_s, 1.2, 0.12);
  EXPECT_GT(paused_s, 5.0);
  EXPECT_GT(walked, 150.0);
  // A different route from the robot's: it reaches the main corridor's west
  // end.
  double west = 1e9;
  for (const auto& g : gt)
    west = std::min(west, g.reference_T_body.translation().x());
  EXPECT_LT(west, 3.0);
}

TEST(SimulatorTest, ApChangesReachTheScans) {
  TempDir dir;
  SimulationOptions o;
  o.world = "office";
  o.kind = SurveyKind::kNextDayWalk;
  o.duration_s = 120;
  o.ap_change = ApChange::kOff;
  const auto off = Simulate(o, dir.path() / "off.tar");
  ASSERT_TRUE(off.ok()) << off.status();
  ASSERT_TRUE(off->summary.changed_bssid.has_value());
  EXPECT_NE(off->summary.change_description.find("switched off"),
            std::string::npos);
  EXPECT_EQ(off->access_points.size(), 21u);
  auto back = Read(dir.path() / "off.tar", dir);
  for (const WifiScan& scan : back->sink.Of<streams::Wifi>())
    for (const WifiReading& r : scan.readings)
      EXPECT_NE(r.bssid, *off->summary.changed_bssid);

  o.ap_change = ApChange::kMoved;
  const World office = *MakeWorld("office");
  const RadioEnvironment env = MakeRadioEnvironment(office, o);
  ASSERT_TRUE(env.changed_bssid.has_value());
  EXPECT_EQ(env.changed_bssid,
            off->summary.changed_bssid);  // Same AP either way.
  for (size_t i = 0; i < office.access_points.size(); ++i) {
    const double moved =
        (env.access_points[i].position_m - office.access_points[i].position_m)
            .norm();
    EXPECT_NEAR(
        moved,
        office.access_points[i].bssid == *env.changed_bssid ? o.ap_move_m : 0.0,
        1e-9);
  }
}

TEST(SimulatorTest, BadOptionsNameTheField) {
  TempDir dir;
  SimulationOptions o = Small();
  o.frame_rate_hz = 0;
  EXPECT_EQ(Simulate(o, dir.path() / "x.tar").status().context(),
            "frame_rate_hz");
  o = Small();
  o.radio.sensitivity_dbm = -200;
  EXPECT_EQ(Simulate(o, dir.path() / "x.tar").status().context(),
            "radio.sensitivity_dbm");
  o = Small();
  o.rgbd.rgb.fx = -3;
  EXPECT_EQ(Simulate(o, dir.path() / "x.tar").status().code(),
            StatusCode::kInvalidArgument);
  o = Small();
  o.world = "moon";
  EXPECT_EQ(Simulate(o, dir.path() / "x.tar").status().code(),
            StatusCode::kNotFound);
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "x.tar"));
  EXPECT_EQ(ParseApChange("sideways").status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(*ParseSurveyKind("next-day"), SurveyKind::kNextDayWalk);
}

// WiFi statistics over a whole simulated survey: residuals against the model
// at the true receiver positions have the temporal noise's mean and std.
TEST(SimulatorTest, WifiResidualsOverARunMatchTheModel) {
  SimulationOptions o;
  o.world = "office";
  o.kind = SurveyKind::kNextDayWalk;
  o.duration_s = 600;
  TempDir dir;
  const auto result = Simulate(o, dir.path() / "w.tar");
  ASSERT_TRUE(result.ok());
  const World office = *MakeWorld("office");
  const RadioModel radio =
      *RadioModel::Create(office, result->access_points, o.radio, o.seed);
  auto back = Read(dir.path() / "w.tar", dir);
  double s = 0, s2 = 0;
  int n = 0;
  for (const WifiScan& scan : back->sink.Of<streams::Wifi>()) {
    const Rigid2d pose = InterpolatePose(result->truth, scan.t);
    const Eigen::Vector3d rx(pose.x(), pose.y(), o.walk.laptop_height_m);
    for (const WifiReading& r : scan.readings) {
      size_t ap = 0;
      while (radio.access_points()[ap].bssid != r.bssid) ++ap;
      const double mean = radio.MeanRssiDbm(ap, rx);
      if (mean < o.radio.sensitivity_dbm + 8)
        continue;  // Unbiased by the floor.
      const double e = r.rssi_dbm - mean;
      s += e;
      s2 += e * e;
      ++n;
    }
  }
  ASSERT_GT(n, 3000);
  const double mean = s / n;
  EXPECT_NEAR(mean, 0, 0.1);
  EXPECT_NEAR(std::sqrt(s2 / n - mean * mean), std::sqrt(4 + 1.0 / 12), 0.1);
}

}  // namespace
}  // namespace rfs::sim
