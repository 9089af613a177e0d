#include "fingerprint/evaluation.h"

#include <gtest/gtest.h>

#include "fingerprint/map_builder.h"
#include "fingerprint/testing/synthetic.h"

namespace rfs::fingerprint {
namespace {

TEST(PercentileTest, InterpolatesLikeNumpy) {
  // numpy.percentile([1, 2, 3, 4], [50, 75, 90]) = 2.5, 3.25, 3.7.
  const std::vector<double> v = {4, 1, 3, 2};
  EXPECT_DOUBLE_EQ(Percentile(v, 0.5), 2.5);
  EXPECT_DOUBLE_EQ(Percentile(v, 0.75), 3.25);
  EXPECT_DOUBLE_EQ(Percentile(v, 0.9), 3.7);
  EXPECT_DOUBLE_EQ(Percentile(v, 0), 1);
  EXPECT_DOUBLE_EQ(Percentile(v, 1), 4);
  EXPECT_DOUBLE_EQ(Percentile({}, 0.5), 0);
}

TEST(ErrorStatsTest, MeanPercentilesExactAndFloors) {
  const std::vector<double> e = {0, 0, 1, 2, 7};
  const ErrorStats s =
      ComputeErrorStats(e, {1, 1, 1, 0, 1}, {1, 1, 0, 0, 0}, 2);
  EXPECT_EQ(s.queries, 5);
  EXPECT_EQ(s.failed, 2);
  EXPECT_DOUBLE_EQ(s.mean_m, 2);
  EXPECT_DOUBLE_EQ(s.median_m, 1);
  EXPECT_DOUBLE_EQ(s.p75_m, 2);
  EXPECT_DOUBLE_EQ(s.p90_m, 5);
  EXPECT_DOUBLE_EQ(s.max_m, 7);
  EXPECT_DOUBLE_EQ(s.exact_point_rate, 0.4);
  ASSERT_TRUE(s.floor_accuracy.has_value());
  EXPECT_DOUBLE_EQ(*s.floor_accuracy, 0.8);
  EXPECT_FALSE(ComputeErrorStats(e, {-1, -1, -1, -1, -1}, {}, 0)
                   .floor_accuracy.has_value());
}

TEST(CdfTest, SortedWithTiesCollapsed) {
  const auto cdf = EmpiricalCdf({3, 1, 1, 2});
  ASSERT_EQ(cdf.size(), 3u);
  EXPECT_DOUBLE_EQ(cdf[0].error_m, 1);
  EXPECT_DOUBLE_EQ(cdf[0].fraction, 0.5);
  EXPECT_DOUBLE_EQ(cdf[1].fraction, 0.75);
  EXPECT_DOUBLE_EQ(cdf[2].error_m, 3);
  EXPECT_DOUBLE_EQ(cdf[2].fraction, 1);
}

// Three reference points 2 m apart; queries at the middle one.
class EvaluateTest : public ::testing::Test {
 protected:
  void SetUp() override {
    radio_ = testing::RandomRadio(8, 6, 2, 2);
    std::mt19937_64 rng(1);
    std::vector<ReferenceScan> scans;
    for (double x : {1.0, 3.0, 5.0}) {
      for (int i = 0; i < 30; ++i) {
        ReferenceScan r;
        r.position_m = {x, 1};
        r.floor = 1;
        r.scan = testing::SyntheticScan(
            radio_, Time::FromSeconds(1e9 + i), r.position_m, rng);
        scans.push_back(r);
      }
    }
    map_ = BuildReferenceMap(scans)->map;
    for (int i = 0; i < 10; ++i) {
      LabelledQuery q;
      q.position_m = {3, 1};
      q.floor = 1;
      for (int k = 0; k < 3; ++k)
        q.scans.push_back(testing::SyntheticScan(
            radio_, Time::FromSeconds(2e9 + 10 * i + k), q.position_m, rng));
      queries_.push_back(q);
    }
  }
  testing::SyntheticRadio radio_;
  FingerprintMap map_;
  std::vector<LabelledQuery> queries_;
};

TEST_F(EvaluateTest, EveryMethodAtTheReferencePoint) {
  auto localizer = Localizer::Create(map_);
  EvaluationOptions options;
  options.reference_points = {{{1, 1}, std::nullopt, 1},
                              {{3, 1}, std::nullopt, 1},
                              {{5, 1}, std::nullopt, 1}};
  auto eval = EvaluateQueries(*localizer, queries_, options);
  ASSERT_TRUE(eval.ok()) << eval.status();
  ASSERT_EQ(eval->methods.size(), 5u);
  for (const MethodResult& m : eval->methods) {
    EXPECT_EQ(m.stats.queries, 10);
    EXPECT_EQ(m.errors_m.size(), 10u);
    EXPECT_EQ(m.locations.size(), 10u);
    EXPECT_DOUBLE_EQ(*m.stats.floor_accuracy, 1.0);
  }
  // KL and Horus single out the point; kNN's 3 neighbours average to it.
  EXPECT_DOUBLE_EQ(eval->methods[0].stats.exact_point_rate, 1.0);
  EXPECT_NE(eval->ToString().find("horus"), std::string::npos);
}

TEST_F(EvaluateTest, LeaveOneOutAnswersFromTheNeighbours) {
  auto localizer = Localizer::Create(map_);
  EvaluationOptions options;
  options.leave_one_out = true;
  options.methods = {Method::kKl};
  auto eval = EvaluateQueries(*localizer, queries_, options);
  ASSERT_TRUE(eval.ok());
  for (const auto& loc : eval->methods[0].locations) {
    ASSERT_TRUE(loc.has_value());
    for (const Match& m : loc->top_matches)
      EXPECT_NE(m.position_m, Eigen::Vector2d(3, 1));
  }
  EXPECT_GT(eval->methods[0].stats.mean_m, 0.1);
  EXPECT_LT(eval->methods[0].stats.mean_m, 2.1);
}

TEST_F(EvaluateTest, RefusedQueriesCountAsFailedOthersStop) {
  auto localizer = Localizer::Create(map_);
  std::vector<LabelledQuery> queries = queries_;
  LabelledQuery stranger;
  WifiScan scan;
  scan.readings.push_back({Bssid(0x42), "", 0, -40, {}});
  stranger.scans = {scan};
  queries.push_back(stranger);
  auto eval = EvaluateQueries(*localizer, queries);
  ASSERT_TRUE(eval.ok());
  EXPECT_EQ(eval->methods[0].stats.failed, 1);
  EXPECT_EQ(eval->methods[0].stats.queries, 10);
  queries.back().scans[0].readings[0].rssi_dbm = 5;
  queries.back().label = "bad one";
  EXPECT_EQ(EvaluateQueries(*localizer, queries).status().context(),
            "bad one: scans[0].readings[0].rssi_dbm");
  EvaluationOptions none;
  none.methods.clear();
  EXPECT_EQ(EvaluateQueries(*localizer, queries, none).status().context(),
            "methods");
}

}  // namespace
}  // namespace rfs::fingerprint
