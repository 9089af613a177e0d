#include "fingerprint/map_builder.h"

#include <gtest/gtest.h>

#include <cmath>

#include "fingerprint/testing/synthetic.h"

namespace rfs::fingerprint {
namespace {

using testing::ScansAlong;
using testing::StraightPath;

const Time kT0 = Time::FromSeconds(1'336'989'600);

// The paper's robot: 0.23 m/s along a 46 m corridor, WiFi at 1 Hz.
class MapBuilderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    radio_ = testing::RandomRadio(12, 46, 2.4, 3);
    path_ = StraightPath({0, 1.2}, {46, 1.2}, 0.23, kT0, 10);
    scans_ = ScansAlong(radio_, path_, 1.0, 5);
  }
  testing::SyntheticRadio radio_;
  std::vector<StampedPose2d> path_;
  std::vector<WifiScan> scans_;
};

TEST_F(MapBuilderTest, SitesEveryTwoMetresFromTwentySecondWindows) {
  // The paper's settings.
  MapBuilderOptions options;
  options.site_spacing_m = 2;
  options.window_s = 20;
  options.floor = 3;
  options.building = "B";
  auto result = BuildFingerprintMap(path_, scans_, options);
  ASSERT_TRUE(result.ok()) << result.status();
  const FingerprintMap& map = result->map;
  EXPECT_TRUE(map.Validate().ok());
  // 46 m of path: sites at 0, 2, ..., 46 m.
  ASSERT_EQ(map.sites.size(), 24u);
  EXPECT_NEAR(result->summary.path_length_m, 46, 1e-6);
  for (size_t k = 0; k < map.sites.size(); ++k) {
    const Site& s = map.sites[k];
    EXPECT_NEAR(s.position_m.x(), 2.0 * k, 1e-6);
    EXPECT_NEAR(s.position_m.y(), 1.2, 1e-9);
    EXPECT_EQ(s.floor, 3);
    EXPECT_EQ(s.building, 0);
    EXPECT_NEAR((s.t - kT0).seconds(), 2.0 * k / 0.23, 1e-6);
    // The scans within 10 s of the passage (1 Hz, from 0 to 200 s): 21,
    // fewer near the path's ends.
    const double t = (s.t - kT0).seconds();
    int expected = 0;
    for (int i = 0; i <= 200; ++i) expected += std::abs(i - t) <= 10;
    EXPECT_EQ(s.scans, expected) << k;
  }
  // 12 APs, every one heard somewhere; counts sum to the heard count.
  EXPECT_EQ(map.access_points.size(), 12u);
  const Site& mid = map.sites[12];
  for (const ApFingerprint& fp : mid.aps) {
    double total = 0;
    for (float c : fp.snr_counts) total += c;
    EXPECT_DOUBLE_EQ(total, fp.heard);
    EXPECT_LE(fp.heard, mid.scans);
    EXPECT_GE(fp.std_rssi_db, 0);
    EXPECT_NEAR(fp.mean_snr_db, fp.mean_rssi_dbm + 100, 1e-9);
  }
  EXPECT_EQ(result->summary.scans_used, static_cast<int64_t>(scans_.size()));
  EXPECT_EQ(result->scan_positions.size(), scans_.size());
  EXPECT_EQ(map.buildings, std::vector<std::string>{"B"});
  // Every scan is also its own fingerprint, where it was taken, tied to the
  // site nearest in time.
  ASSERT_EQ(map.scans.size(), scans_.size());
  for (size_t i = 0; i < map.scans.size(); ++i) {
    const ScanFingerprint& f = map.scans[i];
    EXPECT_NEAR(f.position_m.x(), 0.23 * i, 1e-6);
    EXPECT_EQ(f.floor, 3);
    EXPECT_EQ(f.building, 0);
    EXPECT_EQ(f.readings.size(), scans_[i].readings.size());
    ASSERT_GE(f.site, 0);
    for (const Site& other : map.sites) {
      EXPECT_LE(std::abs((map.sites[f.site].t - f.t).seconds()),
                std::abs((other.t - f.t).seconds()) + 1e-9);
    }
  }
}

TEST_F(MapBuilderTest, DefaultsAreASiteAMetreFromTenSecondWindows) {
  // Chosen on the development walks (docs/algorithms.md): 47 sites over 46
  // m, the scans within 5 s of each passage (10 or 11 at 1 Hz).
  auto result = BuildFingerprintMap(path_, scans_);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_EQ(result->map.sites.size(), 47u);
  EXPECT_EQ(result->map.sites[20].scans, 10);  // At 86.96 s: 82 .. 91 s.
  EXPECT_NEAR(result->map.sites[20].position_m.x(), 20, 1e-6);
}

TEST_F(MapBuilderTest, ScansArePlacedByInterpolationAndOutsideOnesCounted) {
  std::vector<WifiScan> scans = scans_;
  WifiScan before = scans.front();
  before.t = kT0 - Duration::FromSeconds(5);
  WifiScan after = scans.front();
  after.t = path_.back().t + Duration::FromSeconds(1);
  scans.push_back(before);
  scans.push_back(after);
  auto result = BuildFingerprintMap(path_, scans);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->summary.scans_outside_trajectory, 2);
  EXPECT_EQ(result->summary.scans_used, static_cast<int64_t>(scans_.size()));
  // Scan k at t0 + k s is at x = 0.23 k.
  for (const PositionedScan& p : result->scan_positions) {
    EXPECT_NEAR(p.position_m.x(), 0.23 * (p.t - kT0).seconds(), 1e-6);
  }
}

TEST_F(MapBuilderTest, ScansInTrajectoryHolesAreDropped) {
  // Remove 10 s of poses around t = 100 s.
  std::vector<StampedPose2d> holed;
  for (const StampedPose2d& p : path_) {
    const double s = (p.t - kT0).seconds();
    if (s < 95 || s > 105) holed.push_back(p);
  }
  auto result = BuildFingerprintMap(holed, scans_);
  ASSERT_TRUE(result.ok());
  // Poses 94.9 s and 105.1 s are 10.2 s apart: the scans at 95..105 s.
  EXPECT_EQ(result->summary.scans_in_trajectory_gaps, 11);
}

TEST_F(MapBuilderTest, SlowerPassagesGetFullerWindows) {
  MapBuilderOptions options;
  options.window_s = 10;
  options.site_spacing_m = 4;
  auto result = BuildFingerprintMap(path_, scans_, options);
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->map.sites.size(), 12u);
  EXPECT_NEAR(result->map.sites[5].scans, 11, 1);
}

TEST_F(MapBuilderTest, BadInputIsRefusedWithTheField) {
  MapBuilderOptions options;
  options.window_s = -1;
  EXPECT_EQ(BuildFingerprintMap(path_, scans_, options).status().context(),
            "window_s");
  EXPECT_EQ(BuildFingerprintMap({path_[0]}, scans_).status().context(),
            "trajectory");
  std::vector<StampedPose2d> backwards = path_;
  std::swap(backwards[3], backwards[4]);
  EXPECT_EQ(BuildFingerprintMap(backwards, scans_).status().context(),
            "trajectory[4]");
  std::vector<WifiScan> bad = scans_;
  bad[7].readings[0].rssi_dbm = std::nan("");
  EXPECT_EQ(BuildFingerprintMap(path_, bad).status().context(),
            "scans[7].readings[0].rssi_dbm");
  // No scan on the trajectory: no site can be made.
  std::vector<WifiScan> late = scans_;
  for (WifiScan& s : late) s.t = s.t + Duration::FromSeconds(10000);
  EXPECT_EQ(BuildFingerprintMap(path_, late).status().code(),
            StatusCode::kFailedPrecondition);
}

TEST(ReferenceMapTest, OneSitePerPointAndPassage) {
  std::vector<ReferenceScan> scans;
  auto add = [&](double x, int floor, int passage, double rssi, int t) {
    ReferenceScan r;
    r.position_m = {x, 0};
    r.floor = floor;
    r.passage = passage;
    r.scan.t = Time::FromSeconds(1000 + t);
    WifiReading reading;
    reading.bssid = testing::SyntheticApBssid(1);
    reading.rssi_dbm = rssi;
    r.scan.readings.push_back(reading);
    scans.push_back(r);
  };
  add(1, 3, 0, -50, 0);
  add(1, 3, 0, -52, 2);
  add(1, 3, 1, -70, 4);      // Same point, the other passage.
  add(1, 5, 0, -60, 6);      // Same x, another floor.
  add(1.005, 3, 0, -54, 8);  // Within the 1 cm merge radius.
  auto result = BuildReferenceMap(scans);
  ASSERT_TRUE(result.ok()) << result.status();
  const FingerprintMap& map = result->map;
  ASSERT_EQ(map.sites.size(), 3u);
  EXPECT_EQ(map.sites[0].scans, 3);
  EXPECT_NEAR(map.sites[0].aps[0].mean_rssi_dbm, -52, 1e-9);
  EXPECT_NEAR(map.sites[0].aps[0].std_rssi_db, std::sqrt(8.0 / 3), 1e-9);
  EXPECT_NEAR(map.sites[0].t.seconds(), 1000 + 10.0 / 3, 1e-6);
  EXPECT_EQ(map.sites[1].scans, 1);
  EXPECT_EQ(map.sites[2].floor, 5);
  EXPECT_EQ(BuildReferenceMap({}).status().code(),
            StatusCode::kFailedPrecondition);
}

}  // namespace
}  // namespace rfs::fingerprint
