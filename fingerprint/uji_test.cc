// The fingerprint methods on the real UJI long-term library data (month 01,
// ../shared/data/wifi-uji-lib), read through `rfsurvey import uji-lib`'s
// importer. Two protocols (the issue's): (a) fingerprints from sets 1-10,
// queries every visit (6 scans) of sets 11-15; (b) leave one point out over
// all 15 sets. Each method's figures are asserted with a tolerance so that a
// regression fails; docs/algorithms.md has the table.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <memory>

#include "core/testing/test_env.h"
#include "fingerprint/evaluation.h"
#include "fingerprint/localizer.h"
#include "fingerprint/map_builder.h"
#include "fingerprint/testing/datasets.h"

namespace rfs::fingerprint {
namespace {

constexpr const char* kTrain = "trn0*,trn10*";
constexpr const char* kTest = "trn1[1-5]*";

struct Uji {
  std::vector<testing::DatasetSetData> sets;
  std::string summary;
  std::vector<EvaluationOptions::ReferencePoint> points;
};

// Imported once for the whole binary (about 1 s).
const Uji* LoadOnce(const std::filesystem::path& dir) {
  static std::unique_ptr<Uji> uji;
  static bool tried = false;
  if (!tried) {
    tried = true;
    static rfs::testing::TempDir tmp;
    auto sets = testing::LoadUjiLib(dir, tmp.path(), nullptr);
    if (sets.ok()) {
      uji = std::make_unique<Uji>();
      uji->sets = std::move(*sets);
      uji->points =
          testing::ReferencePointsOf(testing::WindowsOf(uji->sets, "*"));
    } else {
      ADD_FAILURE() << sets.status();
    }
  }
  return uji.get();
}

#define RFS_LOAD_UJI(var)                        \
  RFS_REQUIRE_DATASET(uji_dir_, "wifi-uji-lib"); \
  const Uji* var = LoadOnce(uji_dir_);           \
  ASSERT_NE(var, nullptr)

struct Expected {
  Method method;
  double mean_m, median_m, p90_m, exact;
};

const ErrorStats& StatsOf(const Evaluation& e, Method m) {
  for (const MethodResult& r : e.methods) {
    if (r.method == m) return r.stats;
  }
  static const ErrorStats none;
  ADD_FAILURE() << "no " << MethodName(m);
  return none;
}

// Prints the table and checks every figure: errors within 5 % + 2 cm, rates
// within 2 points.
void ExpectFigures(const Evaluation& eval,
                   const std::vector<Expected>& expected,
                   const char* what) {
  std::printf("%s\n%s", what, eval.ToString().c_str());
  for (const Expected& x : expected) {
    const ErrorStats& s = StatsOf(eval, x.method);
    const char* m = MethodName(x.method).data();
    EXPECT_NEAR(s.mean_m, x.mean_m, 0.05 * x.mean_m + 0.02) << m << " mean";
    EXPECT_NEAR(s.median_m, x.median_m, 0.05 * x.median_m + 0.02)
        << m << " median";
    EXPECT_NEAR(s.p90_m, x.p90_m, 0.05 * x.p90_m + 0.02) << m << " p90";
    EXPECT_NEAR(s.exact_point_rate, x.exact, 0.02) << m << " exact";
    EXPECT_EQ(s.failed, 0) << m;
  }
}

double BestBaseline(const Evaluation& e,
                    double ErrorStats::*field,
                    bool lower_is_better) {
  double best = lower_is_better ? 1e9 : -1e9;
  for (const MethodResult& r : e.methods) {
    if (r.method == Method::kKl) continue;
    const double v = r.stats.*field;
    best = lower_is_better ? std::min(best, v) : std::max(best, v);
  }
  return best;
}

// A third of the APs, those whose BSSID's 48 bits are `phase` modulo 3:
// the APs the robustness tests switch off.
bool InTheThird(const WifiReading& r, int phase) {
  return r.bssid.bits() % 3 == static_cast<uint64_t>(phase);
}

// What a protocol does to the fingerprints' scans before the map is built.
enum class MapEdit {
  kNone,
  kPoolVisits,     // One site per point: both visits' scans together.
  kWithoutAThird,  // The map never heard the third (InTheThird).
};

// The localiser of the fingerprints from the `train` sets.
StatusOr<Localizer> LocalizerOf(const Uji& uji,
                                const std::string& train,
                                const LocalizerOptions& options = {},
                                MapEdit edit = MapEdit::kNone,
                                int phase = 0) {
  std::vector<ReferenceScan> scans = testing::ScansOf(uji.sets, train);
  for (ReferenceScan& s : scans) {
    if (edit == MapEdit::kPoolVisits) s.passage = 0;
    if (edit == MapEdit::kWithoutAThird) {
      std::erase_if(s.scan.readings,
                    [&](const WifiReading& r) { return InTheThird(r, phase); });
    }
  }
  RFS_ASSIGN_OR_RETURN(MapBuildResult map, BuildReferenceMap(scans));
  return Localizer::Create(std::move(map.map), options);
}

StatusOr<Evaluation> Evaluate(const Uji& uji,
                              const Localizer& localizer,
                              const std::vector<LabelledQuery>& queries,
                              bool leave_one_out) {
  EvaluationOptions eo;
  eo.reference_points = uji.points;
  eo.leave_one_out = leave_one_out;
  return EvaluateQueries(localizer, queries, eo);
}

StatusOr<Evaluation> RunProtocol(const Uji& uji,
                                 const std::string& train,
                                 const std::vector<LabelledQuery>& queries,
                                 bool leave_one_out,
                                 const LocalizerOptions& options = {},
                                 MapEdit edit = MapEdit::kNone,
                                 int phase = 0) {
  RFS_ASSIGN_OR_RETURN(Localizer localizer,
                       LocalizerOf(uji, train, options, edit, phase));
  return Evaluate(uji, localizer, queries, leave_one_out);
}

TEST(UjiLibImportTest, FifteenSetsOfVisitsAndTheFloorZeroBlockCorrected) {
  RFS_REQUIRE_DATASET(dir, "wifi-uji-lib");
  rfs::testing::TempDir tmp;
  std::string summary;
  auto sets = testing::LoadUjiLib(dir, tmp.path(), &summary);
  ASSERT_TRUE(sets.ok()) << sets.status();
  ASSERT_EQ(sets->size(), 15u);
  for (const auto& set : *sets) {
    EXPECT_EQ(set.scans.size(), 576u) << set.name;
    // 48 points x 2 visits of 6 consecutive scans.
    ASSERT_EQ(set.windows.size(), 96u) << set.name;
    std::map<std::tuple<double, double, int>, int> visits;
    for (const LabelledQuery& w : set.windows) {
      EXPECT_EQ(w.scans.size(), 6u) << w.label;
      ++visits[{w.position_m.x(), w.position_m.y(), *w.floor}];
    }
    EXPECT_EQ(visits.size(), 48u) << set.name;
    for (const auto& [point, n] : visits) EXPECT_EQ(n, 2) << set.name;
  }
  EXPECT_EQ((*sets)[0].name, "trn01-m01");
  // The importer reports trn14's block on floor 0 and where it moved it.
  EXPECT_NE(summary.find("trn14-m01 rows 1-6: (12.914, 16.700) floor 0 -> "
                         "(12.914, 29.217) floor 3 (point id 1)"),
            std::string::npos)
      << summary;
  EXPECT_NE(summary.find("Nothing was skipped"), std::string::npos);
}

TEST(UjiLibTest, CorrectedBlockIsLocatedWhereTheOtherSetsPutIt) {
  // The other 14 sets' fingerprints place trn14's first block (reported on
  // floor 0 at y = 16.700) at (12.914, 29.217) on floor 3, the importer's
  // correction, and 12.5 m from the position the block carried.
  RFS_LOAD_UJI(uji);
  auto map = BuildReferenceMap(
      testing::ScansOf(uji->sets, "trn0*,trn10*,trn11*,trn12*,trn13*,trn15*"));
  ASSERT_TRUE(map.ok());
  auto localizer = Localizer::Create(map->map);
  const LabelledQuery block = testing::WindowsOf(uji->sets, "trn14*")[0];
  EXPECT_NEAR(block.position_m.y(), 29.21654402, 1e-6);
  EXPECT_EQ(block.floor, 3);
  for (Method m : {Method::kKl, Method::kHorus}) {
    auto loc = localizer->Locate(block.scans, m);
    ASSERT_TRUE(loc.ok());
    EXPECT_EQ(loc->floor, 3) << MethodName(m);
    EXPECT_LT(
        (loc->position_m - Eigen::Vector2d(12.91385188, 29.21654402)).norm(),
        0.5)
        << MethodName(m);
  }
}

TEST(UjiLibTest, ProtocolA_TrainSets1To10_QueryEveryVisitOf11To15) {
  RFS_LOAD_UJI(uji);
  const auto queries = testing::WindowsOf(uji->sets, kTest);
  ASSERT_EQ(queries.size(), 480u);
  auto eval = RunProtocol(*uji, kTrain, queries, false);
  ASSERT_TRUE(eval.ok()) << eval.status();
  ExpectFigures(*eval,
                {{Method::kKl, 0.252, 0.010, 0.659, 0.938},
                 {Method::kKnn, 1.673, 1.580, 2.986, 0.581},
                 {Method::kWeightedKnn, 1.550, 1.493, 2.861, 0.583},
                 {Method::kHorus, 0.262, 0.000, 0.000, 0.912}},
                "protocol (a)");
  const ErrorStats& kl = StatsOf(*eval, Method::kKl);
  EXPECT_LE(kl.mean_m, BestBaseline(*eval, &ErrorStats::mean_m, true));
  EXPECT_GE(kl.exact_point_rate,
            BestBaseline(*eval, &ErrorStats::exact_point_rate, false));
  for (const MethodResult& r : eval->methods)
    EXPECT_GE(*r.stats.floor_accuracy, 0.99) << MethodName(r.method);
}

TEST(UjiLibTest, ProtocolB_LeaveOnePointOut) {
  RFS_LOAD_UJI(uji);
  const auto queries = testing::WindowsOf(uji->sets, "*");
  ASSERT_EQ(queries.size(), 1440u);
  auto eval = RunProtocol(*uji, "*", queries, true);
  ASSERT_TRUE(eval.ok()) << eval.status();
  ExpectFigures(*eval,
                {{Method::kKl, 2.698, 1.789, 4.390, 0.052},
                 {Method::kKnn, 2.778, 2.926, 4.549, 0.240},
                 {Method::kWeightedKnn, 2.714, 2.832, 4.513, 0.256},
                 {Method::kHorus, 3.108, 1.788, 4.740, 0.000}},
                "protocol (b)");
  // KL has the lowest mean error. It does not reach kNN's exact-point rate
  // here: kNN's equal-weight mean of the neighbours on both sides of the
  // left-out point lands on it; KL's kernel (sigma 3 nats) keeps to the
  // best neighbour (docs/algorithms.md has the trade-off).
  const ErrorStats& kl = StatsOf(*eval, Method::kKl);
  EXPECT_LE(kl.mean_m, BestBaseline(*eval, &ErrorStats::mean_m, true));
  // Its exact-point rate no lower than before the campus work (75 of the
  // 1440 queries at their own point; the two-point tolerance above would let
  // 29 of them go).
  EXPECT_GE(std::lround(kl.exact_point_rate * queries.size()), 74);
}

TEST(UjiLibTest, SingleScanQueries) {
  // A phone that sends one scan: protocol (a) with each scan of each visit
  // as its own query.
  RFS_LOAD_UJI(uji);
  const auto queries =
      testing::SingleScans(testing::WindowsOf(uji->sets, kTest));
  ASSERT_EQ(queries.size(), 2880u);
  auto eval = RunProtocol(*uji, kTrain, queries, false);
  ASSERT_TRUE(eval.ok()) << eval.status();
  // KL smooths a single scan by KlOptions::single_scan_smoothing (chosen on
  // the development splits): 0.836 m with a window's rule.
  ExpectFigures(*eval,
                {{Method::kKl, 0.605, 0.057, 1.780, 0.835},
                 {Method::kHorus, 0.746, 0.000, 3.576, 0.788},
                 {Method::kSorensen, 1.456, 0.948, 3.584, 0.637}},
                "protocol (a), single scans");
  // At or below the best baseline.
  const double best = BestBaseline(*eval, &ErrorStats::mean_m, true);
  EXPECT_LE(StatsOf(*eval, Method::kKl).mean_m, best);
}

TEST(UjiLibTest, PhonesCalibratedOnlineFromTheirQueries) {
  // Month 01 was recorded with one phone (a Galaxy S3), so the other phone
  // models are emulated on its real scans: protocol (a)'s queries read
  // through each simulated phone's transfer (sim::PhoneCatalogue: offset,
  // gain about -60 dBm, detection threshold), in the order the five test
  // sets were taken. KL's mean error after a device's first 20 queries, as
  // they are and with the device learning its levels from its own queries,
  // against a calibrated phone that hears what it hears (the S3 with the
  // phone's threshold in the S3's levels: what a phone cannot hear, no
  // calibration brings back).
  RFS_LOAD_UJI(uji);
  auto localizer = LocalizerOf(*uji, kTrain, {}, MapEdit::kNone, 0);
  ASSERT_TRUE(localizer.ok());
  const auto queries = testing::WindowsOf(uji->sets, kTest);
  EvaluationOptions eo;
  eo.reference_points = uji->points;
  eo.methods = {Method::kKl};
  auto mean_after = [&](const std::vector<LabelledQuery>& read,
                        EvaluationOptions::DeviceLevels levels) {
    EvaluationOptions o = eo;
    o.device_levels = levels;
    auto e = EvaluateQueries(*localizer, read, o);
    EXPECT_TRUE(e.ok()) << e.status();
    double sum = 0;
    int n = 0;
    const auto& errors = e->methods[0].query_errors_m;
    for (size_t i = 20; i < errors.size(); ++i) {
      if (std::isnan(errors[i])) continue;  // No AP the map knows.
      sum += errors[i];
      ++n;
    }
    return sum / n;
  };
  // The queries as a phone reads them.
  auto through = [&](double offset, double gain, double threshold) {
    return testing::ThroughPhone(queries, {"", offset, gain, threshold});
  };
  using Levels = EvaluationOptions::DeviceLevels;
  struct Phone {
    const char* name;
    double offset, gain, threshold;
    double reference, as_is, calibrated;  // Measured.
  };
  const Phone phones[] = {{"phone-b", -8, 1.0, -90, 2.124, 3.739, 1.378},
                          {"phone-c", 6, 1.05, -94, 0.255, 1.449, 0.247},
                          {"phone-d", -3, 1.2, -88, 2.561, 3.325, 1.514},
                          {"phone-e", -10, 0.9, -85, 3.256, 4.413, 2.126}};
  // The survey's own phone: calibrating it online must not cost it (its
  // levels are the map's, less the days' drift). Measured 0.255 m as it
  // is, 0.249 m calibrated online (0.375 m when the offset came from the
  // best site's pairs above the query's weakest reading: +0.6 to +2.3 dB).
  const double s3 = mean_after(queries, Levels::kAsIs);
  const double s3_online = mean_after(queries, Levels::kCalibrate);
  std::printf(
      "S3: KL mean after 20 queries %.3f m as it is, %.3f m "
      "calibrated online\n",
      s3,
      s3_online);
  EXPECT_NEAR(s3_online, 0.249, 0.05 * 0.249 + 0.02);
  EXPECT_LT(s3_online, 1.1 * s3);
  for (const Phone& p : phones) {
    // What the phone hears, in the S3's levels.
    const double s3_threshold = (p.threshold + 60 - p.offset) / p.gain - 60;
    const auto hears = through(0, 1, s3_threshold);
    const double reference = mean_after(hears, Levels::kAsIs);
    // The same with its floor known (a site's AP below it no evidence), as
    // a calibration tells KL: the phones that hear less gain by it.
    double sum = 0;
    int n = 0;
    LocateOptions known;
    known.correction = LevelCorrection{0, 1, s3_threshold};
    for (size_t i = 20; i < hears.size(); ++i) {
      auto loc = localizer->Locate(hears[i].scans, Method::kKl, known);
      if (!loc.ok()) continue;
      sum += (loc->position_m - hears[i].position_m).norm();
      ++n;
    }
    const double known_floor = sum / n;
    const auto read = through(p.offset, p.gain, p.threshold);
    const double a = mean_after(read, Levels::kAsIs);
    const double c = mean_after(read, Levels::kCalibrate);
    std::printf(
        "%s: calibrated %.3f m (floor known %.3f m); as it is %.3f m, "
        "calibrated online %.3f m (%.2f x, %.2f x)\n",
        p.name,
        reference,
        known_floor,
        a,
        c,
        c / reference,
        c / known_floor);
    EXPECT_NEAR(reference, p.reference, 0.05 * p.reference + 0.02) << p.name;
    EXPECT_NEAR(a, p.as_is, 0.05 * p.as_is + 0.02) << p.name;
    EXPECT_NEAR(c, p.calibrated, 0.05 * p.calibrated + 0.02) << p.name;
    // The target: within 10 % of a calibrated phone's.
    EXPECT_LT(c, 1.1 * reference) << p.name;
    EXPECT_LT(c, 1.1 * known_floor) << p.name;
  }
}

// Drops the readings of a third of the APs (InTheThird) from the queries, as
// if they had been switched off since the survey; returns the share of the
// readings removed.
double RemoveAThird(std::vector<LabelledQuery>& queries, int phase) {
  size_t kept = 0, removed = 0;
  for (LabelledQuery& q : queries) {
    for (WifiScan& s : q.scans) {
      std::erase_if(s.readings, [&](const WifiReading& r) {
        const bool drop = InTheThird(r, phase);
        (drop ? removed : kept) += 1;
        return drop;
      });
    }
  }
  return static_cast<double>(removed) / (kept + removed);
}

// Each of the three thirds of the APs in turn. Measured (metres, KL's mean
// error): without the third in the queries; the same with site_only_cap 0
// (no bound on what an AP the site heard and the query lacks costs); with a
// map that never heard the third either.
struct ThirdFigures {
  int phase;
  double share;  // Of the query readings removed, protocol (a).
  double b_after, a_after, a_unbounded, a_floor;
};
constexpr ThirdFigures kThirds[] = {
    {0, 0.28, 2.666, 0.481, 0.538, 0.423},
    {1, 0.37, 2.821, 0.557, 0.650, 0.416},
    {2, 0.35, 2.797, 0.587, 0.740, 0.419},
};

TEST(UjiLibTest, RemovingAThirdOfTheApsFromTheQueries) {
  RFS_LOAD_UJI(uji);
  const auto b_queries = testing::WindowsOf(uji->sets, "*");
  const auto a_queries = testing::WindowsOf(uji->sets, kTest);
  // One map per protocol; the queries change.
  auto b_localizer = LocalizerOf(*uji, "*");
  auto a_localizer = LocalizerOf(*uji, kTrain);
  ASSERT_TRUE(b_localizer.ok() && a_localizer.ok());
  LocalizerOptions unbounded;
  unbounded.kl.site_only_cap = 0;
  auto a_unbounded_localizer = Localizer::Create(a_localizer->map(), unbounded);
  ASSERT_TRUE(a_unbounded_localizer.ok());
  auto b_full = Evaluate(*uji, *b_localizer, b_queries, true);
  auto a_full = Evaluate(*uji, *a_localizer, a_queries, false);
  ASSERT_TRUE(b_full.ok() && a_full.ok());
  const double b_before = StatsOf(*b_full, Method::kKl).mean_m;
  const double a_before = StatsOf(*a_full, Method::kKl).mean_m;
  for (const ThirdFigures& x : kThirds) {
    SCOPED_TRACE(x.phase);
    // Protocol (b), queries between the fingerprints: the target (under
    // 50 % more mean error) is met for every third, -1 to +5 %.
    auto queries = b_queries;
    RemoveAThird(queries, x.phase);
    auto b = Evaluate(*uji, *b_localizer, queries, true);
    ASSERT_TRUE(b.ok());
    const double b_after = StatsOf(*b, Method::kKl).mean_m;
    EXPECT_LT(b_after, 1.5 * b_before);
    EXPECT_NEAR(b_after, x.b_after, 0.05 * x.b_after + 0.02);

    // Protocol (a), queries at the fingerprints: +91 to +133 %. Each missing
    // AP is one the right site hears and the query lacks; the bound makes
    // it cost at most 3 nats (without it: +113 to +194 %).
    queries = a_queries;
    EXPECT_NEAR(RemoveAThird(queries, x.phase), x.share, 0.02);
    auto a = Evaluate(*uji, *a_localizer, queries, false);
    auto a_plain = Evaluate(*uji, *a_unbounded_localizer, queries, false);
    // The information floor: a map that never heard the third either, so
    // that nothing is one-sided. No treatment of the missing APs can beat
    // it, and it is itself 65-68 % above the full figure: under 50 % is out
    // of reach on (a). Horus, which ignores the APs a site hears and a
    // query lacks, sits on its floor.
    auto floor = RunProtocol(
        *uji, kTrain, queries, false, {}, MapEdit::kWithoutAThird, x.phase);
    ASSERT_TRUE(a.ok() && a_plain.ok() && floor.ok());
    const double a_after = StatsOf(*a, Method::kKl).mean_m;
    const double a_unbounded = StatsOf(*a_plain, Method::kKl).mean_m;
    const double a_floor = StatsOf(*floor, Method::kKl).mean_m;
    std::printf(
        "third %d: (b) KL %.3f -> %.3f m; (a) KL %.3f -> %.3f m (unbounded "
        "%.3f m, floor %.3f m)\n",
        x.phase,
        b_before,
        b_after,
        a_before,
        a_after,
        a_unbounded,
        a_floor);
    EXPECT_NEAR(a_after, x.a_after, 0.05 * x.a_after + 0.02);
    // No worse than before the campus work, whose figures these are.
    EXPECT_LE(a_after, 1.01 * x.a_after);
    EXPECT_NEAR(a_unbounded, x.a_unbounded, 0.05 * x.a_unbounded + 0.02);
    EXPECT_NEAR(a_floor, x.a_floor, 0.05 * x.a_floor + 0.02);
    EXPECT_LT(a_after, 0.9 * a_unbounded);
    EXPECT_GT(a_floor, 1.5 * a_before);
    EXPECT_LE(a_after, StatsOf(*a, Method::kWeightedKnn).mean_m);
    EXPECT_NEAR(StatsOf(*floor, Method::kHorus).mean_m,
                StatsOf(*a, Method::kHorus).mean_m,
                1e-9);
  }
}

TEST(UjiLibTest, SitesPerVisitDirectionMatter) {
  // Pooling the out and back visits of a point into one site (the plain
  // reading of "a fingerprint per point") loses what the surveyor's body
  // does to the signals: every method gets worse.
  RFS_LOAD_UJI(uji);
  const auto queries = testing::WindowsOf(uji->sets, kTest);
  auto per_visit = RunProtocol(*uji, kTrain, queries, false);
  auto pooled =
      RunProtocol(*uji, kTrain, queries, false, {}, MapEdit::kPoolVisits);
  ASSERT_TRUE(per_visit.ok() && pooled.ok());
  std::printf("visits pooled\n%s", pooled->ToString().c_str());
  for (Method m : AllMethods()) {
    if (m == Method::kSorensen) {
      // It compares the query with the scans themselves, which pooling
      // leaves as they are.
      EXPECT_DOUBLE_EQ(StatsOf(*per_visit, m).mean_m,
                       StatsOf(*pooled, m).mean_m);
      continue;
    }
    EXPECT_LT(StatsOf(*per_visit, m).mean_m, StatsOf(*pooled, m).mean_m)
        << MethodName(m);
  }
}

}  // namespace
}  // namespace rfs::fingerprint
