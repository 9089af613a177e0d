#include "sim/campus.h"

#include <gtest/gtest.h>

#include <set>

#include "sim/walk.h"

namespace rfs::sim {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

class CampusTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto campus = MakeCampus("campus");
    ASSERT_TRUE(campus.ok()) << campus.status();
    campus_ = std::move(*campus);
    auto radio =
        CampusRadioModel::Create(campus_, campus_.access_points, Quiet(), 1);
    ASSERT_TRUE(radio.ok()) << radio.status();
    radio_ = std::make_unique<CampusRadioModel>(std::move(*radio));
  }
  // No shadowing: the model's deterministic terms alone.
  static CampusRadioOptions Quiet() {
    CampusRadioOptions o;
    o.radio.shadowing_std_db = 0;
    o.radio.shadowing_cell_m = 1;
    return o;
  }
  int ApAt(int building, int floor, int k) const {
    int seen = 0;
    for (size_t i = 0; i < campus_.access_points.size(); ++i) {
      const CampusAccessPoint& ap = campus_.access_points[i];
      if (ap.building == building && ap.floor == floor && seen++ == k)
        return static_cast<int>(i);
    }
    return -1;
  }
  // An AP's position with its absolute height.
  Vector3d Where(int ap) const {
    const CampusAccessPoint& a = campus_.access_points[ap];
    return a.ap.position_m + Vector3d(0, 0, a.floor * campus_.floor_height_m);
  }

  Campus campus_;
  std::unique_ptr<CampusRadioModel> radio_;
};

TEST_F(CampusTest, ThreeBuildingsOfSeveralFloorsWithApsOnEveryFloor) {
  ASSERT_EQ(campus_.buildings.size(), 3u);
  EXPECT_EQ(campus_.buildings[0].floors, 4);
  EXPECT_EQ(campus_.buildings[1].floors, 3);
  EXPECT_EQ(campus_.buildings[2].floors, 4);
  std::set<std::pair<int, int>> floors;
  std::set<Bssid> bssids;
  for (const CampusAccessPoint& ap : campus_.access_points) {
    if (ap.building >= 0) floors.insert({ap.building, ap.floor});
    bssids.insert(ap.ap.bssid);
  }
  EXPECT_EQ(floors.size(), 11u);  // Every floor of every building.
  EXPECT_EQ(bssids.size(), campus_.access_points.size());
  EXPECT_EQ(campus_.access_points.size(), 61u);
  for (const CampusBuilding& b : campus_.buildings) {
    EXPECT_FALSE(b.openings.empty()) << b.name;
    for (const World& w : b.floor_plans) {
      EXPECT_FALSE(w.posters.empty()) << w.name;
      EXPECT_GE(w.robot_route_m.size(), 3u) << w.name;
    }
  }
  const ingest::CampusLevels levels = LevelsOf(campus_);
  ASSERT_EQ(levels.buildings.size(), 3u);
  EXPECT_EQ(levels.buildings[2].name, "C");
  EXPECT_EQ(levels.buildings[2].floors, 4);
}

TEST_F(CampusTest, OuterWallsFollowTheThreeGppLowLossModel) {
  // 3GPP TR 38.901 Table 7.4.3-2, low-loss model.
  EXPECT_NEAR(ExteriorWallLossDb(2437, 0.3), 12.15, 0.01);
  EXPECT_NEAR(ExteriorWallLossDb(5180, 0.3), 13.21, 0.01);
  // A receiver outside A's south wall against one inside, both 6 m from
  // the AP: the outer wall against one light partition (COST 231, 3.4 dB).
  const int ap = ApAt(0, 0, 0);  // (7.5, 5.5) on A's ground floor.
  const Vector3d p = Where(ap);
  const double inside =
      radio_->MeanRssiDbm(ap, {p.x() + 6, p.y(), 1.0});  // One partition.
  const double outside = radio_->MeanRssiDbm(
      ap, {p.x(), p.y() - 6, 1.0});  // The outer wall at y = 0.
  EXPECT_NEAR(inside - outside, 12.15 - 3.4, 0.3);
}

TEST_F(CampusTest, FloorsCostTheCost231LossStairsAndTheAtriumLeak) {
  // Right above an AP, one, two and three floors up, away from the shafts:
  // COST 231's 18.3 dB n^((n+2)/(n+1) - 0.46) plus the longer distance.
  const int ap = ApAt(0, 0, 2);  // A's 5 GHz AP at (31.5, 5.5).
  const Vector3d p = Where(ap);
  const double same = radio_->MeanRssiDbm(ap, {p.x(), p.y() + 2, 1.0});
  double previous = same;
  const double expected_floors[] = {18.3, 33.5, 43.6};
  for (int n = 1; n <= 3; ++n) {
    const Vector3d rx(p.x(), p.y() + 2, 1.0 + n * campus_.floor_height_m);
    const double v = radio_->MeanRssiDbm(ap, rx);
    const double d0 = (Vector3d(p.x(), p.y() + 2, 1.0) - p).norm();
    const double distance_db = 10 * 2.2 * std::log10((rx - p).norm() / d0);
    EXPECT_NEAR(same - v - distance_db, expected_floors[n - 1], 0.3) << n;
    EXPECT_LT(v, previous);
    previous = v;
  }
  // In C, an AP's signal reaches the floor above more strongly over the
  // atrium (open through every floor) than at the same distance beside it.
  const int c_ap = ApAt(2, 0, 1);  // (107.5, 5), south of the atrium.
  const Vector3d q = Where(c_ap);
  const Vector3d over(107.5, 20, 1.0 + campus_.floor_height_m);
  const Vector3d beside(107.5 + 15, 5, 1.0 + campus_.floor_height_m);
  EXPECT_NEAR((over - q).norm(), (beside - q).norm(), 1e-9);
  // Over it the slab is missing; beside it the signal still leaks in
  // through the atrium (and the stairwell), so the gap is less than a slab.
  const double gap =
      radio_->MeanRssiDbm(c_ap, over) - radio_->MeanRssiDbm(c_ap, beside);
  EXPECT_GT(gap, 8);
  EXPECT_LT(gap, 18.3);
}

TEST_F(CampusTest, TheWalkChangesFloorsAndBuildings) {
  WalkOptions o;
  o.pause_probability = 0;
  auto walk = SimulateRouteWalk(campus_.walk_route_m, o, 900, Time(), 3);
  ASSERT_TRUE(walk.ok()) << walk.status();
  const ingest::CampusLevels levels = LevelsOf(campus_);
  std::set<std::pair<std::string, int>> visited;
  int outdoors = 0;
  for (const TruthSample& t : *walk) {
    const auto level = ingest::LevelAt(
        levels, t.building_T_base.x(), t.building_T_base.y(), t.z_m);
    if (level) {
      visited.insert({level->building, level->floor});
    } else {
      ++outdoors;
    }
  }
  EXPECT_EQ(visited.size(), 11u);  // Every floor of the three buildings.
  EXPECT_GT(outdoors, 0);
  // Deterministic per seed.
  auto again = SimulateRouteWalk(campus_.walk_route_m, o, 900, Time(), 3);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->back().building_T_base.translation(),
            walk->back().building_T_base.translation());
}

TEST_F(CampusTest, PhonesShiftScaleAndDropReadings) {
  auto phone = ParsePhoneModel("test:-10:1.1:-80");
  ASSERT_TRUE(phone.ok()) << phone.status();
  EXPECT_EQ(phone->name, "test");
  EXPECT_FALSE(ParsePhoneModel("nokia").ok());
  EXPECT_EQ(ParsePhoneModel("x:1:9:-80").status().context(), "phone.gain");
  ASSERT_TRUE(ParsePhoneModel("phone-e").ok());
  const Vector3d rx(20, 10, 1.0);
  const WifiScan reference = radio_->Scan(Time(), rx, 5);
  const WifiScan with_phone = radio_->Scan(Time(), rx, 5, &*phone);
  ASSERT_FALSE(reference.readings.empty());
  // The same noise draws: each phone reading is the reference's through
  // the phone's transfer (within the two roundings), and only those at or
  // above -80 dBm are heard.
  size_t expected = 0;
  for (const WifiReading& r : reference.readings) {
    const double v = -60 + 1.1 * (r.rssi_dbm + 60) - 10;
    if (v >= -80 + 1) ++expected;
    for (const WifiReading& p : with_phone.readings) {
      if (p.bssid == r.bssid) {
        EXPECT_NEAR(p.rssi_dbm, v, 1.1);
      }
    }
  }
  EXPECT_GE(with_phone.readings.size(), expected);
  for (const WifiReading& p : with_phone.readings) {
    EXPECT_GE(p.rssi_dbm, -80);
    EXPECT_FALSE(p.noise_dbm.has_value());
  }
}

}  // namespace
}  // namespace rfs::sim
