#include "fingerprint/localizer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>

#include "fingerprint/map_builder.h"
#include "fingerprint/testing/synthetic.h"

namespace rfs::fingerprint {
namespace {

const Time kT0 = Time::FromSeconds(1'336'989'600);

// A 46 m corridor surveyed at 0.23 m/s (a site every 2 m from 20 s
// windows, the paper's), and a second pass the next day.
class LocalizerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    radio_ = testing::RandomRadio(15, 46, 6, 11);
    radio_.sensitivity_dbm = -80;  // APs fade out along the corridor.
    const auto path = testing::StraightPath({0, 1.2}, {46, 1.2}, 0.23, kT0, 10);
    MapBuilderOptions options;
    options.site_spacing_m = 2;
    options.window_s = 20;
    auto built = BuildFingerprintMap(
        path, testing::ScansAlong(radio_, path, 1, 1), options);
    ASSERT_TRUE(built.ok()) << built.status();
    map_ = built->map;
    auto localizer = Localizer::Create(map_);
    ASSERT_TRUE(localizer.ok()) << localizer.status();
    localizer_ = std::make_unique<Localizer>(*localizer);
  }
  // Three scans at x on the next day's pass.
  std::vector<WifiScan> Window(double x, uint64_t seed) const {
    std::mt19937_64 rng(seed);
    std::vector<WifiScan> w;
    for (int i = 0; i < 3; ++i) {
      w.push_back(testing::SyntheticScan(
          radio_, kT0 + Duration::FromSeconds(86400 + i), {x, 1.2}, rng));
    }
    return w;
  }
  testing::SyntheticRadio radio_;
  FingerprintMap map_;
  std::unique_ptr<Localizer> localizer_;
};

TEST_F(LocalizerTest, EveryMethodFindsTheQueryAlongTheCorridor) {
  for (Method method : AllMethods()) {
    double sum = 0;
    int n = 0;
    for (double x = 3; x <= 43; x += 2.5, ++n) {
      auto loc = localizer_->Locate(Window(x, 100 + n), method);
      ASSERT_TRUE(loc.ok()) << loc.status();
      sum += (loc->position_m - Eigen::Vector2d(x, 1.2)).norm();
    }
    const double mean = sum / n;
    // The synthetic radio is informative: every method within about a site.
    EXPECT_LT(mean, method == Method::kKl ? 1.5 : 2.5) << MethodName(method);
  }
}

TEST_F(LocalizerTest, AnswerHasTopMatchesWeightsAndCounts) {
  std::vector<WifiScan> w = Window(20, 7);
  WifiReading stranger;
  stranger.bssid = Bssid(0xabcdef);
  stranger.rssi_dbm = -50;
  w[0].readings.push_back(stranger);
  w[1].readings.push_back(stranger);
  auto loc = localizer_->Locate(w, Method::kKl);
  ASSERT_TRUE(loc.ok());
  EXPECT_EQ(loc->scans, 3);
  EXPECT_EQ(loc->aps_unknown, 1);
  EXPECT_GT(loc->aps_heard, 5);
  ASSERT_EQ(loc->top_matches.size(), 5u);
  double weights = 0;
  for (size_t i = 0; i < loc->top_matches.size(); ++i) {
    const Match& m = loc->top_matches[i];
    if (i > 0) {
      EXPECT_LE(loc->top_matches[i - 1].score, m.score);
    }
    weights += m.weight;
    EXPECT_EQ(m.position_m, map_.sites[m.site].position_m);
  }
  EXPECT_NEAR(weights, 1.0, 1e-9);  // k = 3 places, all among the top 5.
  EXPECT_GT(loc->uncertainty_m, 0);
  EXPECT_LT(loc->uncertainty_m, 3);
}

TEST_F(LocalizerTest, SameQuerySameAnswer) {
  const auto w = Window(31, 3);
  for (Method method : AllMethods()) {
    auto a = localizer_->Locate(w, method);
    auto b = localizer_->Locate(w, method);
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_EQ(a->position_m, b->position_m);
    EXPECT_EQ(a->top_matches.size(), b->top_matches.size());
  }
}

TEST_F(LocalizerTest, ExcludedSitesAreNeverAnswered) {
  const auto w = Window(20, 9);
  auto full = localizer_->Locate(w, Method::kHorus);
  ASSERT_TRUE(full.ok());
  LocateOptions locate;
  locate.excluded_sites = {full->top_matches[0].site};
  auto without = localizer_->Locate(w, Method::kHorus, locate);
  ASSERT_TRUE(without.ok());
  for (const Match& m : without->top_matches)
    EXPECT_NE(m.site, full->top_matches[0].site);
  locate.excluded_sites = {1000};
  EXPECT_EQ(localizer_->Locate(w, Method::kKl, locate).status().context(),
            "excluded_sites[0]");
}

TEST_F(LocalizerTest, AnApOnlyTheQueryHearsCountsAgainstSitesThatNeverDid) {
  // The site's not-heard distribution makes the divergence finite, and
  // query_only_weight scales it.
  const auto w = Window(20, 5);
  LocalizerOptions heavy;
  heavy.kl.query_only_weight = 4;
  auto a = localizer_->Score(w, Method::kKl);
  auto b = Localizer::Create(map_, heavy)->Score(w, Method::kKl);
  ASSERT_TRUE(a.ok() && b.ok());
  int heavier = 0;
  for (size_t s = 0; s < a->score.size(); ++s) {
    EXPECT_TRUE(std::isfinite(a->score[s]));
    EXPECT_GE(b->score[s], a->score[s] - 1e-9);
    heavier += b->score[s] > a->score[s] + 1e-6;
  }
  EXPECT_GT(heavier, 0);  // Far sites do not hear the query's near APs.
}

TEST_F(LocalizerTest, DivergenceVariantsAndOneSidedTreatments) {
  const auto w = Window(12, 4);
  for (Divergence d : {Divergence::kSymmetric,
                       Divergence::kQueryToSite,
                       Divergence::kSiteToQuery}) {
    for (OneSidedAps one : {OneSidedAps::kNotHeardOutcome,
                            OneSidedAps::kPresenceOnly,
                            OneSidedAps::kIgnore}) {
      LocalizerOptions o;
      o.kl.divergence = d;
      o.kl.one_sided = one;
      auto loc = Localizer::Create(map_, o)->Locate(w, Method::kKl);
      ASSERT_TRUE(loc.ok());
      EXPECT_LT((loc->position_m - Eigen::Vector2d(12, 1.2)).norm(), 4)
          << static_cast<int>(d) << " " << static_cast<int>(one);
    }
  }
  // The symmetric divergence is the sum of the two directions (without the
  // bound on APs only the site heard, which applies to the sum).
  LocalizerOptions plain, qs, sq;
  plain.kl.site_only_cap = qs.kl.site_only_cap = sq.kl.site_only_cap = 0;
  qs.kl.divergence = Divergence::kQueryToSite;
  sq.kl.divergence = Divergence::kSiteToQuery;
  auto sym = Localizer::Create(map_, plain)->Score(w, Method::kKl);
  auto a = Localizer::Create(map_, qs)->Score(w, Method::kKl);
  auto b = Localizer::Create(map_, sq)->Score(w, Method::kKl);
  for (size_t s = 0; s < sym->score.size(); ++s)
    EXPECT_NEAR(sym->score[s], a->score[s] + b->score[s], 1e-3 * sym->score[s]);
}

TEST_F(LocalizerTest, ApsThatVanishedCostTheRightSiteAtMostTheCap) {
  // The next day, the N APs strongest at each query's place are switched
  // off. Without the bound every site that heard them pays their full
  // divergence, the right ones most; with it they pay at most
  // site_only_cap (3 nats) each.
  LocalizerOptions unbounded;
  unbounded.kl.site_only_cap = 0;
  auto plain = Localizer::Create(map_, unbounded);
  ASSERT_TRUE(plain.ok());
  // Measured mean errors, bounded and not: 3 gone 0.584 / 0.668 m, 4 gone
  // 0.618 / 0.751 m (1 gone: 0.395 / 0.403 m).
  const std::map<int, double> expected = {{3, 0.584}, {4, 0.618}};
  for (const auto& [gone, expected_m] : expected) {
    double error_bounded = 0, error_plain = 0;
    int n = 0;
    for (double x = 3; x <= 43; x += 2.5, ++n) {
      auto w = Window(x, 300 + n);
      std::vector<WifiReading> by_strength = w[0].readings;
      std::sort(by_strength.begin(),
                by_strength.end(),
                [](const WifiReading& a, const WifiReading& b) {
                  return a.rssi_dbm > b.rssi_dbm;
                });
      by_strength.resize(std::min<size_t>(by_strength.size(), gone));
      for (WifiScan& scan : w) {
        std::erase_if(scan.readings, [&](const WifiReading& r) {
          for (const WifiReading& g : by_strength)
            if (g.bssid == r.bssid) return true;
          return false;
        });
      }
      auto a = localizer_->Score(w, Method::kKl);
      auto b = plain->Score(w, Method::kKl);
      ASSERT_TRUE(a.ok() && b.ok());
      // The bound only ever lowers a site's divergence.
      for (size_t s = 0; s < a->score.size(); ++s)
        EXPECT_LE(a->score[s], b->score[s] + 1e-9);
      const Eigen::Vector2d truth(x, 1.2);
      error_bounded +=
          (localizer_->Estimate(*a, Method::kKl).position_m - truth).norm();
      error_plain +=
          (plain->Estimate(*b, Method::kKl).position_m - truth).norm();
    }
    std::printf(
        "%d strongest APs gone: KL mean error %.3f m bounded, %.3f m "
        "not\n",
        gone,
        error_bounded / n,
        error_plain / n);
    EXPECT_LT(error_bounded, 0.9 * error_plain) << gone;
    EXPECT_NEAR(error_bounded / n, expected_m, 0.05 * expected_m + 0.02)
        << gone;
  }
}

TEST_F(LocalizerTest, BadQueriesAreRefusedWithTheField) {
  EXPECT_EQ(localizer_->Locate({}, Method::kKl).status().context(), "scans");
  std::vector<WifiScan> empty(2);
  EXPECT_EQ(localizer_->Locate(empty, Method::kKl).status().code(),
            StatusCode::kInvalidArgument);
  auto w = Window(10, 1);
  w[1].readings[2].rssi_dbm = 12;
  EXPECT_EQ(localizer_->Locate(w, Method::kKnn).status().context(),
            "scans[1].readings[2].rssi_dbm");
  WifiScan unknown;
  WifiReading r;
  r.bssid = Bssid(0x123456);
  r.rssi_dbm = -40;
  unknown.readings.push_back(r);
  EXPECT_EQ(localizer_->Locate({unknown}, Method::kKl).status().code(),
            StatusCode::kFailedPrecondition);
}

TEST(LocalizerOptionsTest, ValidateNamesTheField) {
  LocalizerOptions o;
  o.kl.kernel_sigma = 0;
  EXPECT_EQ(o.Validate().context(), "kl.kernel_sigma");
  o = LocalizerOptions();
  o.kl.smoothing.heard_prior = -1;
  EXPECT_EQ(o.Validate().context(), "kl.smoothing.heard_prior");
  o = LocalizerOptions();
  o.kl.site_only_cap = -1;
  EXPECT_EQ(o.Validate().context(), "kl.site_only_cap");
  o.kl.site_only_cap = std::numeric_limits<double>::infinity();
  EXPECT_EQ(o.Validate().context(), "kl.site_only_cap");
  o = LocalizerOptions();
  o.horus.min_std_db = 0;
  EXPECT_EQ(o.Validate().context(), "horus.min_std_db");
  FingerprintMap bad;
  bad.sites.emplace_back();  // scans 0.
  EXPECT_EQ(Localizer::Create(bad).status().context(),
            "fingerprint map: sites[0]");
  EXPECT_EQ(*ParseMethod("wknn"), Method::kWeightedKnn);
  EXPECT_FALSE(ParseMethod("svm").ok());
}

TEST(LocalizerPlacesTest, PassagesOfOnePlaceAddUp) {
  // Two sites at x = 0 (two passages) and one at x = 10; a query that half
  // matches each passage of x = 0 must land there, not between.
  FingerprintMap map;
  map.access_points = {{testing::SyntheticApBssid(0), "", 0},
                       {testing::SyntheticApBssid(1), "", 0}};
  auto site = [&](double x, double rssi0, double rssi1) {
    Site s;
    s.position_m = {x, 0};
    s.scans = 10;
    for (uint32_t ap = 0; ap < 2; ++ap) {
      ApFingerprint fp;
      fp.ap = ap;
      fp.heard = 10;
      fp.snr_counts.assign(40, 0.0f);
      const double rssi = ap == 0 ? rssi0 : rssi1;
      fp.snr_counts[map.histogram.BinOf(rssi + 100)] = 10;
      fp.mean_rssi_dbm = rssi;
      fp.mean_snr_db = rssi + 100;
      s.aps.push_back(fp);
    }
    map.sites.push_back(s);
  };
  site(0, -50, -70);
  site(0, -56, -64);
  site(10, -60, -60);
  auto localizer = Localizer::Create(map);
  ASSERT_TRUE(localizer.ok()) << localizer.status();
  WifiScan scan;
  scan.readings = {{testing::SyntheticApBssid(0), "", 0, -53, {}},
                   {testing::SyntheticApBssid(1), "", 0, -67, {}}};
  auto loc = localizer->Locate({scan}, Method::kKl);
  ASSERT_TRUE(loc.ok());
  EXPECT_NEAR(loc->position_m.x(), 0, 0.5);
}

}  // namespace
}  // namespace rfs::fingerprint
