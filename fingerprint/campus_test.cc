// The simulated campus (sim "campus": three buildings of 4, 3 and 4 floors):
// a map from the robot's survey of every floor, combined into one campus
// map, queried by next-day walks through every building and floor, scanned
// by five phone models nobody calibrated. The test walks' seeds (21) differ
// from the development walk's (101) that the parameters were chosen on.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>

#include "core/testing/test_env.h"
#include "fingerprint/evaluation.h"
#include "fingerprint/localizer.h"
#include "fingerprint/testing/datasets.h"
#include "fingerprint/testing/sim_survey.h"
#include "sim/radio.h"

namespace rfs::fingerprint {
namespace {

constexpr uint64_t kEnvironment = 7;
constexpr uint64_t kTestWalk = 21;

struct CampusData {
  rfs::testing::TempDir tmp;
  FingerprintMap map;
  // Per phone: the walk's 3 s windows every 2 s within 2 m of a site of
  // their floor (a map says nothing of the stairwells and the atrium's
  // hall the robot never drove), in order, named by the phone.
  std::vector<std::vector<LabelledQuery>> walks;
  std::vector<sim::PhoneModel> phones;
  size_t all_windows = 0;
};

const CampusData& Shared() {
  static std::unique_ptr<CampusData> d;
  if (d) return *d;
  d = std::make_unique<CampusData>();
  auto map = testing::SimulateCampusMap(kEnvironment, 1, 520, d->tmp.path());
  EXPECT_TRUE(map.ok()) << map.status();
  if (!map.ok()) return *d;
  d->map = std::move(*map);
  d->phones = sim::PhoneCatalogue();
  for (const sim::PhoneModel& phone : d->phones) {
    auto queries = testing::CampusWalkQueries(d->map,
                                              phone,
                                              kTestWalk,
                                              kEnvironment,
                                              900,
                                              3,
                                              2,
                                              2,
                                              d->tmp.path(),
                                              &d->all_windows);
    EXPECT_TRUE(queries.ok()) << queries.status();
    if (!queries.ok()) return *d;
    d->walks.push_back(std::move(*queries));
  }
  return *d;
}

const MethodResult& ResultOf(const Evaluation& e, Method m) {
  for (const MethodResult& r : e.methods) {
    if (r.method == m) return r;
  }
  static const MethodResult none;
  ADD_FAILURE() << "no " << MethodName(m);
  return none;
}

// Mean error of a device's queries after its first `skip`.
double MeanAfter(const MethodResult& r, size_t skip) {
  double sum = 0;
  int n = 0;
  for (size_t i = skip; i < r.query_errors_m.size(); ++i) {
    if (std::isnan(r.query_errors_m[i])) continue;
    sum += r.query_errors_m[i];
    ++n;
  }
  return sum / n;
}

// One map of eleven floors in three buildings, and the test walks of the
// five phones, each calibrated online (one test: the campus takes 10 s to
// simulate, and every test of the binary runs in its own process).
TEST(CampusTest, NextDayWalksWithFivePhonesCalibratedOnline) {
  const CampusData& d = Shared();
  ASSERT_FALSE(d.map.sites.empty());
  EXPECT_EQ(d.map.buildings, (std::vector<std::string>{"A", "B", "C"}));
  std::set<std::pair<int, int>> levels;
  for (const Site& s : d.map.sites) levels.insert({*s.building, *s.floor});
  EXPECT_EQ(levels.size(), 11u);
  // Every scan is a fingerprint of its survey's level; all but those of
  // the robot's turns on the spot (more than 5 s from every site) are tied
  // to a site.
  size_t tied = 0;
  for (const ScanFingerprint& f : d.map.scans) {
    ASSERT_TRUE(f.building && f.floor);
    if (f.site < 0) continue;
    ++tied;
    EXPECT_EQ(f.building, d.map.sites[f.site].building);
    EXPECT_EQ(f.floor, d.map.sites[f.site].floor);
  }
  EXPECT_GT(tied, 0.95 * d.map.scans.size());
  std::printf("campus map: %zu sites, %zu scans, %zu APs\n",
              d.map.sites.size(),
              d.map.scans.size(),
              d.map.access_points.size());

  ASSERT_EQ(d.walks.size(), 5u);
  auto localizer = Localizer::Create(d.map);
  ASSERT_TRUE(localizer.ok());
  // The reference: the phone whose levels are the survey scanner's, as it
  // is; then every phone, each learning its levels from its own queries.
  EvaluationOptions as_is;
  auto reference = EvaluateQueries(*localizer, d.walks[0], as_is);
  ASSERT_TRUE(reference.ok()) << reference.status();
  std::printf("%s as is, %zu of %zu windows\n%s",
              d.phones[0].name.c_str(),
              d.walks[0].size(),
              d.all_windows,
              reference->ToString().c_str());
  EvaluationOptions calibrated;
  calibrated.device_levels = EvaluationOptions::DeviceLevels::kCalibrate;
  std::vector<LabelledQuery> all;
  for (const auto& w : d.walks) all.insert(all.end(), w.begin(), w.end());
  auto eval = EvaluateQueries(*localizer, all, calibrated);
  ASSERT_TRUE(eval.ok()) << eval.status();
  std::printf("five phones calibrated online, %zu windows\n%s",
              all.size(),
              eval->ToString().c_str());
  const ErrorStats& kl = ResultOf(*eval, Method::kKl).stats;
  EXPECT_EQ(*kl.building_accuracy, 1.0);
  EXPECT_GE(*kl.floor_accuracy, 0.99);
  EXPECT_LT(kl.median_m, 2.0);
  // Measured: mean 0.590 m, median 0.544 m, P90 1.055 m (Horus 0.666 /
  // 1.216 m, Sorensen 0.670 / 1.238 m); phone-a as it is 0.577 m.
  EXPECT_NEAR(kl.mean_m, 0.590, 0.05 * 0.590 + 0.02);
  EXPECT_NEAR(kl.median_m, 0.544, 0.05 * 0.544 + 0.02);
  EXPECT_NEAR(kl.p90_m, 1.055, 0.05 * 1.055 + 0.02);
  EXPECT_NEAR(ResultOf(*reference, Method::kKl).stats.mean_m,
              0.577,
              0.05 * 0.577 + 0.02);
  for (const MethodResult& r : eval->methods) {
    EXPECT_EQ(*r.stats.building_accuracy, 1.0) << MethodName(r.method);
    if (r.method == Method::kKl) continue;
    EXPECT_LE(kl.mean_m, r.stats.mean_m) << MethodName(r.method);
    EXPECT_LE(kl.p90_m, r.stats.p90_m) << MethodName(r.method);
  }
}

TEST(CampusTest, TwentyQueriesCalibrateEachPhone) {
  const CampusData& d = Shared();
  ASSERT_EQ(d.walks.size(), 5u);
  auto localizer = Localizer::Create(d.map);
  ASSERT_TRUE(localizer.ok());
  EvaluationOptions kl_only;
  kl_only.methods = {Method::kKl};
  auto reference = EvaluateQueries(*localizer, d.walks[0], kl_only);
  ASSERT_TRUE(reference.ok());
  const double calibrated_phone = MeanAfter(reference->methods[0], 20);
  kl_only.device_levels = EvaluationOptions::DeviceLevels::kCalibrate;
  // Measured, calibrated online: 0.562, 0.546, 0.591, 0.560, 0.578 m.
  const double measured[] = {0.562, 0.546, 0.591, 0.560, 0.578};
  for (size_t p = 0; p < d.phones.size(); ++p) {
    EvaluationOptions raw = kl_only;
    raw.device_levels = EvaluationOptions::DeviceLevels::kAsIs;
    auto before = EvaluateQueries(*localizer, d.walks[p], raw);
    auto after = EvaluateQueries(*localizer, d.walks[p], kl_only);
    ASSERT_TRUE(before.ok() && after.ok());
    const double b = MeanAfter(before->methods[0], 20);
    const double a = MeanAfter(after->methods[0], 20);
    std::printf(
        "%s: KL mean after 20 queries %.3f m as is, %.3f m "
        "calibrated online (%.2f x the calibrated phone's)\n",
        d.phones[p].name.c_str(),
        b,
        a,
        a / calibrated_phone);
    EXPECT_LT(a, 1.1 * calibrated_phone) << d.phones[p].name;
    EXPECT_NEAR(a, measured[p], 0.05 * measured[p] + 0.02) << d.phones[p].name;
    // Uncalibrated, every phone but the reference is far off.
    if (p > 0) {
      EXPECT_GT(b, 1.5 * calibrated_phone) << d.phones[p].name;
    }
  }
}

TEST(CampusTest, SingleScansOfTheWalks) {
  // The test walks again in 1 s windows cut to one scan each (a phone that
  // sends one scan), every phone calibrated online: KL's mean at or below
  // every baseline's (its single-scan smoothing was chosen on the
  // development walk, 101).
  const CampusData& d = Shared();
  ASSERT_FALSE(d.map.sites.empty());
  std::vector<LabelledQuery> singles;
  for (const sim::PhoneModel& phone : d.phones) {
    auto windows = testing::CampusWalkQueries(
        d.map, phone, kTestWalk, kEnvironment, 900, 1, 1, 2, d.tmp.path());
    ASSERT_TRUE(windows.ok()) << windows.status();
    for (LabelledQuery& q : testing::OneScanEach(*windows))
      singles.push_back(std::move(q));
  }
  auto localizer = Localizer::Create(d.map);
  ASSERT_TRUE(localizer.ok());
  EvaluationOptions calibrated;
  calibrated.device_levels = EvaluationOptions::DeviceLevels::kCalibrate;
  auto eval = EvaluateQueries(*localizer, singles, calibrated);
  ASSERT_TRUE(eval.ok()) << eval.status();
  std::printf("single scans of five phones calibrated online, %zu\n%s",
              singles.size(),
              eval->ToString().c_str());
  // Measured: 2,745 scans; KL mean 0.670 m, median 0.600 m, floor hit
  // 0.998 (Horus 0.732 m, Sorensen 0.763 m).
  EXPECT_NEAR(singles.size(), 2745u, 30u);
  const ErrorStats& kl = ResultOf(*eval, Method::kKl).stats;
  EXPECT_NEAR(kl.mean_m, 0.670, 0.05 * 0.670 + 0.02);
  EXPECT_NEAR(kl.median_m, 0.600, 0.05 * 0.600 + 0.02);
  EXPECT_EQ(*kl.building_accuracy, 1.0);
  EXPECT_GE(*kl.floor_accuracy, 0.99);
  for (const MethodResult& r : eval->methods) {
    if (r.method != Method::kKl) {
      EXPECT_LE(kl.mean_m, r.stats.mean_m) << MethodName(r.method);
    }
  }
}

}  // namespace
}  // namespace rfs::fingerprint
