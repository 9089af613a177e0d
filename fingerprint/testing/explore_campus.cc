// Development tool (not built by default): the development splits of the
// campus work (UJI X, Y and single scans; the simulated campus's
// development walks) with options from the environment.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "core/testing/test_env.h"
#include "fingerprint/device_calibration.h"
#include "fingerprint/evaluation.h"
#include "fingerprint/localizer.h"
#include "fingerprint/map_builder.h"
#include "fingerprint/testing/datasets.h"
#include "fingerprint/testing/sim_survey.h"
#include "sim/radio.h"

using namespace rfs::fingerprint;
namespace ft = rfs::fingerprint::testing;

double Env(const char* name, double def) {
  const char* v = std::getenv(name);
  return v ? std::atof(v) : def;
}

LocalizerOptions OptionsFromEnv() {
  LocalizerOptions o;
  o.sorensen.k = (int)Env("SK", o.sorensen.k);
  o.sorensen.exponent = Env("SEXP", o.sorensen.exponent);
  o.levels.vote_sites = (int)Env("VOTE", o.levels.vote_sites);
  o.levels.vote_scans = Env("VOTESCANS", 1) != 0;
  o.levels.selection = (LevelSelection)(int)Env("LEVELS", 1);
  o.levels.evidence = (LevelEvidence)(int)Env("EVID", 0);
  o.kl.kernel_sigma = Env("SIGMA", o.kl.kernel_sigma);
  o.kl.k = (int)Env("K", o.kl.k);
  if (Env("QBW", -1) >= 0) {
    SmoothingOptions q = o.kl.smoothing;
    q.kde_bandwidth_db = Env("QBW", q.kde_bandwidth_db);
    q.not_heard_prior = Env("QNHP", q.not_heard_prior);
    q.heard_prior = Env("QHP", q.heard_prior);
    q.floor_fraction = Env("QFF", q.floor_fraction);
    o.kl.single_scan_smoothing = q;
  }
  return o;
}

void Run(const char* name,
         const std::vector<ReferenceScan>& train,
         const std::vector<LabelledQuery>& queries,
         EvaluationOptions eo,
         bool per_scan) {
  auto scans = train;
  if (per_scan) {
    for (size_t i = 0; i < scans.size(); ++i)
      scans[i].passage = static_cast<int>(i);
  }
  auto map = BuildReferenceMap(scans);
  auto loc = Localizer::Create(map->map, OptionsFromEnv());
  if (!loc.ok()) {
    std::printf("%s\n", loc.status().ToString().c_str());
    std::exit(1);
  }
  eo.device_levels = (EvaluationOptions::DeviceLevels)(int)Env("DEVLEVELS", 0);
  auto eval = EvaluateQueries(*loc, queries, eo);
  std::printf("%s (%zu queries, %zu sites)\n%s",
              name,
              queries.size(),
              map->map.sites.size(),
              eval->ToString().c_str());
}

// The campus: the map from every floor's survey, and walks (seeds from
// WALK, development 101..) by every phone, in windows of WINDOW_S s every 2 s
// (0: single scans).
int Campus() {
  rfs::testing::TempDir tmp;
  MapBuilderOptions mo;
  mo.window_s = Env("WIN", mo.window_s);
  mo.site_spacing_m = Env("SPACING", mo.site_spacing_m);
  auto map = ft::SimulateCampusMap(7, 1, Env("SURVEY_S", 520), tmp.path(), mo);
  if (!map.ok()) {
    std::printf("%s\n", map.status().ToString().c_str());
    return 1;
  }
  std::printf("campus map: %zu sites, %zu scans, %zu APs\n",
              map->sites.size(),
              map->scans.size(),
              map->access_points.size());
  auto loc = Localizer::Create(*map, OptionsFromEnv());
  if (!loc.ok()) return 1;
  const double window = Env("WINDOW_S", 3);
  const auto phones = rfs::sim::PhoneCatalogue();
  for (size_t pi = 0; pi < phones.size() && pi < Env("PHONES", 5); ++pi) {
    const auto& phone = phones[pi];
    auto got = ft::CampusWalkQueries(*map,
                                     phone,
                                     static_cast<uint64_t>(Env("WALK", 101)),
                                     7,
                                     Env("WALK_S", 900),
                                     window > 0 ? window : 1,
                                     2,
                                     Env("NEAR", 0),
                                     tmp.path());
    if (!got.ok()) return 1;
    auto queries = std::move(*got);
    if (window == 0) {
      for (auto& q : queries) q.scans.resize(1);
    }
    if (Env("CALSTATE", 0) > 0) {
      auto cal = DeviceCalibrator::Create();
      for (size_t i = 0; i < queries.size(); ++i) {
        (void)cal->Observe(*loc, queries[i].scans);
        if (i == 19 || i == 49 || i + 1 == queries.size())
          std::printf(
              "%s after %zu: offset %.2f gain %.3f (fitted %d, %d pairs)\n",
              phone.name.c_str(),
              i + 1,
              cal->state().correction.offset_db,
              cal->state().correction.gain,
              cal->state().gain_fitted,
              cal->state().pairs);
      }
      continue;
    }
    if (Env("OFFSETS", 0) > 0) {
      double sum = 0, sum2 = 0;
      int n = 0;
      for (const auto& q : queries) {
        auto est = loc->EstimateOffset(q.scans);
        if (!est.ok()) continue;
        sum += est->offset_db;
        sum2 += est->offset_db * est->offset_db;
        ++n;
      }
      const double mean = sum / n;
      std::printf("%s offsets: mean %.2f dB, std %.2f dB over %d\n",
                  phone.name.c_str(),
                  mean,
                  std::sqrt(sum2 / n - mean * mean),
                  n);
      continue;
    }
    EvaluationOptions eo;
    eo.device_levels =
        (EvaluationOptions::DeviceLevels)(int)Env("DEVLEVELS", 0);
    eo.calibration.fit_gain = Env("GAIN", 1) != 0;
    eo.calibration.history_queries = (int)Env("HISTORY", 20);
    auto eval = EvaluateQueries(*loc, queries, eo);
    if (!eval.ok()) {
      std::printf("%s\n", eval.status().ToString().c_str());
      return 1;
    }
    {
      // After the first 20 queries of the device.
      for (const MethodResult& r : eval->methods) {
        std::vector<double> later;
        for (size_t i = 20; i < r.query_errors_m.size(); ++i)
          if (!std::isnan(r.query_errors_m[i]))
            later.push_back(r.query_errors_m[i]);
        double m = 0;
        for (double e : later) m += e;
        std::printf("  %s after 20: mean %.3f median %.3f p90 %.3f\n",
                    std::string(MethodName(r.method)).c_str(),
                    m / later.size(),
                    Percentile(later, 0.5),
                    Percentile(later, 0.9));
      }
    }
    if (Env("SHOWFAIL", 0) > 0) {
      const MethodResult& r = eval->methods[0];
      for (size_t i = 0; i < queries.size(); ++i) {
        if (r.floor_correct[i] == 1 || !r.locations[i]) continue;
        const Location& l = *r.locations[i];
        std::printf(
            "  miss %s at (%.1f, %.1f) %s/%d -> %s/%d conf %.2f/%.2f err "
            "%.1f\n",
            queries[i].label.c_str(),
            queries[i].position_m.x(),
            queries[i].position_m.y(),
            queries[i].building->c_str(),
            *queries[i].floor,
            map->buildings[*l.building].c_str(),
            *l.floor,
            l.building_confidence,
            l.floor_confidence,
            r.errors_m[i]);
      }
    }
    std::printf("%s: %zu windows\n%s",
                phone.name.c_str(),
                queries.size(),
                eval->ToString().c_str());
  }
  return 0;
}

// UJI's development split X unless TRAIN and QUERIES name others: its
// localiser and queries.
std::pair<rfs::StatusOr<Localizer>, std::vector<LabelledQuery>> DevSplit(
    const auto& sets) {
  const char* train = std::getenv("TRAIN");
  const char* test = std::getenv("QUERIES");
  auto map = BuildReferenceMap(ft::ScansOf(sets, train ? train : "trn0[1-5]*"));
  return {Localizer::Create(map->map, OptionsFromEnv()),
          ft::WindowsOf(sets, test ? test : "trn0[6-9]*,trn10*")};
}

int main(int argc, char** argv) {
  std::string which = argc > 1 ? argv[1] : "uji";
  if (which == "campus") return Campus();
  rfs::testing::TempDir tmp;
  const auto dir = rfs::testing::FindDataset("wifi-uji-lib");
  auto sets = ft::LoadUjiLib(dir, tmp.path());
  if (!sets.ok()) return 1;
  EvaluationOptions eo;
  eo.reference_points = ft::ReferencePointsOf(ft::WindowsOf(*sets, "*"));
  if (which == "ujisweep") {
    // KL's mean (queries after the 20th) with a fixed correction of each
    // offset (FROM..TO step STEP dB), and the calibrator's state: where the
    // best fixed offset lies against what the online estimate settles at.
    auto [loc, queries] = DevSplit(*sets);
    if (Env("SINGLE", 0) > 0) queries = ft::SingleScans(queries);
    const double off = Env("OFF", 0), gain = Env("G", 1),
                 thr = Env("THR", -200);
    queries = ft::ThroughPhone(queries, {"", off, gain, thr});
    auto cal = DeviceCalibrator::Create();
    for (size_t i = 0; i < queries.size(); ++i) {
      (void)cal->Observe(*loc, queries[i].scans);
      if (i == 19 || i == 49 || i == 99 || i + 1 == queries.size())
        std::printf("after %zu: offset %.2f gain %.3f floor %.1f\n",
                    i + 1,
                    cal->state().correction.offset_db,
                    cal->state().correction.gain,
                    cal->state().correction.floor_dbm.value_or(0));
    }
    const std::optional<double> floor = cal->state().correction.floor_dbm;
    {
      EvaluationOptions e2 = eo;
      e2.methods = {Method::kKl};
      e2.calibration.prior_offset_std_db =
          Env("PRIOR_DB", e2.calibration.prior_offset_std_db);
      e2.calibration.prior_gain_std =
          Env("PRIOR_GAIN", e2.calibration.prior_gain_std);
      e2.calibration.fit_gain = Env("GAIN", 1) != 0;
      for (int levels = 0; levels < 3; levels += 2) {
        e2.device_levels = (EvaluationOptions::DeviceLevels)levels;
        auto ev = EvaluateQueries(*loc, queries, e2);
        const auto& err = ev->methods[0].query_errors_m;
        double sum = 0;
        int n = 0;
        for (size_t i = 20; i < err.size(); ++i)
          if (!std::isnan(err[i])) sum += err[i], ++n;
        std::printf("%s: KL mean after 20 %.3f m\n",
                    levels ? "calibrated online" : "as it is",
                    sum / n);
      }
    }
    if (Env("SWEEP", 1) == 0) return 0;
    for (double o = Env("FROM", -4); o <= Env("TO", 4) + 1e-9;
         o += Env("STEP", 1)) {
      LocateOptions lo;
      lo.correction = LevelCorrection{off + o, gain, floor};
      double sum = 0;
      int n = 0;
      for (size_t i = 20; i < queries.size(); ++i) {
        auto l = loc->Locate(queries[i].scans, Method::kKl, lo);
        if (!l.ok()) continue;
        sum += (l->position_m - queries[i].position_m).norm();
        ++n;
      }
      std::printf("fixed offset %+.1f (true %+.1f): KL mean %.3f m\n",
                  off + o,
                  off,
                  sum / n);
    }
    return 0;
  }
  if (which == "ujiphone") {
    // The development split X unless TRAIN and QUERIES name others.
    auto [loc, queries] = DevSplit(*sets);
    const double off = Env("OFF", -8), gain = Env("G", 1),
                 thr = Env("THR", -90);
    queries = ft::ThroughPhone(queries, {"", off, gain, thr});
    CalibrationOptions copt;
    copt.fit_gain = Env("GAIN", 1) != 0;
    copt.history_queries = (int)Env("HISTORY", copt.history_queries);
    auto cal = DeviceCalibrator::Create(copt);
    for (size_t i = 0; i < queries.size(); ++i) {
      auto est = loc->EstimateOffset(queries[i].scans);
      (void)cal->Observe(*loc, queries[i].scans);
      if (i < 5 || i % 100 == 0)
        std::printf(
            "q%zu: est %.2f cost %.1f common %d | cal offset %.2f gain %.3f "
            "floor %.1f\n",
            i,
            est.ok() ? est->offset_db : 0.0,
            est.ok() ? est->cost_db2 : 0.0,
            est.ok() ? est->common_aps : 0,
            cal->state().correction.offset_db,
            cal->state().correction.gain,
            cal->state().correction.floor_dbm.value_or(0));
    }
    EvaluationOptions e2 = eo;
    e2.calibration = copt;
    e2.device_levels =
        (EvaluationOptions::DeviceLevels)(int)Env("DEVLEVELS", 2);
    auto ev = EvaluateQueries(*loc, queries, e2);
    if (!ev.ok()) {
      std::printf("%s\n", ev.status().ToString().c_str());
      return 1;
    }
    std::printf("%s", ev->ToString().c_str());
    return 0;
  }
  const bool per_scan = Env("PERSCAN", 0) != 0;
  const auto x_train = ft::ScansOf(*sets, "trn0[1-5]*");
  const auto x_q = ft::WindowsOf(*sets, "trn0[6-9]*,trn10*");
  if (which.find('x') != std::string::npos)
    Run("X", x_train, x_q, eo, per_scan);
  if (which.find('s') != std::string::npos)
    Run("X single scans", x_train, ft::SingleScans(x_q), eo, per_scan);
  if (which.find('y') != std::string::npos) {
    EvaluationOptions ey = eo;
    ey.leave_one_out = true;
    Run("Y",
        ft::ScansOf(*sets, "trn0*,trn10*"),
        ft::WindowsOf(*sets, "trn0*,trn10*"),
        ey,
        per_scan);
  }
  return 0;
}
