#include "fingerprint/map_change.h"

#include <gtest/gtest.h>

#include "fingerprint/map_builder.h"
#include "fingerprint/testing/synthetic.h"

namespace rfs::fingerprint {
namespace {

const Time kT0 = Time::FromSeconds(1'336'989'600);
constexpr double kDay = 86400;

FingerprintMap Survey(const testing::SyntheticRadio& radio,
                      double day,
                      uint64_t seed) {
  const auto path = testing::StraightPath(
      {0, 1.2}, {40, 1.2}, 0.23, kT0 + Duration::FromSeconds(day * kDay), 10);
  // A site every 2 m from 20 s windows: 20 sites along the 40 m.
  MapBuilderOptions options;
  options.site_spacing_m = 2;
  options.window_s = 20;
  return BuildFingerprintMap(
             path, testing::ScansAlong(radio, path, 1, seed), options)
      ->map;
}

TEST(CombineMapsTest, PoolsNearbySitesAndWeighsByAge) {
  const auto radio = testing::RandomRadio(10, 40, 6, 4);
  const FingerprintMap old_map = Survey(radio, 0, 1);
  const FingerprintMap new_map = Survey(radio, 30, 2);
  CombineOptions options;  // By age, half-life 30 days.
  auto combined = CombineMaps({old_map, new_map}, options);
  ASSERT_TRUE(combined.ok()) << combined.status();
  const CombineSummary& s = combined->summary;
  const int n = static_cast<int>(old_map.sites.size());  // Every 2 m.
  ASSERT_EQ(n, 20);
  EXPECT_EQ(s.input_sites, 2 * n);
  // Both surveys lay their sites at the same 2 m marks: pooled pairwise.
  EXPECT_EQ(s.output_sites, n);
  EXPECT_EQ(s.pooled_sites, n);
  EXPECT_NEAR(s.mean_site_weight[0], 0.5, 0.01);
  EXPECT_NEAR(s.mean_site_weight[1], 1.0, 0.01);
  const Site& site = combined->map.sites[10];
  EXPECT_EQ(site.source, 1);  // The newer survey weighs more.
  EXPECT_NEAR(site.scans,
              0.5 * old_map.sites[10].scans + new_map.sites[10].scans,
              0.05);
  EXPECT_TRUE(combined->map.Validate().ok());
}

TEST(CombineMapsTest, ChosenWeightsCanLeaveAMapOut) {
  const auto radio = testing::RandomRadio(10, 40, 6, 4);
  const FingerprintMap a = Survey(radio, 0, 1);
  const FingerprintMap b = Survey(radio, 1, 2);
  CombineOptions options;
  options.weighting = CombineWeighting::kChosen;
  options.weights = {0, 1};
  auto combined = CombineMaps({a, b}, options);
  ASSERT_TRUE(combined.ok());
  EXPECT_EQ(combined->summary.dropped_sites, 20);
  EXPECT_EQ(combined->summary.pooled_sites, 0);
  EXPECT_EQ(combined->map.sites.size(), b.sites.size());
  EXPECT_DOUBLE_EQ(combined->map.sites[3].scans, b.sites[3].scans);
  options.weights = {1};
  EXPECT_EQ(CombineMaps({a, b}, options).status().context(), "weights");
  options.weights = {0, 0};
  EXPECT_EQ(CombineMaps({a, b}, options).status().code(),
            StatusCode::kFailedPrecondition);
  FingerprintMap other = b;
  other.histogram.default_noise_floor_dbm = -95;
  EXPECT_EQ(CombineMaps({a, other}).status().context(), "maps[1].histogram");
}

TEST(CompareMapsTest, AppearedVanishedAndShiftedAps) {
  const auto radio = testing::RandomRadio(10, 40, 6, 4);
  testing::SyntheticRadio changed = radio;
  changed.aps_m.push_back({20, 3});            // AP 10 appears.
  changed.aps_m[3] = {-500, -500};             // AP 3 is as good as off.
  changed.aps_m[5] += Eigen::Vector2d(12, 0);  // AP 5 moves 12 m.
  auto report = CompareMaps(Survey(radio, 0, 1), Survey(changed, 1, 2));
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->matched_pairs, 20);
  std::map<Bssid, ApChangeKind> kinds;
  for (const ApChangeEntry& c : report->changes) kinds[c.bssid] = c.kind;
  EXPECT_EQ(kinds.size(), 3u) << report->ToString();
  EXPECT_EQ(kinds[testing::SyntheticApBssid(10)], ApChangeKind::kAppeared);
  EXPECT_EQ(kinds[testing::SyntheticApBssid(3)], ApChangeKind::kVanished);
  EXPECT_EQ(kinds[testing::SyntheticApBssid(5)], ApChangeKind::kShifted);
  EXPECT_NE(report->ToString().find("shifted"), std::string::npos);
}

TEST(CompareMapsTest, NoChangeBetweenTwoSurveysOfOneEnvironment) {
  const auto radio = testing::RandomRadio(10, 40, 6, 4);
  auto report = CompareMaps(Survey(radio, 0, 1), Survey(radio, 1, 2));
  ASSERT_TRUE(report.ok());
  EXPECT_TRUE(report->changes.empty()) << report->ToString();
  FingerprintMap far = Survey(radio, 1, 2);
  for (Site& s : far.sites) s.position_m.x() += 1000;
  EXPECT_EQ(CompareMaps(Survey(radio, 0, 1), far).status().code(),
            StatusCode::kFailedPrecondition);
}

}  // namespace
}  // namespace rfs::fingerprint
