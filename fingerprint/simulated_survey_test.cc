// Fingerprint maps from the simulator's robot survey (its ground-truth
// trajectory), queried by the next-day walk of a person with a laptop:
// sim/ writes real bundles, read back through the bundle reader.
#include <gtest/gtest.h>

#include <cstdio>
#include <memory>

#include "core/testing/test_env.h"
#include "fingerprint/evaluation.h"
#include "fingerprint/localizer.h"
#include "fingerprint/map_builder.h"
#include "fingerprint/map_change.h"
#include "fingerprint/testing/datasets.h"
#include "fingerprint/testing/sim_survey.h"
#include "fingerprint/tracker.h"
#include "sim/world.h"

namespace rfs::fingerprint {
namespace {

using testing::SimulatedSurvey;

constexpr uint64_t kEnvironment = 7;

sim::SimulationOptions SurveyOptions(uint64_t seed) {
  sim::SimulationOptions o;
  o.world = "office";
  o.duration_s = 600;  // Covers the loop and M's eastern half, twice.
  o.seed = seed;
  o.environment_seed = kEnvironment;
  return o;
}

struct World {
  rfs::testing::TempDir tmp;
  SimulatedSurvey survey;
  SimulatedSurvey walk;
  FingerprintMap map;
  std::vector<LabelledQuery> corridor_queries;  // Walk windows, see below.
  size_t all_queries = 0;
};

// The robot's survey and the next-day walk in the same radio environment,
// simulated once for the binary (about 5 s).
const World& Shared() {
  static std::unique_ptr<World> w;
  if (w) return *w;
  w = std::make_unique<World>();
  auto survey = testing::SimulateSurvey(SurveyOptions(1), w->tmp.path());
  EXPECT_TRUE(survey.ok()) << survey.status();
  sim::SimulationOptions walk = SurveyOptions(2);
  walk.kind = sim::SurveyKind::kNextDayWalk;
  auto walked = testing::SimulateSurvey(walk, w->tmp.path());
  EXPECT_TRUE(walked.ok()) << walked.status();
  if (!survey.ok() || !walked.ok()) return *w;
  w->survey = std::move(*survey);
  w->walk = std::move(*walked);
  MapBuilderOptions mo;
  mo.floor = 3;
  auto map = BuildFingerprintMap(w->survey.truth, w->survey.scans, mo);
  EXPECT_TRUE(map.ok()) << map.status();
  w->map = map->map;
  // 3 s windows every 2 s of the walk; those in the corridors the robot
  // surveyed (within 1.5 m of its path, outside the hall) are asked.
  const auto world = sim::MakeWorld("office");
  const auto all = testing::WalkQueries(w->walk, 3, 2);
  w->all_queries = all.size();
  for (const LabelledQuery& q : all) {
    bool open = false;
    for (const sim::Region& r : world->open_spaces)
      open = open || r.Contains(q.position_m);
    if (!open && testing::DistanceToPath(w->survey.truth, q.position_m) < 1.5)
      w->corridor_queries.push_back(q);
  }
  return *w;
}

const ErrorStats& StatsOf(const Evaluation& e, Method m) {
  for (const MethodResult& r : e.methods) {
    if (r.method == m) return r.stats;
  }
  static const ErrorStats none;
  return none;
}

TEST(SimulatedSurveyTest, MapFromTheRobotsSurvey) {
  const World& w = Shared();
  ASSERT_FALSE(w.map.sites.empty());
  // 600 s at 0.23 m/s, minus the turns: 132 m of path, a site every metre,
  // about 10 scans (1 Hz, 10 s window) each; the office has 22 APs.
  EXPECT_NEAR(w.survey.summary.distance_m, 132.4, 1.0);
  EXPECT_EQ(w.map.sites.size(), 133u);
  EXPECT_EQ(w.map.access_points.size(), 22u);
  double scans = 0;
  for (const Site& s : w.map.sites) scans += s.scans;
  EXPECT_NEAR(scans / w.map.sites.size(), 9.95, 0.25);
}

TEST(SimulatedSurveyTest, NextDayWalkMedianUnderTwoMetresInTheCorridors) {
  const World& w = Shared();
  ASSERT_GT(w.corridor_queries.size(), 80u);
  auto localizer = Localizer::Create(w.map);
  ASSERT_TRUE(localizer.ok());
  auto eval = EvaluateQueries(*localizer, w.corridor_queries);
  ASSERT_TRUE(eval.ok()) << eval.status();
  std::printf("%zu of %zu walk windows in surveyed corridors\n%s",
              w.corridor_queries.size(),
              w.all_queries,
              eval->ToString().c_str());
  const ErrorStats& kl = StatsOf(*eval, Method::kKl);
  EXPECT_LT(kl.median_m, 2.0);
  // Measured: median 0.40 m, P90 0.90 m (the paper: 1 m and 2 m along
  // office corridors); every baseline is worse.
  EXPECT_NEAR(kl.median_m, 0.399, 0.05 * 0.399 + 0.02);
  EXPECT_NEAR(kl.p90_m, 0.897, 0.05 * 0.897 + 0.02);
  for (const MethodResult& r : eval->methods) {
    if (r.method != Method::kKl) {
      EXPECT_LT(kl.mean_m, r.stats.mean_m) << MethodName(r.method);
    }
  }
}

TEST(SimulatedSurveyTest, SingleScansInTheCorridors) {
  // The walk in 1 s windows cut to one scan each, in the same corridors:
  // KL's mean at or below every baseline's (its single-scan smoothing was
  // chosen on the development walks).
  const World& w = Shared();
  const auto world = sim::MakeWorld("office");
  std::vector<LabelledQuery> singles;
  for (const LabelledQuery& q :
       testing::OneScanEach(testing::WalkQueries(w.walk, 1, 1))) {
    bool open = false;
    for (const sim::Region& r : world->open_spaces)
      open = open || r.Contains(q.position_m);
    if (!open && testing::DistanceToPath(w.survey.truth, q.position_m) < 1.5)
      singles.push_back(q);
  }
  auto localizer = Localizer::Create(w.map);
  ASSERT_TRUE(localizer.ok());
  auto eval = EvaluateQueries(*localizer, singles);
  ASSERT_TRUE(eval.ok()) << eval.status();
  std::printf("%zu single scans in surveyed corridors\n%s",
              singles.size(),
              eval->ToString().c_str());
  // Measured: 147 scans, KL mean 0.591 m, median 0.555 m (Horus 0.618 m,
  // Sorensen 0.669 m).
  EXPECT_EQ(singles.size(), 147u);
  const ErrorStats& kl = StatsOf(*eval, Method::kKl);
  EXPECT_NEAR(kl.mean_m, 0.591, 0.05 * 0.591 + 0.02);
  EXPECT_NEAR(kl.median_m, 0.555, 0.05 * 0.555 + 0.02);
  for (const MethodResult& r : eval->methods) {
    if (r.method != Method::kKl) {
      EXPECT_LE(kl.mean_m, r.stats.mean_m) << MethodName(r.method);
    }
  }
}

TEST(SimulatedSurveyTest, RemovingAThirdOfTheApsFromTheQueries) {
  // Each third of the APs in turn (BSSID modulo 3), as if switched off since
  // the survey: KL's mean error moves from 0.463 m to 0.503 / 0.486 /
  // 0.457 m, within 50 %.
  const World& w = Shared();
  auto localizer = Localizer::Create(w.map);
  ASSERT_TRUE(localizer.ok());
  EvaluationOptions options;
  options.methods = {Method::kKl};
  auto full = EvaluateQueries(*localizer, w.corridor_queries, options);
  ASSERT_TRUE(full.ok());
  const double before = full->methods[0].stats.mean_m;
  EXPECT_NEAR(before, 0.463, 0.05 * 0.463 + 0.02);
  const double expected[] = {0.503, 0.486, 0.457};
  for (uint64_t phase = 0; phase < 3; ++phase) {
    std::vector<LabelledQuery> reduced = w.corridor_queries;
    for (LabelledQuery& q : reduced) {
      for (WifiScan& s : q.scans) {
        std::erase_if(s.readings, [&](const WifiReading& r) {
          return r.bssid.bits() % 3 == phase;
        });
      }
    }
    auto less = EvaluateQueries(*localizer, reduced, options);
    ASSERT_TRUE(less.ok());
    const double after = less->methods[0].stats.mean_m;
    std::printf(
        "third %d: KL mean error %.3f m with every AP, %.3f m without it\n",
        static_cast<int>(phase),
        before,
        after);
    EXPECT_LT(after, 1.5 * before) << phase;
    EXPECT_NEAR(after, expected[phase], 0.05 * expected[phase] + 0.02) << phase;
  }
}

TEST(SimulatedSurveyTest, SameInputsSameMapAndAnswers) {
  const World& w = Shared();
  MapBuilderOptions mo;
  mo.floor = 3;
  auto again = BuildFingerprintMap(w.survey.truth, w.survey.scans, mo);
  ASSERT_TRUE(again.ok());
  ASSERT_EQ(again->map.sites.size(), w.map.sites.size());
  for (size_t s = 0; s < w.map.sites.size(); ++s) {
    EXPECT_EQ(again->map.sites[s].position_m, w.map.sites[s].position_m);
    ASSERT_EQ(again->map.sites[s].aps.size(), w.map.sites[s].aps.size());
    for (size_t a = 0; a < w.map.sites[s].aps.size(); ++a)
      EXPECT_EQ(again->map.sites[s].aps[a].snr_counts,
                w.map.sites[s].aps[a].snr_counts);
  }
  auto l1 = Localizer::Create(w.map);
  auto l2 = Localizer::Create(again->map);
  for (size_t i = 0; i < w.corridor_queries.size(); i += 7) {
    EXPECT_EQ(l1->Locate(w.corridor_queries[i].scans, Method::kKl)->position_m,
              l2->Locate(w.corridor_queries[i].scans, Method::kKl)->position_m);
  }
}

TEST(SimulatedSurveyTest, ChangedRadioEnvironmentIsReported) {
  // A re-survey a month later with one AP moved 8 m, then one switched off.
  const World& w = Shared();
  for (sim::ApChange change : {sim::ApChange::kMoved, sim::ApChange::kOff}) {
    sim::SimulationOptions o = SurveyOptions(3);
    o.duration_s = 360;  // One lap of the loop is enough to compare.
    o.ap_change = change;
    o.start_time = o.start_time + Duration::FromSeconds(30 * 86400.0);
    auto resurvey = testing::SimulateSurvey(o, w.tmp.path());
    ASSERT_TRUE(resurvey.ok()) << resurvey.status();
    ASSERT_TRUE(resurvey->summary.changed_bssid.has_value());
    MapBuilderOptions mo;
    mo.floor = 3;
    auto map = BuildFingerprintMap(resurvey->truth, resurvey->scans, mo);
    ASSERT_TRUE(map.ok());
    auto report = CompareMaps(w.map, map->map);
    ASSERT_TRUE(report.ok()) << report.status();
    std::printf("%s: %s\n",
                resurvey->summary.change_description.c_str(),
                report->ToString().c_str());
    ASSERT_EQ(report->changes.size(), 1u) << report->ToString();
    EXPECT_EQ(report->changes[0].bssid, *resurvey->summary.changed_bssid);
    EXPECT_EQ(report->changes[0].kind,
              change == sim::ApChange::kOff ? ApChangeKind::kVanished
                                            : ApChangeKind::kShifted);

    // Combined by age, the newer survey weighs twice the older (a 30-day
    // half-life): the walk (made in the unchanged environment) is still
    // located as well as with the old map alone, within 25 %.
    auto combined = CombineMaps({w.map, map->map});
    ASSERT_TRUE(combined.ok()) << combined.status();
    EXPECT_GT(combined->summary.pooled_sites, 0);
    auto alone = Localizer::Create(w.map);
    auto both = Localizer::Create(combined->map);
    EvaluationOptions eo;
    eo.methods = {Method::kKl};
    auto a = EvaluateQueries(*alone, w.corridor_queries, eo);
    auto b = EvaluateQueries(*both, w.corridor_queries, eo);
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_LT(b->methods[0].stats.mean_m, 1.25 * a->methods[0].stats.mean_m);
  }
}

TEST(SimulatedSurveyTest, TrackingTheWalk) {
  // One-scan windows every second along the whole surveyed part of the
  // walk, located alone and tracked.
  const World& w = Shared();
  auto localizer = Localizer::Create(w.map);
  auto tracker = Tracker::Create(*localizer);
  ASSERT_TRUE(tracker.ok());
  const auto queries = testing::WalkQueries(w.walk, 1, 1);
  double alone = 0, tracked = 0;
  int n = 0;
  for (const LabelledQuery& q : queries) {
    auto b = tracker->Update(q.scans);
    ASSERT_TRUE(b.ok()) << b.status();
    if (testing::DistanceToPath(w.survey.truth, q.position_m) > 1.5) continue;
    auto a = localizer->Locate(q.scans, Method::kKl);
    alone += (a->position_m - q.position_m).norm();
    tracked += (b->position_m - q.position_m).norm();
    ++n;
  }
  std::printf("walk, one scan a second: %.3f m alone, %.3f m tracked (%d)\n",
              alone / n,
              tracked / n,
              n);
  EXPECT_LT(tracked, 1.1 * alone);
}

}  // namespace
}  // namespace rfs::fingerprint
